"""Why a thermalling baseline does or does not stay up: its thermal encounters, entries, circles and
exits, per roll-out, from the fast engine's trajectory log (docs/baselines.md, "Why ekf_thermal does
not stay up").

For each roll-out ``0..N-1`` of the scenario (``rollout_seed(seed, i)``; pass a development ``--seed``,
never the reported one, when choosing anything from this) it flies the controller and counts:

- **encounters** at each threshold ``w``: passes where the updraft at the glider, ``wind_up_mps``
  averaged over ``SMOOTH_S`` (it carries the field's 0.1 m/s noise), exceeds ``w`` m/s, merged when
  less than ``MERGE_S`` apart; ``netto>w``: the same for the controller's netto reading (``netto_mps``,
  ekf_thermal only);
- for each encounter above ``ENTRY_W_MPS``: whether the controller was circling during it (or within
  ``ENTRY_LAG_S`` after), and if not, why not: ``guard`` (the arena guard flew), ``lockout`` (fewer
  than ``min_cruise_s`` since the last exit), ``below`` (the trigger, netto low-passed as the
  controller does, never exceeded the expected thermalling sink plus ``vspeed_mps``);
- **circles** in thermal mode (the turned course over 2 pi) and the height they gained;
- **exits**, by cause: ``guard``, ``faded`` (the logged estimate's thermalability ``W exp(-(r/R)^2) -
  sink`` below ``mccready_mps``), else ``climb`` (the smoothed climb went negative). Approximate: both
  are recomputed from the 20 Hz log, so an exit right on a threshold can be labelled either way (switch
  one exit off to know); ``exits_decaying``: exits where the nearest thermal's life coefficient is
  below ``DECAYING_C`` (it is dying);
- the **closest approach** to each thermal's centre (from the thermals log) and the fraction of the
  thermals alive during the flight that the glider came within ``NEAR_M`` of.

    .venv/bin/python experiments/baselines_diagnose.py scenarios/long_flight.yaml --seed 9001 \
        --rollouts 20 --controller ekf_thermal

``--params`` takes the controller's parameters as a YAML mapping (a variant); ``--out`` writes the
per-roll-out rows as CSV.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from soarlab import fast, sim
from soarlab.control import ekf_thermal as ekf
from soarlab.control.variometer import polar_sink_mps
from soarlab.scenario import load_scenario
from soarlab.scenario.rollouts import rollout_scenario

THRESHOLDS_MPS = (0.5, 1.0, 1.5)
ENTRY_W_MPS = 1.0
SMOOTH_S = 1.0
MERGE_S = 3.0
ENTRY_LAG_S = 3.0
NEAR_M = 40.0
DECAYING_C = 0.5


def segments(mask: np.ndarray, t: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges ``[i, j)`` where ``mask`` holds, merged when less than ``MERGE_S`` apart."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(np.int8), [0]))))
    runs = list(zip(edges[::2], edges[1::2], strict=True))
    merged: list[list[int]] = []
    for i, j in runs:
        if merged and t[i] - t[merged[-1][1] - 1] < MERGE_S:
            merged[-1][1] = j
        else:
            merged.append([i, j])
    return [(i, j) for i, j in merged]


def smoothed(values: np.ndarray, dt_s: float, tau_s: float) -> np.ndarray:
    """A first-order low-pass of ``values`` sampled every ``dt_s``."""
    gain = 1.0 - math.exp(-dt_s / tau_s)
    out = np.empty_like(values)
    acc = values[0]
    for k, v in enumerate(values):
        acc += gain * (v - acc)
        out[k] = acc
    return out


def diagnose(traj: pd.DataFrame, thermals: pd.DataFrame, prm: np.ndarray | None) -> dict[str, float]:
    t = traj["t_s"].to_numpy()
    dt = float(t[1] - t[0])
    w = np.convolve(
        traj["wind_up_mps"].to_numpy(), np.ones(max(1, round(SMOOTH_S / dt))) / round(SMOOTH_S / dt), "same"
    )
    circling = traj["circling"].to_numpy() > 0.5 if "circling" in traj else np.abs(traj["mu_rad"]) > 0.26
    guard = traj["guard_active"].to_numpy() > 0.5
    row: dict[str, float] = {
        "t_end_s": float(t[-1]),
        "dz_m": float(traj["z_m"].iloc[-1] - traj["z_m"].iloc[0]),
    }
    for thr in THRESHOLDS_MPS:
        row[f"enc_w>{thr}"] = len(segments(w > thr, t))
        if "netto_mps" in traj:
            row[f"enc_netto>{thr}"] = len(segments(traj["netto_mps"].to_numpy() > thr, t))
    starts = np.flatnonzero(np.diff(circling.astype(np.int8)) == 1) + 1
    ends = np.flatnonzero(np.diff(circling.astype(np.int8)) == -1) + 1
    row["entries"] = len(starts)
    # Encounters above ENTRY_W_MPS: entered, or why not.
    sink = trigger = None
    if prm is not None:
        airspeed = traj["airspeed_mps"].to_numpy()
        args = (prm[ekf.E_K], prm[ekf.E_CD0], prm[ekf.E_CDL], prm[ekf.E_CLMIN], prm[ekf.E_KIND])
        sink = np.array([polar_sink_mps(v, prm[ekf.E_BANK], *args) for v in airspeed])
        tau = -prm[ekf.E_DT] / math.log(1.0 - prm[ekf.E_TRIGGER_GAIN])
        trigger = smoothed(traj["netto_mps"].to_numpy(), dt, tau)
    counts = {"entered": 0, "guard": 0, "lockout": 0, "below": 0}
    margins = []
    for i, j in segments(w > ENTRY_W_MPS, t):
        lag = min(len(t), j + round(ENTRY_LAG_S / dt))
        if circling[i:lag].any():
            counts["entered"] += 1
            continue
        if guard[i:j].all():
            counts["guard"] += 1
            continue
        last_exit = ends[ends <= i]
        if prm is not None and last_exit.size and t[i] - t[last_exit[-1]] < prm[ekf.E_MIN_CRUISE]:
            counts["lockout"] += 1
            continue
        counts["below"] += 1
        if trigger is not None:
            margins.append(float(np.max(trigger[i:lag] - sink[i:lag])))
    row |= {f"w>{ENTRY_W_MPS}_{k}": v for k, v in counts.items()}
    row["missed_best_margin_mps"] = float(np.max(margins)) if margins else math.nan
    # Circles and height in thermal mode.
    chi = np.unwrap(traj["chi_rad"].to_numpy())
    z = traj["z_m"].to_numpy()
    turned = np.abs(np.diff(chi))[circling[1:]]
    row["circles"] = float(np.sum(turned) / (2 * math.pi))
    row["dz_circling_m"] = float(np.sum(np.diff(z)[circling[1:]]))
    # Exits by cause.
    exits = {"guard": 0, "faded": 0, "climb": 0}
    for k in ends:
        if guard[k]:
            exits["guard"] += 1
        elif prm is not None:
            W, R = traj["ekf_strength_mps"].iloc[k - 1], traj["ekf_radius_m"].iloc[k - 1]
            v = traj["airspeed_mps"].iloc[k - 1]
            r = ekf.loiter_radius_m(v, prm[ekf.E_BANK])
            able = W * math.exp(-((r / R) ** 2)) - sink[k - 1]
            exits["faded" if able < prm[ekf.E_MCCREADY] else "climb"] += 1
    row |= {f"exit_{k}": v for k, v in exits.items()}
    # Exits from a decaying thermal: the nearest thermal's life coefficient below DECAYING_C.
    decaying = 0
    for k in ends:
        now = thermals[np.isclose(thermals.t_s, round(t[k]))]
        if not now.empty:
            d = np.hypot(now.x_m - traj["x_m"].iloc[k], now.y_m - traj["y_m"].iloc[k])
            decaying += bool(now.c.to_numpy()[np.argmin(d.to_numpy())] < DECAYING_C)
    row["exits_decaying"] = decaying
    # Closest approach to each thermal alive during the flight.
    near, alive = 0, 0
    for _, th in thermals.groupby("thermal_id") if "thermal_id" in thermals else []:
        th = th[th.t_s <= t[-1]]
        if th.empty:
            continue
        alive += 1
        pos = traj.set_index("t_s")[["x_m", "y_m"]].reindex(th.t_s, method="nearest")
        d = np.hypot(pos.x_m.to_numpy() - th.x_m.to_numpy(), pos.y_m.to_numpy() - th.y_m.to_numpy())
        near += bool(np.min(d) < NEAR_M)
    row["thermals_alive"] = alive
    row[f"thermals_within_{NEAR_M:.0f}m"] = near
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", type=Path)
    parser.add_argument("--seed", type=int, required=True, help="a development seed")
    parser.add_argument("--rollouts", type=int, default=20)
    parser.add_argument("--controller", default="ekf_thermal")
    parser.add_argument("--params", default="{}", help="the controller's params, a YAML mapping")
    parser.add_argument("--backend", default="pointmass")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    params = yaml.safe_load(args.params) or {}
    flow = yaml.safe_dump(params, default_flow_style=True).strip()
    overrides = ["logging.figures=false", f"controller.type={args.controller}", f"controller.params={flow}"]
    base = load_scenario(args.scenario, overrides, seed=args.seed, backend=args.backend)
    flown = [rollout_scenario(base, i) for i in range(args.rollouts)]
    prm = sim.build(flown[0]).learner.parameters if args.controller == "ekf_thermal" else None
    results = fast.fly(flown, keep_trajectory=True, keep_thermals=True)
    if args.out is not None:  # the logs, to look at again without flying again
        args.out.parent.mkdir(parents=True, exist_ok=True)
        pd.to_pickle([(r.trajectory, r.thermals) for r in results], args.out.with_suffix(".pkl"))
    rows = [diagnose(r.trajectory, r.thermals, prm) | {"rollout": i} for i, r in enumerate(results)]
    frame = pd.DataFrame(rows)
    with pd.option_context("display.width", 250, "display.max_columns", 40):
        print(frame.to_string(index=False))
        print("median:", frame.median(numeric_only=True).to_dict())
        print("sum:", frame.sum(numeric_only=True).to_dict())
    if args.out is not None:
        frame.to_csv(args.out, index=False)


if __name__ == "__main__":
    main()
