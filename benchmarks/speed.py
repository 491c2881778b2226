"""soarlab's speed, against a bare JSBSim loop measured in the same run. One command, one table:

    .venv/bin/python benchmarks/speed.py [--quick] [--repeat N] [--rss MODE] [--out FILE.json]

Every rate is divided by the rate of a bare JSBSim ``fdm.run()`` loop on the repository's Beeler twin
(``aircraft/beeler_glider``, every JSBSim model on, 1 kHz), taken in the same run, so that the ratios
hold on any machine. The bare loop is timed before the first row, between every two rows and after the
last, and each row is divided by the faster of the two timings beside it: a shared machine's speed
drifts during a run (this one slows by up to half after a minute or two of full load), and a row
then meets the machine's speed of its own minute, while a drift within it can only lower its ratio.
The table also gives every ratio against the fastest bare timing of the whole run (``x best``), the
strictest reading, and the bare timings' range, which shows how far the machine drifted. Each rate is
the best of ``--repeat`` wall-clock timings (this machine may be shared: the load average is printed
with the table). The point-mass
measurements all fly the same setting: ``scenarios/long_flight.yaml`` with N = 16 respawning thermals
(zi 1200-1400 m, so that 16 fit the arena), RK4, the Q-learner under the arena guard, control and
physics at 1 kHz, default seeds of ``soarlab.batch`` roll-outs (one row flies it without the thermals,
to show what the field costs). Batched rates are roll-out-steps per second of wall time, end to end
(building K roll-outs included).

The table also gives every rate per CPU-second (summed over threads), which other processes' load
hardly changes: on a shared machine, compare those for single-threaded rows; batches are parallel over
the cores (``soarlab.fast.fly(parallel=True)``), so only their wall-clock rate shows that.

Peak RSS of a 1-hour 1 kHz flight with default logging (trajectory 50 Hz, thermals 1 Hz, theta 10 Hz,
Parquet) is read with ``resource.getrusage(RUSAGE_CHILDREN)`` from a subprocess that flies it and writes
its run directory. ``--rss`` chooses how (the table says which was used):

- ``fast`` (default): the full hour on the fast engine (``soarlab.fast.run``), and the reference loop
  (``soarlab run``) over two shorter flights (``--rss-durations``, default 240 s and 480 s),
  extrapolated linearly to the hour (the first minutes only warm up the allocators: 176 MB at 30 s,
  196 MB at 240 s, 198 MB at 480 s on the development machine, so a line through two short flights
  overstates the hour);
- ``reference``: only the reference loop, extrapolated as above;
- ``reference-full``: the reference loop over the full hour (``soarlab run``; many minutes);
- ``none``: skip it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from soarlab import batch, fast, sim  # noqa: E402
from soarlab.fast import engine, kernels  # noqa: E402
from soarlab.scenario import load_scenario  # noqa: E402

FIELD_16 = ("atmosphere.thermals.count=16", "atmosphere.thermals.ranges.zi_m=[1200, 1400]")
DEFAULT_LOGGING = ("logging.rate_hz=50", "logging.thermal_rate_hz=1", "logging.theta_rate_hz=10")
TARGETS = {
    "single": 3.0,
    "batch 50": 8.0,
    "batch 500": 10.0,
    "jsbsim step": 0.5,
    "jsbsim loop": 0.7,
}
BUILD_TARGET_US = 200.0
"""The most a roll-out of a batch may cost to set up, and to fly one step and summarise."""
RSS_LIMIT_MB = 500.0
HOUR_S = 3600.0


@dataclass
class Row:
    name: str
    value: float
    unit: str
    ratio: float | None = None
    target: str = ""
    met: bool | None = None
    note: str = ""
    per_cpu_s: float | None = None
    """The same count per CPU-second of all threads: insensitive to other processes' load."""
    per_cpu_ratio: float | None = None
    ratio_to_best: float | None = None
    """The rate over the fastest bare timing of the whole run (``ratio`` is over the timings beside it)."""


def scenario(duration_s: float, *overrides: str, backend: str | None = None):
    return load_scenario(
        REPO / "scenarios" / "long_flight.yaml",
        ["logging.figures=false", f"duration_s={duration_s}", *FIELD_16, *overrides],
        backend=backend,
    )


def best_rate(work: Callable[[], int], repeat: int) -> tuple[float, float]:
    """Steps per wall-clock second and per CPU-second (all threads) of the fastest of ``repeat`` runs of
    ``work`` (which returns its step count)."""
    best = (0.0, 0.0)
    for _ in range(repeat):
        wall, cpu = time.perf_counter(), time.process_time()
        steps = work()
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        if steps / wall > best[0]:
            best = (steps / wall, steps / cpu)
    return best


# ---------------------------------------------------------------------------------------------------
# The measurements.


def bare_jsbsim(steps: int, airframe: str = "beeler_glider") -> Callable[[], int]:
    from soarlab.aircraft.jsbsim.glider import bare_fdm

    fdm = bare_fdm(airframe, 0.001, z_m=2000.0, V_mps=16.0 if airframe == "beeler_glider" else 22.0)

    def work() -> int:
        run = fdm.run
        for _ in range(steps):
            run()
        return steps

    return work


def backend_steps(steps: int, airframe: str = "beeler_glider") -> Callable[[], int]:
    """The JSBSim backend's full step (wind query and injection, inner loops, AircraftState) in still
    air, one JSBSim step per step, from a reset at 2000 m (the backend's own step; ``twin_check --speed``
    times the same interleaved with bare run())."""
    from soarlab.aircraft.base import CalmAir, Command, InitialState
    from soarlab.aircraft.jsbsim.glider import build

    aircraft = build(airframe, CalmAir(), {"dt_s": 0.001})
    alpha = aircraft.airframe.best_glide_alpha_rad()
    initial = InitialState(z_m=2000.0, V_mps=16.0, alpha_rad=alpha)
    command = Command(alpha_rad=alpha)

    def work() -> int:
        aircraft.reset(initial)
        step = aircraft.step
        for _ in range(steps):
            step(command, 0.001)
        return steps

    return work


def reference_loop(duration_s: float, backend: str | None = None) -> Callable[[], int]:
    flown = scenario(duration_s, backend=backend)
    sim.build(flown)  # a JSBSim flight's compiled field: compiled, or loaded from numba's cache, untimed

    def work() -> int:
        flight = sim.build(flown)
        return sim.fly(flight, sim.Recorder(flight, None)).steps

    return work


def fast_batch(k: int, duration_s: float, backend: str | None = None, *overrides: str) -> Callable[[], int]:
    base = scenario(duration_s, *overrides, backend=backend)
    flown = [batch.rollout_scenario(base, i) for i in range(k)]
    fast.fly([scenario(0.01, backend=backend)])  # load (or compile) the kernels, untimed

    def work() -> int:
        results = fast.fly(flown)
        errors = {r.error for r in results if r.error}
        if errors:
            raise SystemExit(f"fast engine errors: {errors}")
        return sum(r.control_steps for r in results)

    return work


def rollout_costs_us(k: int, repeat: int) -> tuple[float, float]:
    """CPU microseconds per roll-out, the best of ``repeat``, for a batch of ``k`` roll-outs of the
    benchmark's scenario: building them (``engine.build_rollouts``, what ``fast.fly`` does before the
    first step) and ``fast.fly`` of one control step each, end to end (build, flight, summaries)."""
    base = scenario(0.001)
    flown = [batch.rollout_scenario(base, i) for i in range(k)]
    fast.fly(flown[:2])  # load the kernels, untimed
    build = fly = math.inf
    for _ in range(repeat):
        started = time.process_time()
        engine.build_rollouts(flown, False, False, None)
        build = min(build, time.process_time() - started)
        started = time.process_time()
        fast.fly(flown, parallel=False)
        fly = min(fly, time.process_time() - started)
    return build / k * 1e6, fly / k * 1e6


def controller_us(repeat: int) -> tuple[float, float]:
    """Microseconds per decision plus update of the guarded Q-learner: the reference's ``act`` and the
    fast engine's ``_guard_act``, on states of a real flight."""
    flown = scenario(2.0)
    flight = sim.build(flown)
    state = flight.aircraft.reset(flight.initial)
    command = flight.controller.reset(state)
    states = []
    for _ in range(2000):
        state = flight.aircraft.step(command, 0.001)
        command = flight.controller.act(state)
        states.append(state)
    best_reference = math.inf
    for _ in range(repeat):
        controller = sim.build(flown).controller
        controller.reset(states[0])
        started = time.perf_counter()
        for s in states[1:]:
            controller.act(s)
        best_reference = min(best_reference, (time.perf_counter() - started) / (len(states) - 1))

    rollout = engine._Rollout(flown, keep_trajectory=False, keep_thermals=False, out_dir=None)
    work = engine._Batch([rollout], 1)
    work.feed()
    kernels.advance_serial(*work.kernel_arguments())  # the reset and one step: a state to decide on
    n = 200_000
    args = (work.params, work.st, work.theta, work.phi_prev, work.uniforms, work.F, work.q, work.eff)
    kernels.decide_many(*args, 10, 0.001)
    best_fast = math.inf
    for _ in range(repeat):
        started = time.perf_counter()
        kernels.decide_many(*args, n, 0.001)
        best_fast = min(best_fast, (time.perf_counter() - started) / n)
    return best_reference * 1e6, best_fast * 1e6


def peak_rss_mb(command: list[str]) -> float:
    """Peak RSS of ``command`` alone: a wrapper process runs it and reads RUSAGE_CHILDREN."""
    wrapper = (
        "import resource, subprocess, sys\n"
        "code = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL).returncode\n"
        "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\n"
        "sys.exit(code)\n"
    )
    done = subprocess.run([sys.executable, "-c", wrapper, *command], capture_output=True, text=True, cwd=REPO)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed:\n{done.stderr}")
    return int(done.stdout.split()[-1]) / 1024.0  # Linux reports KiB


def reference_rss_command(duration_s: float, out_dir: Path) -> list[str]:
    overrides = [f"duration_s={duration_s}", *DEFAULT_LOGGING, "logging.format=parquet"]
    sets = [arg for o in overrides for arg in ("--set", o)]
    return [
        sys.executable, "-m", "soarlab.cli", "run", "scenarios/long_flight.yaml", *sets, "--no-figures",
        "--no-progress", "--out", str(out_dir),
    ]  # fmt: skip


def fast_rss_command(duration_s: float, out_dir: Path) -> list[str]:
    code = (
        "import sys\n"
        "from pathlib import Path\n"
        "from soarlab import fast\n"
        "from soarlab.scenario import load_scenario\n"
        f"overrides = {['logging.figures=false', f'duration_s={duration_s}', *DEFAULT_LOGGING]!r}\n"
        "s = load_scenario(Path('scenarios/long_flight.yaml'), overrides)\n"
        "fast.run(s, Path(sys.argv[1]))\n"
    )
    return [sys.executable, "-c", code, str(out_dir)]


def rss_rows(mode: str, durations_s: tuple[float, float]) -> list[Row]:
    rows = []
    short, long = sorted(durations_s)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        if mode in ("fast", "reference"):
            a = peak_rss_mb(reference_rss_command(short, root / "ref_short"))
            b = peak_rss_mb(reference_rss_command(long, root / "ref_long"))
            slope = max(0.0, (b - a) / (long - short))
            hour = b + slope * (HOUR_S - long)
            rows.append(
                Row(
                    "peak RSS, 1 h at 1 kHz: soarlab run (reference loop)",
                    hour,
                    "MB",
                    target=f"< {RSS_LIMIT_MB:.0f} MB",
                    met=hour < RSS_LIMIT_MB,
                    note=f"extrapolated: {a:.0f} MB at {short:g} s, {b:.0f} MB at {long:g} s, "
                    f"{slope * 3600:.1f} MB/h",
                )
            )
        if mode == "reference-full":
            hour = peak_rss_mb(reference_rss_command(HOUR_S, root / "ref_hour"))
            rows.append(
                Row(
                    "peak RSS, 1 h at 1 kHz: soarlab run (reference loop)",
                    hour,
                    "MB",
                    target=f"< {RSS_LIMIT_MB:.0f} MB",
                    met=hour < RSS_LIMIT_MB,
                    note="the full hour",
                )
            )
        if mode == "fast":
            hour = peak_rss_mb(fast_rss_command(HOUR_S, root / "fast_hour"))
            rows.append(
                Row(
                    "peak RSS, 1 h at 1 kHz: soarlab.fast.run",
                    hour,
                    "MB",
                    target=f"< {RSS_LIMIT_MB:.0f} MB",
                    met=hour < RSS_LIMIT_MB,
                    note="the full hour, run directory written",
                )
            )
    return rows


# ---------------------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="flights 5 times shorter (noisier)")
    parser.add_argument("--repeat", type=int, default=3, help="timings per rate; the best is kept")
    parser.add_argument("--rss", choices=("fast", "reference", "reference-full", "none"), default="fast")
    parser.add_argument(
        "--rss-durations", type=float, nargs=2, default=(240.0, 480.0), metavar=("S1", "S2"),
        help="the two reference-loop flights the 1-hour RSS is extrapolated from (default 240 480)",
    )  # fmt: skip
    parser.add_argument("--out", type=Path, default=None, help="also write the table as JSON here")
    args = parser.parse_args(argv)
    scale = 0.2 if args.quick else 1.0
    repeat = max(1, args.repeat)
    load_before = os.getloadavg()

    fast.fly([scenario(0.01)])  # load (or compile) the kernels before timing anything
    fast.fly([scenario(0.01), scenario(0.01)])
    bare = bare_jsbsim(int(100_000 * scale))
    bare_timings = [best_rate(bare, repeat)]  # before the first row, then after each row
    measured: list[tuple[str, float, float, str, str]] = []
    rows: list[Row] = []

    def add(name: str, work: Callable[[], int], key: str = "", note: str = "") -> None:
        try:
            rate, cpu_rate = best_rate(work, repeat)
        except Exception as error:  # e.g. the JSBSim backend, another engineer's work in progress
            rate, cpu_rate, note = math.nan, math.nan, f"failed: {error}"
        measured.append((name, rate, cpu_rate, key, note))
        bare_timings.append(best_rate(bare, repeat))

    add("bare JSBSim fdm.run(), bundled sgs126, 1 kHz", bare_jsbsim(int(50_000 * scale), "sgs126"))
    add("reference loop (soarlab.sim), point mass", reference_loop(5.0 * scale), note="5 s flight")
    add("fast, single roll-out", fast_batch(1, 100.0 * scale), "single", note="end to end")
    add(
        "fast, single roll-out without thermals",
        fast_batch(1, 100.0 * scale, None, "atmosphere.thermals.count=0"),
        note="what the field costs: the row above minus this one (per step: 1/rate)",
    )
    for k, duration in ((1, 100.0), (10, 100.0), (50, 40.0), (500, 10.0)):
        note = f"roll-out-steps/s, {duration * scale:g} s roll-outs, end to end"
        add(f"fast, batch of K = {k} in lockstep", fast_batch(k, duration * scale), f"batch {k}", note)
    reference_us, fast_us = controller_us(repeat)
    build_us, one_step_us = rollout_costs_us(500, repeat)
    add(
        "JSBSim backend, full step (wind, loops, state)",
        backend_steps(int(50_000 * scale)),
        "jsbsim step",
        note="JSBSimGlider.step in still air, beeler_glider, 1 kHz",
    )
    add(
        "JSBSim backend, full loop with the Q-learner",
        fast_batch(1, 20.0 * scale, "jsbsim"),
        "jsbsim loop",
        note="soarlab.fast (jsbsim_loop), beeler_glider, 1 kHz, end to end",
    )
    add(
        "JSBSim backend, reference loop with the Q-learner",
        reference_loop(2.0 * scale, "jsbsim"),
        note="soarlab.sim, build_aircraft('jsbsim', ...), beeler_glider",
    )
    best, best_cpu = max(rate for rate, _ in bare_timings), max(cpu for _, cpu in bare_timings)
    slowest = min(rate for rate, _ in bare_timings)
    rows.append(
        Row("bare JSBSim fdm.run(), Beeler twin, 1 kHz", best, "steps/s", 1.0, "", None,
            f"the fastest of {len(bare_timings)} timings, one beside each row ({slowest:.0f} to {best:.0f})",
            best_cpu, 1.0, 1.0)
    )  # fmt: skip
    for i, (name, rate, cpu_rate, key, note) in enumerate(measured):
        target = TARGETS.get(key)
        before, after = bare_timings[i], bare_timings[i + 1]
        reference, reference_cpu = max(before[0], after[0]), max(before[1], after[1])
        ratio = rate / reference
        met = None if target is None or math.isnan(rate) else ratio >= target
        beside = f"bare beside it {reference:.0f}"
        rows.append(
            Row(name, rate, "steps/s", ratio, "" if target is None else f">= {target:g}x", met,
                f"{note}; {beside}" if note else beside, cpu_rate, cpu_rate / reference_cpu, rate / best)
        )  # fmt: skip
    rows.append(Row("controller decision + update, reference", reference_us, "us", note="ArenaGuard.act"))
    rows.append(Row("controller decision + update, fast", fast_us, "us", note="kernels._guard_act"))
    for name, value, note in (
        ("building a roll-out of a batch", build_us, "CPU us per roll-out, K = 500: engine.build_rollouts"),
        ("one-step roll-out, end to end", one_step_us,
         "CPU us per roll-out, K = 500 one-step flights: build, first noise block, summary"),
    ):  # fmt: skip
        target = f"<= {BUILD_TARGET_US:g} us"
        rows.append(Row(name, value, "us", None, target, value <= BUILD_TARGET_US, note))
    if args.rss != "none":
        rows += rss_rows(args.rss, tuple(args.rss_durations))

    print_table(rows, load_before, os.getloadavg(), args)
    if args.out is not None:
        args.out.write_text(json.dumps([row.__dict__ for row in rows], indent=1) + "\n")
    return 0


def print_table(rows: list[Row], load_before, load_after, args) -> None:
    width = max(len(row.name) for row in rows)
    print(
        f"soarlab speed ({'quick' if args.quick else 'full'}, best of {args.repeat}, rss: {args.rss}); "
        f"load average {load_before[0]:.2f} -> {load_after[0]:.2f} on {os.cpu_count()} CPUs"
    )
    print(
        f"{'measurement':{width}s}  {'value':>10s}  {'unit':7s}  {'x JSBSim':>8s}  {'target':>8s}  met  "
        f"{'x best':>6s}  {'per CPU-s':>10s}  {'x JSBSim':>8s}  note"
    )
    for row in rows:
        value = f"{row.value:10.3f}" if row.unit == "us" else f"{row.value:10.0f}"
        ratio = "" if row.ratio is None else f"{row.ratio:8.2f}"
        met = "" if row.met is None else ("yes" if row.met else "NO")
        cpu = "" if row.per_cpu_s is None else f"{row.per_cpu_s:10.0f}"
        cpu_ratio = "" if row.per_cpu_ratio is None else f"{row.per_cpu_ratio:8.2f}"
        best = "" if row.ratio_to_best is None else f"{row.ratio_to_best:6.2f}"
        line = f"{row.name:{width}s}  {value}  {row.unit:7s}  {ratio:>8s}  {row.target:>8s}  {met:3s}"
        print(f"{line}  {best:>6s}  {cpu:>10s}  {cpu_ratio:>8s}  {row.note}")


if __name__ == "__main__":
    sys.exit(main())
