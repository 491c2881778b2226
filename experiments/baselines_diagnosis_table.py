"""The diagnosis table of docs/baselines.md from ``experiments/baselines_diagnose.py``'s CSVs, one row
per controller or variant:

    .venv/bin/python experiments/baselines_diagnosis_table.py "climb_rule=runs/diagnose/climb_rule.csv" \
        "ekf_thermal=runs/diagnose/ekf_base.csv"

Sums are over the roll-outs (passes counted as ``baselines_diagnose.py`` counts them). ``--circles``
prints instead the climb of a circle flown exactly round a thermal's centre, from the point mass's
steady helix (``oracle.steady_turn``) and the thermal's own Allen updraft (``oracle.thermal_updraft_mps``),
for ekf_thermal's circle (ArduPilot's 30 deg at best glide, and at the thermalling alpha 4 deg below the
stall limit) against the oracle's best circle, over the ``long_flight`` thermals' range of ``w*`` and
``zi``.
"""

from __future__ import annotations

import argparse
import math

import pandas as pd


def row(label: str, d: pd.DataFrame) -> str:
    whole = int((d.t_end_s >= 1200.0 - 1e-6).sum())
    return (
        f"| {label} | {d.dz_m.median():+.0f} | {d.t_end_s.median():.0f} | {whole}/{len(d)} | "
        f"{int((d['enc_w>0.5'] == 0).sum())} | {int((d['enc_w>1.0'] == 0).sum())} | "
        f"{int(d['enc_w>1.0'].sum())} | "
        f"{int(d['w>1.0_below'].sum())} | {int(d.entries.sum())} | {d.circles.sum():.0f} | "
        f"{d.dz_circling_m.sum():+.0f} |"
    )


def circles() -> None:
    from soarlab.aircraft.airframes import BeelerAirframe
    from soarlab.control.oracle import O_CL_HI, O_CL_LO, OracleConfig, best_circle, steady_turn
    from soarlab.control.oracle import thermal_updraft_mps as updraft
    from soarlab.control.variometer import PolarCoefficients

    af = BeelerAirframe()
    prm = OracleConfig().parameters(0.001, af)
    polar = PolarCoefficients.of(af).as_tuple()
    bank = math.radians(30.0)
    glide = steady_turn(prm[O_CL_LO], bank, *polar)
    slow = steady_turn(prm[O_CL_HI], bank, *polar)
    print(
        f"| height (m) | w* (m/s) | zi (m) | 30 deg at best glide ({glide[0]:.1f} m/s, r {glide[2]:.0f} m) | "
        f"30 deg at 4 deg below stall ({slow[0]:.1f} m/s, r {slow[2]:.0f} m) | oracle's best circle |"
    )
    print("|---|---|---|---|---|---|")
    for z in (150.0, 300.0, 600.0):
        for w_star, zi in ((2.0, 1200.0), (2.5, 1400.0), (3.0, 1600.0)):
            a = updraft(glide[2], z, w_star, zi, 1.0) - glide[1]
            b = updraft(slow[2], z, w_star, zi, 1.0) - slow[1]
            climb, CL, mu, radius = best_circle(z, w_star, zi, 1.0, prm)
            V = steady_turn(CL, mu, *polar)[0]
            print(
                f"| {z:.0f} | {w_star} | {zi:.0f} | {a:+.2f} | {b:+.2f} | {climb:+.2f} "
                f"({math.degrees(mu):.0f} deg, {V:.1f} m/s, r {radius:.0f} m) |"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pairs", nargs="*", help="label=path.csv")
    parser.add_argument("--circles", action="store_true", help="the perfectly centred circles' climbs")
    args = parser.parse_args()
    if args.circles:
        circles()
        return
    print(
        "| variant | median altitude change (m) | median flight time (s) | whole flight | "
        "roll-outs with no pass > 0.5 m/s | with no pass > 1 m/s | passes > 1 m/s | "
        "of them not entered (trigger below) | entries | "
        "circles in thermal mode | height gained while circling (m) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for pair in args.pairs:
        label, path = pair.split("=", 1)
        print(row(label, pd.read_csv(path)))


if __name__ == "__main__":
    main()
