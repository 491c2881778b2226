"""What an elementary function costs per argument, called from the C library or as a lane-form kernel
(``soarlab.numerics.elementary``), in a compiled loop over a contiguous array:

    .venv/bin/python benchmarks/elementary.py [--n N] [--repeat R]

For each function it times three loops over the same ``N`` arguments (drawn once from a fixed seed
over the range a flight gives it): a numba loop calling the C library's function through ``math``, a
numba loop calling the kernel, and both again in a loop that cannot vectorise (each argument depends
on the previous result, as in a chain of integration stages): the cost of one call at a time.
The table gives nanoseconds per argument (best of ``--repeat``) and whether the compiled kernel loop
came out as vector code: its machine code holds packed double-precision arithmetic on ``ymm`` or
``zmm`` registers (256- or 512-bit lanes), read from numba's assembly.

This is the ceiling a lane layout can reach for these functions, not a flight's speed:
``benchmarks/speed.py`` measures that.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from numba import njit  # noqa: E402

from soarlab.numerics import elementary as em  # noqa: E402

PACKED = re.compile(r"\bv(?:mul|add|sub|fmadd\w*|div)pd\s+%[yz]mm")
"""A packed double-precision multiply, add, subtract, fused multiply-add or divide on 256/512-bit
registers: the mark of a vectorised loop in AT&T assembly."""


def one_argument_loops(f: Callable) -> tuple[Callable, Callable]:
    """A loop applying ``f`` to each element, and a loop feeding each result into the next argument."""

    @njit(error_model="numpy")
    def each(xs, out):
        for i in range(xs.shape[0]):
            out[i] = f(xs[i])

    @njit(error_model="numpy")
    def chained(xs, out):
        carry = 0.0
        for i in range(xs.shape[0]):
            carry = f(xs[i] + 1e-300 * carry)
        out[0] = carry

    return each, chained


def two_argument_loops(f: Callable) -> tuple[Callable, Callable]:
    @njit(error_model="numpy")
    def each(xs, ys, out):
        for i in range(xs.shape[0]):
            out[i] = f(xs[i], ys[i])

    @njit(error_model="numpy")
    def chained(xs, ys, out):
        carry = 0.0
        for i in range(xs.shape[0]):
            carry = f(xs[i] + 1e-300 * carry, ys[i])
        out[0] = carry

    return each, chained


def sum_of_pair(f: Callable) -> Callable:
    @njit(inline="always")
    def pair(x):
        a, b = f(x)
        return a + b

    return pair


@njit(inline="always")
def c_sin_cos(x):
    return math.sin(x), math.cos(x)


@njit(inline="always")
def c_pow(x, y):
    return x**y


CASES = (
    # name, C library, kernel, arguments (as functions of a Generator and N)
    ("cos", njit(inline="always")(lambda x: math.cos(x)), em.cos, lambda g, n: (g.uniform(-4, 4, n),)),
    ("sin and cos", sum_of_pair(c_sin_cos), sum_of_pair(em.sin_cos), lambda g, n: (g.uniform(-4, 4, n),)),
    ("atan2", njit(inline="always")(lambda y, x: math.atan2(y, x)), em.atan2,
     lambda g, n: (g.normal(0, 5, n), g.normal(10, 5, n))),
    ("exp", njit(inline="always")(lambda x: math.exp(x)), em.exp, lambda g, n: (g.uniform(-5, 5, n),)),
    ("tanh", njit(inline="always")(lambda x: math.tanh(x)), em.tanh, lambda g, n: (g.uniform(-3, 3, n),)),
    ("log", njit(inline="always")(lambda x: math.log(x)), em.log, lambda g, n: (g.uniform(0.01, 10, n),)),
    ("pow (x > 0)", c_pow, em.pow_positive, lambda g, n: (g.uniform(0.01, 3, n), g.uniform(2.5, 43, n))),
)  # fmt: skip


def best_ns(loop: Callable, args: tuple, n: int, repeat: int) -> float:
    loop(*args)  # compile
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        loop(*args)
        best = min(best, time.perf_counter() - start)
    return best / n * 1e9


def vectorised(loop: Callable) -> bool:
    return any(PACKED.search(asm) for asm in loop.inspect_asm().values())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description="Time each elementary function from the C library and as a lane-form kernel "
        "(soarlab.numerics.elementary), in a compiled loop over a contiguous array and one call at a "
        "time, and say whether the kernel's loop came out as vector code.",
    )
    parser.add_argument("--n", type=int, default=1_000_000, help="arguments per loop (default 1000000)")
    parser.add_argument("--repeat", type=int, default=5, help="timings per loop, the best kept (default 5)")
    args = parser.parse_args(argv)
    if args.n < 1 or args.repeat < 1:
        parser.error(f"--n and --repeat must be at least 1, got {args.n} and {args.repeat}")
    generator = np.random.default_rng(20261225)
    print(
        f"{'function':<12} {'C library':>10} {'kernel, lanes':>14} {'C / lanes':>10} {'C, chained':>11}"
        f" {'kernel, chained':>16}  vector code"
    )
    for name, c_function, lane_function, draw in CASES:
        inputs = draw(generator, args.n)
        out = np.empty(args.n)
        make = one_argument_loops if len(inputs) == 1 else two_argument_loops
        c_each, c_chained = make(c_function)
        k_each, k_chained = make(lane_function)
        c_ns = best_ns(c_each, (*inputs, out), args.n, args.repeat)
        k_ns = best_ns(k_each, (*inputs, out), args.n, args.repeat)
        c_chained_ns = best_ns(c_chained, (*inputs, out), args.n, args.repeat)
        chained_ns = best_ns(k_chained, (*inputs, out), args.n, args.repeat)
        vector = "yes" if vectorised(k_each) else "no"
        print(
            f"{name:<12} {c_ns:>8.2f} ns {k_ns:>11.2f} ns {c_ns / k_ns:>9.1f}x {c_chained_ns:>8.2f} ns"
            f" {chained_ns:>13.2f} ns  {vector}"
        )
    print("ns per argument, best of", args.repeat, "loops over", args.n, "arguments")
    return 0


if __name__ == "__main__":
    sys.exit(main())
