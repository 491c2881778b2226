"""Convergence of the learner's parameters over a batch of roll-outs (paper section 6, MODELS.md §5).

The paper estimates ``theta_opt_hat`` "with the value [the parameters] take after the convergence of
the algorithm" and plots ``||theta_t - theta_opt_hat||_2`` over 50 roll-outs, mean and standard
deviation (its Figure 3). soarlab makes that concrete:

1. Every roll-out's theta log (``theta.*``, written at ``logging.theta_rate_hz``) is interpolated
   linearly onto one common time grid ``t_k = k dt`` from 0 to the longest roll-out's end; a roll-out
   that ended earlier (ground contact) is NaN after its end.
2. ``theta_opt_hat`` is the mean over roll-outs of each roll-out's mean theta over the last
   ``tail_s`` seconds of the grid (default 20 s). Why 20 s: the paper reports settling in 30-40 s of a
   100 s flight, so the last 20 s lie well after it; with constant learning and exploration rates theta
   never stops moving, and a 20 s window averages that jitter while staying clear of the transient.
   Only roll-outs that cover the whole window contribute.
3. ``e_j(t) = ||theta_j(t) - theta_opt_hat||_2`` for every roll-out ``j``; its mean and sample standard
   deviation (ddof = 1) across the roll-outs present at each ``t``.
4. The settling time is the first time after which the mean error stays at or below ``fraction``
   (default 10 %) of its initial value ``mean(t_0)``: with ``k`` the last grid index where the mean is
   above that threshold, the crossing between ``t_k`` and ``t_{k+1}``, interpolated linearly in
   ``log(mean)`` (exact for an exponential decay). NaN if the mean is above the threshold at the end
   (it never settles within the flight).
5. Whether theta still moves at the end: the tail drift, the mean over roll-outs of
   ``||theta_j(T) - theta_j(T - tail_s)||_2``. If it exceeds the settling band ``fraction * mean(t_0)``,
   ``theta_opt_hat`` is not a converged value (the error then dips to zero inside the window merely
   because theta passes through its own window mean) and every output says so.

``run_chain`` flies the paper's sequence still_air -> thermal_birth -> thermal_death as batches, each
later scenario warm-started (``controller.warm_start``) from the previous one's ``theta_opt_hat``.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from soarlab.errors import ParameterError, SoarlabError, check_positive, check_range

DEFAULT_TAIL_S: Final = 20.0
DEFAULT_FRACTION: Final = 0.1
THETA_OPT_HAT: Final = "theta_opt_hat.json"


@dataclass(frozen=True)
class Convergence:
    """The convergence of theta over one batch (module docstring, steps 1-4).

    ``error`` has shape (roll-outs, grid); ``mean``, ``std`` and ``count`` (roll-outs present) are over
    its first axis; ``theta_opt_hat`` is flat (a per-action theta of (9, 15) is raveled as in the log).
    """

    t_s: NDArray[np.float64]
    error: NDArray[np.float64]
    mean: NDArray[np.float64]
    std: NDArray[np.float64]
    count: NDArray[np.int64]
    theta_opt_hat: NDArray[np.float64]
    tail_s: float
    fraction: float
    settling_time_s: float
    n_tail: int
    """Roll-outs that cover the tail window (those averaged into ``theta_opt_hat``)."""
    tail_drift: float
    """Mean over those roll-outs of ``||theta_j(T) - theta_j(T - tail_s)||_2``: how far theta still moves
    within the tail window."""

    @property
    def converged_in_tail(self) -> bool:
        """Whether theta moved less within the tail window than the settling band ``fraction * mean(t_0)``.
        If not, ``theta_opt_hat`` is not a converged value (theta still drifts) and the settling time,
        measured against it, does not mean convergence."""
        return bool(self.tail_drift <= self.fraction * self.mean[0])


def theta_columns(theta_log: Any) -> list[str]:
    """``theta_0 .. theta_{n-1}`` of a theta log, checked to be complete."""
    names = [c for c in theta_log.columns if str(c).startswith("theta_") and str(c)[6:].isdigit()]
    expected = [f"theta_{i}" for i in range(len(names))]
    if not names or sorted(names, key=lambda c: int(c[6:])) != expected:
        raise ParameterError(
            f"theta_log: expected columns theta_0..theta_(n-1), got {list(theta_log.columns)}"
        )
    return expected


def theta_on_grid(theta_log: Any, t_grid: ArrayLike) -> NDArray[np.float64]:
    """The log's theta at each grid time, shape (grid, components): linear interpolation between
    logged rows, NaN outside the logged time span."""
    t_log = np.asarray(theta_log["t_s"], dtype=float)
    if t_log.size == 0 or np.any(np.diff(t_log) < 0.0):
        raise ParameterError("theta_log.t_s: expected at least one row, with non-decreasing times")
    # A row repeated at the same time (the loop's forced final record) carries no new information.
    fresh = np.r_[True, np.diff(t_log) > 0.0]
    t_log = t_log[fresh]
    values = np.asarray(theta_log[theta_columns(theta_log)], dtype=float)[fresh]
    grid = np.asarray(t_grid, dtype=float)
    out = np.empty((grid.size, values.shape[1]))
    for i in range(values.shape[1]):
        out[:, i] = np.interp(grid, t_log, values[:, i])
    # A grid point within a hair of the log's ends counts as inside: logged times carry round-off.
    slack = 1e-9 * max(1.0, float(np.abs(t_log).max()))
    out[(grid < t_log[0] - slack) | (grid > t_log[-1] + slack)] = math.nan
    return out


def common_grid(theta_logs: Sequence[Any], dt_s: float | None = None) -> NDArray[np.float64]:
    """``t_k = k dt`` from 0 to the longest log's end; ``dt`` defaults to the first log's median step."""
    if not theta_logs:
        raise ParameterError("theta_logs: expected at least one roll-out's theta log, got none")
    if dt_s is None:
        t_first = np.asarray(theta_logs[0]["t_s"], dtype=float)
        if t_first.size < 2:
            raise ParameterError("theta_logs[0]: expected at least 2 rows to infer the grid step")
        dt_s = float(np.median(np.diff(t_first)))
    dt = check_positive("dt_s", dt_s)
    t_end = max(float(np.asarray(log["t_s"], dtype=float)[-1]) for log in theta_logs)
    n = math.floor(t_end / dt + 1e-9) + 1
    return np.arange(n) * dt


def theta_opt_hat(
    thetas: NDArray[np.float64], t_s: NDArray[np.float64], tail_s: float
) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_]]:
    """Mean over roll-outs of each one's mean theta over the grid times ``t_end - tail_s <= t <= t_end``.

    ``thetas`` has shape (roll-outs, grid, components). Returns ``(theta_opt_hat, used, window)``: the
    estimate, the roll-outs averaged (those with no NaN in the window; a roll-out that ended early is
    left out) and the grid points of the window.
    """
    tail = check_positive("tail_s", tail_s)
    if tail > t_s[-1] - t_s[0]:
        raise ParameterError(
            f"tail_s: the tail window must fit in the flights ({t_s[-1] - t_s[0]:g} s), got {tail_s!r}"
        )
    window = t_s >= t_s[-1] - tail - 1e-9 * max(1.0, abs(float(t_s[-1])))
    tails = thetas[:, window, :]
    complete = np.all(np.isfinite(tails), axis=(1, 2))
    if not np.any(complete):
        raise ParameterError(
            f"tail_s: no roll-out covers the last {tail:g} s (all ended earlier); shorten tail_s"
        )
    return tails[complete].mean(axis=1).mean(axis=0), complete, window


def settling_time(t_s: ArrayLike, mean: ArrayLike, fraction: float = DEFAULT_FRACTION) -> float:
    """First time after which ``mean`` stays at or below ``fraction * mean[0]`` (module docstring, step 4).

    NaN if the last finite value is above the threshold, or if ``mean[0]`` is not finite. Points where
    ``mean`` is NaN (no roll-out present) are skipped.
    """
    frac = check_range("fraction", fraction, 0.0, 1.0, low_open=True)
    t = np.asarray(t_s, dtype=float)
    m = np.asarray(mean, dtype=float)
    if t.shape != m.shape or t.ndim != 1 or t.size == 0:
        raise ParameterError(f"t_s, mean: expected two 1-D arrays of one length, got {t.shape} and {m.shape}")
    if not math.isfinite(m[0]):
        return math.nan
    keep = np.isfinite(m)
    t, m = t[keep], m[keep]
    threshold = frac * m[0]
    above = np.flatnonzero(m > threshold)
    if above.size == 0:
        return float(t[0])
    k = int(above[-1])
    if k == m.size - 1:
        return math.nan
    m_k, m_next = m[k], m[k + 1]
    if m_next > 0.0:
        share = math.log(m_k / threshold) / math.log(m_k / m_next)
    else:
        share = (m_k - threshold) / (m_k - m_next)
    return float(t[k] + share * (t[k + 1] - t[k]))


def analyse(
    theta_logs: Sequence[Any],
    *,
    tail_s: float = DEFAULT_TAIL_S,
    fraction: float = DEFAULT_FRACTION,
    dt_s: float | None = None,
) -> Convergence:
    """The convergence of a batch from its roll-outs' theta logs (DataFrames with ``t_s``, ``theta_i``)."""
    t_s = common_grid(theta_logs, dt_s)
    thetas = np.stack([theta_on_grid(log, t_s) for log in theta_logs])
    hat, used, window = theta_opt_hat(thetas, t_s, tail_s)
    first, last = np.flatnonzero(window)[[0, -1]]
    drift = float(np.linalg.norm(thetas[used, last] - thetas[used, first], axis=1).mean())
    error = np.linalg.norm(thetas - hat, axis=2)
    present = np.isfinite(error)
    count = present.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(count > 0, np.where(present, error, 0.0).sum(axis=0) / count, math.nan)
        sq = np.where(present, (error - mean) ** 2, 0.0).sum(axis=0)
        std = np.where(count > 1, np.sqrt(sq / (count - 1)), math.nan)
    return Convergence(
        t_s=t_s,
        error=error,
        mean=mean,
        std=std,
        count=count.astype(np.int64),
        theta_opt_hat=hat,
        tail_s=float(tail_s),
        fraction=float(fraction),
        settling_time_s=settling_time(t_s, mean, fraction),
        n_tail=int(used.sum()),
        tail_drift=drift,
    )


def analyse_batch(
    batch_dir: str | Path,
    n_rollouts: int | None = None,
    *,
    tail_s: float = DEFAULT_TAIL_S,
    fraction: float = DEFAULT_FRACTION,
) -> Convergence:
    """``analyse`` over the theta logs of a batch directory's roll-outs ``0 .. n_rollouts-1`` (default:
    all finished ones), on a grid at the scenario's ``logging.theta_rate_hz``."""
    from soarlab import batch

    manifest = batch.read_batch_manifest(batch_dir)
    indices = batch.finished_rollouts(batch_dir)
    if n_rollouts is not None:
        missing = sorted(set(range(n_rollouts)) - set(indices))
        if missing:
            raise SoarlabError(f"{batch_dir}: roll-outs {missing[:10]} are not finished; run the batch first")
        indices = list(range(n_rollouts))
    if not indices:
        raise SoarlabError(f"{batch_dir}: no finished roll-outs")
    rate_hz = float(manifest["scenario"]["logging"]["theta_rate_hz"])
    logs = [batch.read_rollout_table(batch_dir, i, "theta") for i in indices]
    return analyse(logs, tail_s=tail_s, fraction=fraction, dt_s=1.0 / rate_hz)


def write_theta_like(path: str | Path, theta: ArrayLike, template: str | Path) -> Path:
    """Write ``theta`` as a warm-start file (``QLearningController.save_theta`` format), with the
    reading, shape and observation scales of the theta file ``template``; atomically."""
    from soarlab.control.features import ObservationScales
    from soarlab.control.q_learning import save_theta

    document = json.loads(Path(template).read_text())
    shape = tuple(document["shape"])
    array = np.asarray(theta, dtype=float)
    if array.size != math.prod(shape):
        raise ParameterError(f"theta: {array.size} values do not fit the template's shape {shape}")
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        save_theta(
            tmp,
            array.reshape(shape),
            reading=document["reading"],
            scales=ObservationScales(**document["scales"]),
        )
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return path


# -- the paper's chain of scenarios -------------------------------------------------------------------


@dataclass(frozen=True)
class ChainStep:
    """One scenario of the chain: its batch, its convergence and where its warm start came from."""

    name: str
    batch_dir: Path
    convergence: Convergence
    warm_start: Path | None
    theta_opt_hat_path: Path | None


@dataclass(frozen=True)
class ChainResult:
    out_dir: Path
    steps: tuple[ChainStep, ...]
    figure_path: Path | None
    settling_path: Path
    curves_path: Path
    report_path: Path
    statement: str


def resolve_scenario_path(name: str) -> Path:
    """A scenario file given as a path, or a name in ``./scenarios/`` or the source tree's ``scenarios/``."""
    candidates = [Path(name)]
    if not name.endswith((".yaml", ".yml")):
        stem = f"{name}.yaml"
        candidates += [Path("scenarios") / stem, Path(__file__).resolve().parents[1] / "scenarios" / stem]
    for path in candidates:
        if path.is_file():
            return path
    raise SoarlabError(
        f"--scenarios: no scenario file {name!r} (looked at {', '.join(str(c) for c in candidates)})"
    )


def _check_chain(
    scenarios: Sequence[str],
    overrides: Sequence[str],
    seed: int | None,
    backend: str | None,
    tail_s: float,
    fraction: float,
) -> None:
    """What ``run_chain``'s analysis would refuse after a batch, refused before any is flown: every
    scenario loads, the settling fraction is in (0, 1] and the tail window fits in every flight."""
    from soarlab.scenario import load_scenario

    check_positive("tail_s", tail_s)
    check_range("fraction", fraction, 0.0, 1.0, low_open=True)
    for name in scenarios:
        scenario = load_scenario(resolve_scenario_path(name), list(overrides), seed=seed, backend=backend)
        if tail_s > scenario.duration_s:
            raise ParameterError(
                f"tail_s: the tail window must fit in the flights ({scenario.id}: duration_s "
                f"{scenario.duration_s:g} s), got {tail_s!r}; pass a shorter --tail-s or a longer duration_s"
            )


def run_chain(
    scenarios: Sequence[str],
    out_dir: str | Path,
    n_rollouts: int,
    *,
    overrides: Sequence[str] = (),
    seed: int | None = None,
    backend: str | None = None,
    warm_start: bool = True,
    workers: int | None = None,
    tail_s: float = DEFAULT_TAIL_S,
    fraction: float = DEFAULT_FRACTION,
    keep_logs: bool = False,
    progress: bool = False,
    on_batch: Callable[[Any], None] | None = None,
    draw: Callable[[Mapping[str, Convergence], Path], Path] | None = None,
) -> ChainResult:
    """Fly a batch of each scenario in order into ``out_dir/<id>/`` (resuming what is there), analyse
    its convergence and, with ``warm_start``, start every later scenario's learner from the previous
    one's ``theta_opt_hat`` (``controller.warm_start``). Writes ``settling_times.csv``,
    ``convergence_curves.csv`` and ``convergence.json`` (what was done) into ``out_dir``, and
    ``convergence.png`` (the paper's Figure 3) with ``draw(curves, path)`` when given one (the command
    gives ``report.model_figures.convergence_plot``: a study leaves drawing to the reports)."""
    from soarlab import batch as batches
    from soarlab.scenario import load_scenario

    if not scenarios:
        raise ParameterError("scenarios: expected at least one scenario, got none")
    _check_chain(scenarios, overrides, seed, backend, tail_s, fraction)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    steps: list[ChainStep] = []
    previous_hat: Path | None = None
    seen: set[str] = set()
    for name in scenarios:
        path = resolve_scenario_path(name)
        start = previous_hat if warm_start else None
        extra = [] if start is None else [f"controller.warm_start={json.dumps(str(start))}"]
        scenario = load_scenario(path, [*overrides, *extra], seed=seed, backend=backend)
        if scenario.id in seen:
            raise ParameterError(f"scenarios: {scenario.id!r} appears twice; each needs its own batch")
        seen.add(scenario.id)
        batch_dir = out_dir / scenario.id
        result = batches.run_batch(
            scenario, batch_dir, n_rollouts, workers=workers, keep_logs=keep_logs, progress=progress
        )
        if on_batch is not None:
            on_batch(result)
        conv = analyse_batch(batch_dir, n_rollouts, tail_s=tail_s, fraction=fraction)
        template = batches.rollout_dir(batch_dir, 0) / "theta_final.json"
        hat_path = (
            write_theta_like(batch_dir / THETA_OPT_HAT, conv.theta_opt_hat, template)
            if template.exists()
            else None
        )
        steps.append(ChainStep(scenario.id, batch_dir, conv, start, hat_path))
        previous_hat = hat_path.resolve() if hat_path is not None else None

    curves = {step.name: step.convergence for step in steps}
    figure_path = None if draw is None else draw(curves, out_dir / "convergence.png")
    settling_path = _write_settling_table(out_dir / "settling_times.csv", steps, n_rollouts)
    curves_path = _write_curves(out_dir / "convergence_curves.csv", steps)
    statement = describe_chain(steps, n_rollouts, warm_start=warm_start)
    report_path = out_dir / "convergence.json"
    from soarlab import runs

    runs.atomic_write_json(
        report_path,
        {
            "statement": statement,
            "rollouts": n_rollouts,
            "tail_s": tail_s,
            "fraction": fraction,
            "warm_start_chain": warm_start,
            "overrides": list(overrides),
            "steps": [
                {
                    "scenario": step.name,
                    "batch_dir": str(step.batch_dir),
                    "warm_start": None if step.warm_start is None else str(step.warm_start),
                    "theta_opt_hat": None
                    if step.theta_opt_hat_path is None
                    else str(step.theta_opt_hat_path),
                    "settling_time_s": _json_float(step.convergence.settling_time_s),
                    "initial_mean_error": _json_float(step.convergence.mean[0]),
                    "rollouts_in_tail": step.convergence.n_tail,
                    "tail_drift": step.convergence.tail_drift,
                    "converged_in_tail": step.convergence.converged_in_tail,
                }
                for step in steps
            ],
            "files": {
                "figure": None if figure_path is None else figure_path.name,
                "settling_times": settling_path.name,
                "curves": curves_path.name,
            },
        },
    )
    return ChainResult(out_dir, tuple(steps), figure_path, settling_path, curves_path, report_path, statement)


def describe_chain(steps: Sequence[ChainStep], n_rollouts: int, *, warm_start: bool) -> str:
    """What was done, in words, for the command's output and ``convergence.json``."""
    if not steps:
        return "nothing was flown"
    conv = steps[0].convergence
    lines = [
        f"Flew {n_rollouts} roll-outs of each of {', '.join(s.name for s in steps)} "
        f"(roll-out seeds derived from each scenario's seed).",
        f"theta_opt_hat = mean over the roll-outs of each one's mean theta over the last {conv.tail_s:g} s; "
        f"the error is ||theta_t - theta_opt_hat||_2, mean and sample std across the roll-outs; the "
        f"settling time is the first time after which the mean error stays at or below "
        f"{100 * conv.fraction:g} % of its value at t = 0.",
    ]
    if warm_start and len(steps) > 1:
        chain = " -> ".join(s.name for s in steps)
        lines.append(
            f"Warm starts: {chain}; each later scenario's learner starts from the previous scenario's "
            "theta_opt_hat (controller.warm_start), as the paper's sequence implies."
        )
    else:
        lines.append("No warm starts: every learner starts from the scenario's own theta (zeros by default).")
    for step in steps:
        st = step.convergence.settling_time_s
        settle = "never settles within the flight" if math.isnan(st) else f"settles at {st:.1f} s"
        lines.append(
            f"  {step.name:<16} initial mean error {step.convergence.mean[0]:.3g}, "
            f"|theta_opt_hat| {np.linalg.norm(step.convergence.theta_opt_hat):.3g}, {settle}"
        )
        if not step.convergence.converged_in_tail:
            lines.append(
                f"  {'':<16} warning: theta still moves by {step.convergence.tail_drift:.3g} within the "
                f"last {step.convergence.tail_s:g} s (more than the settling band "
                f"{step.convergence.fraction * step.convergence.mean[0]:.3g}): theta_opt_hat is not a "
                "converged value, so neither is the settling time a convergence time"
            )
    return "\n".join(lines)


def _write_settling_table(path: Path, steps: Sequence[ChainStep], n_rollouts: int) -> Path:
    import pandas as pd

    from soarlab import runs

    frame = pd.DataFrame(
        {
            "scenario": [s.name for s in steps],
            "rollouts": [n_rollouts] * len(steps),
            "warm_start_from": ["" if s.warm_start is None else s.warm_start.parent.name for s in steps],
            "tail_s": [s.convergence.tail_s for s in steps],
            "fraction": [s.convergence.fraction for s in steps],
            "initial_mean_error": [float(s.convergence.mean[0]) for s in steps],
            "final_mean_error": [
                float(s.convergence.mean[np.isfinite(s.convergence.mean)][-1]) for s in steps
            ],
            "theta_opt_hat_norm": [float(np.linalg.norm(s.convergence.theta_opt_hat)) for s in steps],
            "settling_time_s": [s.convergence.settling_time_s for s in steps],
            "tail_drift": [s.convergence.tail_drift for s in steps],
            "converged_in_tail": [s.convergence.converged_in_tail for s in steps],
        }
    )
    return runs.atomic_write_bytes(path, frame.to_csv(index=False, lineterminator="\n").encode("utf-8"))


def _write_curves(path: Path, steps: Sequence[ChainStep]) -> Path:
    import pandas as pd

    from soarlab import runs

    frames = [
        pd.DataFrame(
            {
                "scenario": s.name,
                "t_s": s.convergence.t_s,
                "mean_error": s.convergence.mean,
                "std_error": s.convergence.std,
                "rollouts": s.convergence.count,
            }
        )
        for s in steps
    ]
    data = pd.concat(frames, ignore_index=True).to_csv(index=False, lineterminator="\n")
    return runs.atomic_write_bytes(path, data.encode("utf-8"))


def _json_float(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None
