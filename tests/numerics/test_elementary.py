"""soarlab.numerics.elementary: every lane-form function within its bound of a 40-digit reference (mpmath):
1 unit in the last place for sin and cos, 2 for the others, ``pow_positive`` its derived one; near the
reductions' hard cases too (the floats nearest multiples of pi/2), the C library's special values, the
same bits compiled and as plain Python, the constants' splits and series against independent
derivations, and vector code for a loop over lanes."""

from __future__ import annotations

import math
import os
import re
import struct
import subprocess
import sys
import tempfile
from collections.abc import Callable
from decimal import Decimal, localcontext

import mpmath
import numpy as np
import pytest
from numba import njit

from soarlab.numerics import elementary as em
from soarlab.numerics import float_bits

mpmath.mp.dps = 40
ULP_BOUND = 2.0
"""The module docstring's claim for every function but ``sin``, ``cos`` and ``pow_positive``: within 2
units in the last place of the exact value."""
SIN_COS_ULP_BOUND = 1.0
"""The module docstring's claim for ``sin`` and ``cos``: within 1 unit in the last place."""
BOUNDS = {"sin": SIN_COS_ULP_BOUND, "cos": SIN_COS_ULP_BOUND}
PI_50 = Decimal("3.14159265358979323846264338327950288419716939937510")
"""pi to 50 digits (a reference independent of mpmath, for the reduction's constants)."""
LN2_50 = Decimal("0.69314718055994530941723212145817656807550013436026")


def error_ulps(got: float, exact: mpmath.mpf) -> float:
    """``|got - exact|`` in units of the last place at ``exact``: the spacing of the floats in its
    binade, ``2^(floor(log2 |exact|) - 52)`` (``2^-1074`` among the subnormals). Not the spacing above
    the nearest float, which is twice as coarse just below a power of two."""
    if math.isinf(float(exact)):
        return 0.0 if got == float(exact) else math.inf
    if exact == 0:
        return 0.0 if got == 0.0 else math.inf
    binade = int(mpmath.floor(mpmath.log(abs(exact), 2)))
    unit = mpmath.mpf(2) ** max(binade - 52, -1074)
    return float(abs(mpmath.mpf(got) - exact) / unit)


def drawn(seed: int, *ranges: tuple[float, float], n: int = 1500) -> np.ndarray:
    generator = np.random.default_rng(seed)
    return np.concatenate([generator.uniform(lo, hi, n) for lo, hi in ranges])


ONE_ARGUMENT = {
    # kernel, exact, arguments: every range a flight gives it, and the reduction's far ends
    "sin": (em.sin, mpmath.sin, drawn(1, (-4.0, 4.0), (-1e-6, 1e-6), (-1e5, 1e5), (8.2e5, em.REDUCE_LIMIT))),
    "cos": (em.cos, mpmath.cos, drawn(2, (-4.0, 4.0), (-1e-6, 1e-6), (-1e5, 1e5), (8.2e5, em.REDUCE_LIMIT))),
    "exp": (em.exp, mpmath.exp, drawn(3, (-1.0, 1.0), (-40.0, 40.0), (-745.0, 709.7))),
    "expm1": (em.expm1, mpmath.expm1, drawn(4, (-1e-8, 1e-8), (-1.0, 1.0), (-45.0, 45.0), (44.0, 709.7))),
    "tanh": (em.tanh, mpmath.tanh, np.concatenate([
        drawn(5, (-1e-6, 1e-6), (-1.0, 1.0), (-25.0, 25.0)), drawn(13, (0.005, 0.6), n=20000),
        [0.031176126695046255, -0.031, 0.1211, em.TANH_SERIES, math.nextafter(em.TANH_SERIES, 1.0)],
    ])),
    "log": (em.log, mpmath.log, np.concatenate([
        drawn(6, (0.5, 2.0), (1e-3, 1e3)), np.exp(drawn(7, (-744.0, 709.0))), drawn(8, (5e-324, 2.2e-308)),
    ])),
}  # fmt: skip


@pytest.mark.parametrize("name", sorted(ONE_ARGUMENT))
def test_each_function_is_within_its_ulp_bound_of_the_exact_value(name):
    function, exact, arguments = ONE_ARGUMENT[name]
    worst = max(error_ulps(function(x), exact(mpmath.mpf(x))) for x in arguments.tolist())
    assert worst <= BOUNDS.get(name, ULP_BOUND), f"{name}: {worst:.3f} ulp"


def nearest_multiples_of_half_pi(seed: int) -> list[float]:
    """The floats nearest ``k pi/2`` and their two neighbours, for small ``k`` and for ``k`` drawn up to
    the reduction's limit: where ``sin`` or ``cos`` is nearly 0, so that any error of the reduction is
    all of the result."""
    ks = list(range(1, 65)) + np.random.default_rng(seed).integers(65, 2**19, 300).tolist()
    points = []
    for k in ks:
        x = float(k * mpmath.pi / 2)
        points += [math.nextafter(x, -math.inf), x, math.nextafter(x, math.inf)]
    return [x for x in points if x <= em.REDUCE_LIMIT]


@pytest.mark.parametrize(("function", "exact"), [(em.sin, mpmath.sin), (em.cos, mpmath.cos)])
def test_sin_and_cos_are_within_an_ulp_next_to_multiples_of_half_pi(function, exact):
    points = nearest_multiples_of_half_pi(9)
    points += [-x for x in points]
    worst = max(error_ulps(function(x), exact(mpmath.mpf(x))) for x in points)
    assert worst <= SIN_COS_ULP_BOUND


def test_atan2_is_within_two_ulps_in_every_octant_and_at_every_scale():
    generator = np.random.default_rng(10)
    scale = generator.choice([1e-300, 1e-8, 1.0, 1e8, 1e300], size=(2, 3000))
    ys, xs = generator.normal(size=(2, 3000)) * scale
    ys[:500], xs[500:1000] = xs[:500], ys[500:1000]  # |y| = |x| exactly: the reduction's t = 1
    worst = max(
        error_ulps(em.atan2(y, x), mpmath.atan2(mpmath.mpf(y), mpmath.mpf(x)))
        for y, x in zip(ys, xs, strict=False)
    )
    assert worst <= ULP_BOUND


def test_pow_positive_keeps_its_bound_of_five_y_ln_x_plus_four_units():
    """``pow_positive`` claims a relative error of at most ``5 |y ln x| + 4`` units of 2^-53, from the
    product's rounding and the 2-ulp bounds of ``log`` and ``exp`` (its docstring derives it)."""
    generator = np.random.default_rng(11)
    xs = np.concatenate([generator.uniform(1e-3, 3.0, 2000), generator.uniform(0.5, 1.5, 1000)])
    ys = generator.uniform(2.5, 43.0, xs.size)  # the Allen bell's exponents
    for x, y in zip(xs.tolist(), ys.tolist(), strict=False):
        exact = mpmath.power(mpmath.mpf(x), mpmath.mpf(y))
        if exact < mpmath.mpf("1e-300"):
            continue
        relative = float(abs(mpmath.mpf(em.pow_positive(x, y)) - exact) / exact)
        assert relative <= (5.0 * abs(y * math.log(x)) + 4.0) * 2.0**-53, (x, y)


SPECIAL = [
    # C99 Annex F's values, as the C library gives them (math.*), where soarlab's flights can meet them
    (em.sin, (math.inf,), math.nan), (em.sin, (math.nan,), math.nan), (em.sin, (-0.0,), -0.0),
    (em.cos, (-math.inf,), math.nan), (em.cos, (0.0,), 1.0),
    (em.sin, (1e6,), math.nan), (em.cos, (-1e6,), math.nan),  # beyond REDUCE_LIMIT, as documented
    (em.exp, (math.inf,), math.inf), (em.exp, (-math.inf,), 0.0), (em.exp, (math.nan,), math.nan),
    (em.exp, (710.0,), math.inf), (em.exp, (-746.0,), 0.0), (em.exp, (0.0,), 1.0),
    (em.expm1, (math.inf,), math.inf), (em.expm1, (-math.inf,), -1.0), (em.expm1, (-0.0,), -0.0),
    (em.expm1, (math.nan,), math.nan), (em.expm1, (800.0,), math.inf),
    (em.tanh, (math.inf,), 1.0), (em.tanh, (-math.inf,), -1.0), (em.tanh, (-0.0,), -0.0),
    (em.tanh, (math.nan,), math.nan), (em.tanh, (30.0,), 1.0),
    (em.log, (0.0,), -math.inf), (em.log, (-0.0,), -math.inf), (em.log, (-1.0,), math.nan),
    (em.log, (math.inf,), math.inf), (em.log, (math.nan,), math.nan), (em.log, (1.0,), 0.0),
    (em.log, (5e-324,), math.log(5e-324)),
    (em.pow_positive, (0.0, 3.0), 0.0), (em.pow_positive, (1.0, 40.0), 1.0),
    (em.pow_positive, (0.0, 0.0), 1.0),
    (em.pow_positive, (math.inf, 0.0), 1.0), (em.pow_positive, (0.0, -2.0), math.inf),
    (em.expm1, (0.0,), 0.0), (em.exp, (709.78,), math.exp(709.78)), (em.exp, (709.79,), math.inf),
    (em.exp, (-745.1,), math.exp(-745.1)),
] + [
    (em.atan2, (y, x), math.atan2(y, x))
    for y in (0.0, -0.0, 1.0, -1.0, math.inf, -math.inf)
    for x in (0.0, -0.0, 1.0, -1.0, math.inf, -math.inf)
] + [(em.atan2, (math.nan, 1.0), math.nan), (em.atan2, (1.0, math.nan), math.nan)]  # fmt: skip


@pytest.mark.parametrize(("function", "arguments", "expected"), SPECIAL)
def test_special_values_are_the_c_librarys(function, arguments, expected):
    got = function(*arguments)
    if math.isnan(expected):
        assert math.isnan(got)
    else:
        assert struct.pack("<d", got) == struct.pack("<d", expected), (arguments, got, expected)


def bit_patterns(values) -> list[bytes]:
    return [struct.pack("<d", v) for v in values]


@pytest.mark.parametrize("name", sorted(ONE_ARGUMENT))
def test_compiled_and_plain_python_give_the_same_bits(name):
    """No library call in the kernels, so the plain Python (``py_func``) and the compiled code round
    every operation alike: the module docstring claims the same bits."""
    function, _, arguments = ONE_ARGUMENT[name]
    sample = [*arguments[::7].tolist(), 0.0, -0.0, math.inf, -math.inf, math.nan, 1e-310]
    assert bit_patterns(function(x) for x in sample) == bit_patterns(function.py_func(x) for x in sample)


def test_compiled_and_plain_python_atan2_and_pow_give_the_same_bits():
    generator = np.random.default_rng(12)
    pairs = list(zip(generator.normal(size=400).tolist(), generator.normal(size=400).tolist(), strict=False))
    assert bit_patterns(em.atan2(y, x) for y, x in pairs) == bit_patterns(
        em.atan2.py_func(y, x) for y, x in pairs
    )
    pairs = [(abs(a) * 3, 2.5 + 40 * abs(b) % 40) for a, b in pairs]
    assert bit_patterns(em.pow_positive(x, y) for x, y in pairs) == bit_patterns(
        em.pow_positive.py_func(x, y) for x, y in pairs
    )


def test_the_reductions_constants_are_the_splits_they_claim():
    """``PIO2_1`` and ``PIO2_2`` keep 33 significant bits (their products with an integer below 2^20
    are exact), ``LN2_HI`` keeps 32 (exact with an integer below 2^21), and each split adds up to its
    constant: pi/2 within 1e-31, ln 2 within half an ulp of ``LN2_LO``, the rounded ones within
    their remainders."""

    def trailing_zero_bits(x: float) -> int:
        mantissa = float_bits(x) & ((1 << 52) - 1)
        return (mantissa & -mantissa).bit_length() - 1 if mantissa else 52

    assert trailing_zero_bits(em.PIO2_1) >= 20
    assert trailing_zero_bits(em.PIO2_2) >= 20
    assert trailing_zero_bits(em.LN2_HI) >= 21
    assert trailing_zero_bits(em.PIO2_3) >= 20
    with localcontext() as context:
        context.prec = 60
        half_pi = PI_50 / 2
        split = Decimal(em.PIO2_1) + Decimal(em.PIO2_2) + Decimal(em.PIO2_3)
        assert abs(split + Decimal(em.PIO2_3T) - half_pi) < Decimal("1e-47")
        assert abs(Decimal(em.LN2_HI) + Decimal(em.LN2_LO) - LN2_50) <= Decimal(math.ulp(em.LN2_LO)) / 2
        assert abs(Decimal(em.PIO2_HI) + Decimal(em.PIO2_LO) - half_pi) < Decimal("1e-32")
        assert abs(Decimal(em.PI_HI) + Decimal(em.PI_LO) - PI_50) < Decimal("1e-32")
        assert abs(Decimal(em.ATAN_ONE_HI) + Decimal(em.ATAN_ONE_LO) - PI_50 / 4) < Decimal("1e-32")
        atan_half = Decimal(str(mpmath.atan(mpmath.mpf(1) / 2)))
        assert abs(Decimal(em.ATAN_HALF_HI) + Decimal(em.ATAN_HALF_LO) - atan_half) < Decimal("1e-32")
    assert em.REDUCE_LIMIT == 2.0**19 * float(half_pi)


def test_horner_evaluates_the_polynomial_innermost_first():
    # 1 + 2 (2 + 2 * 3) = 17, and continued from an accumulated 3: the same
    assert em.horner(2.0, (1.0, 2.0, 3.0)) == 17.0
    assert em.horner_from(2.0, (1.0, 2.0), 3.0) == 17.0
    # the rounding order is Horner's: 0.1 + 3 (0.2 + 3 * 0.3), rounded step by step
    assert em.horner(3.0, (0.1, 0.2, 0.3)) == 0.1 + 3.0 * (0.2 + 3.0 * 0.3)


def test_the_series_coefficients_are_the_taylor_coefficients():
    """Each tuple against the Taylor coefficients mpmath computes for its function at 0 (numerical
    differentiation at 40 digits, independent of the closed forms the module writes), rounded."""

    def taylor(function, degree: int) -> list[float]:
        return [float(c) for c in mpmath.taylor(function, 0, degree)]

    sine, cosine, expm1 = taylor(mpmath.sin, 17), taylor(mpmath.cos, 16), taylor(mpmath.expm1, 16)
    tanh, atanh = taylor(mpmath.tanh, 39), taylor(mpmath.atanh, 25)
    assert em.SIN_COEFFICIENTS == tuple(sine[3::2])
    assert em.COS_COEFFICIENTS == tuple(cosine[4::2])
    assert em.EXPM1_COEFFICIENTS == tuple(expm1[2:])
    assert em.TANH_COEFFICIENTS == tuple(tanh[3::2])
    assert em.LOG_COEFFICIENTS == tuple(2.0 * c for c in atanh[3::2])
    # the first omitted terms, at the reduced ranges' ends, against the results there
    y = math.pi / 4
    assert y**19 / math.factorial(19) < 2e-19 * math.sin(y)
    assert y**18 / math.factorial(18) < 3e-18 * math.cos(y)
    r = em.SERIES_ONLY
    assert r**17 / math.factorial(17) < 1e-19 * math.expm1(r)
    s = (math.sqrt(2) - 1) / (math.sqrt(2) + 1)  # the largest |s| of log's reduction, 0.1716
    assert 2 * s**27 / 27 < 1e-19 * 2 * math.atanh(s)
    a = em.TANH_SERIES
    assert abs(float(mpmath.taylor(mpmath.tanh, 0, 41)[41])) * a**41 < 1e-18 * math.tanh(a)


PACKED = re.compile(r"\bv?(?:mul|add|sub|div)pd\s")
"""A packed double-precision operation (two or more lanes), in AT&T assembly."""


def lane_loop(function: Callable, arity: int) -> Callable:
    if arity == 1:

        @njit(error_model="numpy")
        def loop(xs, out):
            for i in range(xs.shape[0]):
                out[i] = function(xs[i])

    else:

        @njit(error_model="numpy")
        def loop(xs, ys, out):
            for i in range(xs.shape[0]):
                out[i] = function(xs[i], ys[i])

    return loop


@pytest.mark.parametrize(
    ("function", "arity"),
    [(em.sin, 1), (em.cos, 1), (em.exp, 1), (em.expm1, 1), (em.tanh, 1), (em.log, 1), (em.atan2, 2),
     (em.pow_positive, 2)],
)  # fmt: skip
def test_a_loop_over_lanes_compiles_to_vector_code(function, arity):
    """The point of lane form: a loop over contiguous lanes vectorises. Its machine code must hold
    packed double-precision arithmetic; a loop calling the C library's function holds none."""
    arguments = [np.linspace(0.5, 2.0, 64) for _ in range(arity)]
    loop = lane_loop(function, arity)
    loop(*arguments, np.empty(64))
    assert any(PACKED.search(asm) for asm in loop.inspect_asm().values())


def test_a_loop_calling_the_c_library_compiles_to_scalar_code():
    """The contrast the previous test relies on: the C library's ``cos`` keeps the loop scalar."""
    loop = lane_loop(njit(inline="always")(lambda x: math.cos(x)), 1)
    loop(np.linspace(0.5, 2.0, 64), np.empty(64))
    assert not any(PACKED.search(asm) for asm in loop.inspect_asm().values())


TARGETS = {
    # numba's name for the CPU and its features: LLVM plans the vector width from both
    "SSE2 (2 lanes)": (
        "x86-64",
        "+64bit,+cmov,+cx8,+sse,+sse2,-sse3,-ssse3,-sse4.1,-sse4.2,-avx,-avx2,-avx512f",
    ),
    "AVX2 (4 lanes)": (
        "haswell",
        "+64bit,+cmov,+cx16,+sse,+sse2,+sse3,+ssse3,+sse4.1,+sse4.2,+popcnt,+avx,+avx2,+fma,+bmi,+bmi2,"
        "+f16c,+lzcnt,+movbe,-avx512f,-avx512dq,-avx512vl,-avx512bw,-avx512cd",
    ),
}


@pytest.mark.parametrize("target", sorted(TARGETS))
def test_lane_loops_vectorise_on_older_x86_targets_too(target):
    """The claim is not this machine's AVX-512 alone: compiled for SSE2 and for AVX2 (numba told so
    through ``NUMBA_CPU_NAME`` and ``NUMBA_CPU_FEATURES``, in a fresh process with its own cache), every
    kernel's lane loop still holds packed double-precision arithmetic."""
    cpu, features = TARGETS[target]
    script = (
        "import sys\n"
        "import numpy as np\n"
        "from numba import njit\n"
        "from soarlab.numerics import elementary as em\n"
        "sys.path.insert(0, sys.argv[1])\n"
        "from test_elementary import PACKED, lane_loop\n"
        "failed = []\n"
        "for name, function, arity in [('sin', em.sin, 1), ('cos', em.cos, 1), ('exp', em.exp, 1),\n"
        "        ('expm1', em.expm1, 1), ('tanh', em.tanh, 1), ('log', em.log, 1), ('atan2', em.atan2, 2),\n"
        "        ('pow_positive', em.pow_positive, 2)]:\n"
        "    loop = lane_loop(function, arity)\n"
        "    loop(*[np.linspace(0.5, 2.0, 64) for _ in range(arity)], np.empty(64))\n"
        "    if not any(PACKED.search(asm) for asm in loop.inspect_asm().values()):\n"
        "        failed.append(name)\n"
        "print('scalar:', ' '.join(failed) or '-')\n"
    )
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CPU_NAME": cpu, "NUMBA_CPU_FEATURES": features, "NUMBA_CACHE_DIR": cache}
        done = subprocess.run(
            [sys.executable, "-c", script, os.path.dirname(__file__)],
            env=env, capture_output=True, text=True, timeout=600, check=False,
        )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "scalar: -"
