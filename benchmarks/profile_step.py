"""Where a step's time goes, for the two numbers ``speed.py`` cannot split:

    .venv/bin/python benchmarks/profile_step.py jsbsim-split [--steps N]
    .venv/bin/python benchmarks/profile_step.py perf-map [--seconds S]

``jsbsim-split`` flies the benchmark's JSBSim full loop (``speed.py``'s setting: ``long_flight``, 16
thermals, the guarded Q-learner at 1 kHz, on the Beeler twin) and times, at every JSBSim step, JSBSim's
``run()`` and the compiled ``jsbsim_loop.step`` between two runs separately (``perf_counter_ns``; the
cost of an empty pair of timer calls is printed too, to be subtracted), then a bare ``run()`` loop
for comparison. Compare revisions by alternating runs of this in one session: the machine's speed
drifts by more than many changes are worth.

``perf-map`` compiles the fast engine afresh (a temporary ``NUMBA_CACHE_DIR``: kernels loaded from
numba's cache keep no object code to read symbols from), writes ``/tmp/perf-<pid>.map`` naming every
compiled kernel's machine code, prints ``READY`` and its pid, waits two seconds, then flies a single
100 s roll-out repeatedly for ``--seconds`` (the point mass, or with ``--backend jsbsim`` the
JSBSim loop). Sample it from another shell with

    perf record -p PID -F 4000 -o perf.data -- sleep 2 && perf report -i perf.data --sort sym

perf reads the map to name the samples in compiled code; the C library's functions (``__cos_fma``,
``__ieee754_atan2_fma``, ...) it names itself. Kernels marked ``inline="always"`` appear inside their
callers (``_physics_step`` holds the field, the rates and RK4).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))


def jsbsim_split(steps: int) -> None:
    import speed

    from soarlab import fast
    from soarlab._numba import entry_point
    from soarlab.fast import jsbsim_loop

    clock = time.perf_counter_ns
    split: dict[str, float] = {}

    def timed_loop(aircraft, params, st, fb, ib, nodes, go, wind, surfaces, drain, feed) -> None:
        """``jsbsim_loop._native_loop`` with a timer around each of its two calls."""
        jsbsim_loop.inject_first(aircraft, wind, surfaces)
        run = aircraft.fdm.run
        compiled_step = entry_point(jsbsim_loop.step, params, st, fb, ib, nodes)
        in_run = in_step = empty = n = 0
        while go != jsbsim_loop.FLIGHT_DONE:
            a = clock()
            run()
            b = clock()
            go = compiled_step(params, st, fb, ib, nodes)
            c = clock()
            d = clock()
            in_run, in_step, empty, n = in_run + b - a, in_step + c - b, empty + d - c, n + 1
            if go == jsbsim_loop.CHUNK_DONE:
                drain()
                feed()
                go = jsbsim_loop.GO_ON
        split.update(run_ns=in_run / n, step_ns=in_step / n, empty_pair_ns=empty / n, steps=n)

    if not jsbsim_loop.NATIVE_NODES:
        raise SystemExit("profile_step: jsbsim_loop.NATIVE_NODES is off; nothing to split")
    jsbsim_loop._native_loop = timed_loop
    flown = speed.scenario(steps / 1000.0, backend="jsbsim")
    fast.fly([speed.scenario(0.01, backend="jsbsim")])  # compile, or load, the kernels untimed
    fast.fly([flown])
    bare = speed.bare_jsbsim(steps)
    started = time.perf_counter()
    bare()
    bare_ns = (time.perf_counter() - started) / steps * 1e9
    print(f"JSBSim full loop, {split['steps']} steps of the benchmark's flight (ns per JSBSim step):")
    print(f"  run()                        {split['run_ns']:8.1f}")
    print(f"  compiled step between runs   {split['step_ns']:8.1f}")
    print(f"  an empty pair of timer calls {split['empty_pair_ns']:8.1f}")
    print(f"  bare run() loop              {bare_ns:8.1f}  ({steps} steps, no timers)")


def _write_perf_map() -> int:
    """``/tmp/perf-<pid>.map`` for every compiled kernel in this process; the number of symbols."""
    import gc

    from numba.core.registry import CPUDispatcher

    symbols: dict[int, tuple[int, str]] = {}
    libraries = {
        id(result.library): result.library
        for dispatcher in gc.get_objects()
        if isinstance(dispatcher, CPUDispatcher)
        for result in dispatcher.overloads.values()
    }
    with tempfile.TemporaryDirectory() as scratch:
        for library in libraries.values():
            try:
                code = library._get_compiled_object()  # numba keeps it for a fresh compile only
            except RuntimeError:
                continue
            path = Path(scratch) / "kernel.o"
            path.write_bytes(code)
            listing = subprocess.run(
                ["nm", "-S", "--defined-only", str(path)], capture_output=True, text=True, check=True
            ).stdout
            for line in listing.splitlines():
                fields = line.split()
                if len(fields) != 4 or fields[2] not in ("t", "T"):
                    continue
                address = library.get_pointer_to_function(fields[3])
                if address:
                    symbols[address] = (int(fields[1], 16), fields[3])
    with open(f"/tmp/perf-{os.getpid()}.map", "w", encoding="ascii") as out:
        for address, (size, name) in sorted(symbols.items()):
            out.write(f"{address:x} {size:x} {name[:200]}\n")
    return len(symbols)


def perf_map(seconds: float, backend: str) -> None:
    import speed

    from soarlab import fast

    fast.fly([speed.scenario(0.01, backend=backend)])
    count = _write_perf_map()
    if count == 0:
        raise SystemExit("profile_step: no compiled object code to map (kernels loaded from a cache?)")
    flown = [speed.scenario(100.0, backend=backend)]
    print(f"READY pid {os.getpid()}: /tmp/perf-{os.getpid()}.map names {count} symbols", flush=True)
    time.sleep(2.0)
    end = time.perf_counter() + seconds
    flights = 0
    while time.perf_counter() < end:
        fast.fly(flown)
        flights += 1
    print(f"flew {flights} single 100 s roll-outs ({backend})", flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    modes = parser.add_subparsers(dest="mode", required=True)
    split = modes.add_parser("jsbsim-split", help="time JSBSim's run() and the compiled step apart")
    split.add_argument("--steps", type=int, default=20_000, help="JSBSim steps to fly (default 20000)")
    mapped = modes.add_parser("perf-map", help="fly under a perf map of the compiled kernels")
    mapped.add_argument("--seconds", type=float, default=10.0, help="how long to keep flying (default 10)")
    mapped.add_argument("--backend", choices=("pointmass", "jsbsim"), default="pointmass")
    args = parser.parse_args(argv)
    if args.mode == "jsbsim-split":
        if args.steps < 1:
            parser.error(f"--steps: expected an integer >= 1, got {args.steps}")
        jsbsim_split(args.steps)
    else:
        if not args.seconds > 0.0:
            parser.error(f"--seconds: expected a positive number, got {args.seconds}")
        if "SOARLAB_PROFILE_CHILD" not in os.environ:
            # A fresh numba cache for the child, so that every kernel is compiled (and keeps its code).
            with tempfile.TemporaryDirectory() as cache:
                env = dict(os.environ, NUMBA_CACHE_DIR=cache, SOARLAB_PROFILE_CHILD="1")
                print("compiling the fast engine afresh (about 2 min)...", flush=True)
                return subprocess.call([sys.executable, __file__, *sys.argv[1:]], env=env)
        perf_map(args.seconds, args.backend)
    return 0


if __name__ == "__main__":
    sys.exit(main())
