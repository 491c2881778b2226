"""Copy the small, citable part of a convergence chain (``soarlab convergence``) into the repository.

    python -m soarlab.report.export CHAIN_DIR DEST_DIR

writes into DEST_DIR the Figure 3 PNG, the settling times, ``convergence.json`` (with the batch
directories as they were), and for each scenario its roll-out table as CSV and its theta_opt_hat.
``index.json`` names the git revision and seed of every batch, so each number stays traceable to
the run that produced it. The per-roll-out logs stay in CHAIN_DIR.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

from soarlab import runs


def export_chain(chain_dir: Path, dest: Path) -> list[Path]:
    chain = json.loads((chain_dir / "convergence.json").read_text())
    dest.mkdir(parents=True, exist_ok=True)
    written = []
    for name in ("convergence.png", "convergence.json", "settling_times.csv"):
        written.append(Path(shutil.copy2(chain_dir / name, dest / name)))
    index = {"chain": str(chain_dir), "statement": chain.get("statement", ""), "batches": []}
    for step in chain["steps"]:
        batch_dir = chain_dir / Path(step["batch_dir"]).name
        scenario_id = step["scenario"]
        manifest = json.loads((batch_dir / "batch_manifest.json").read_text())
        table = runs.read_table(batch_dir, "batch")
        csv = dest / f"{scenario_id}_rollouts.csv"
        runs.atomic_write_bytes(csv, table.to_csv(index=False, lineterminator="\n").encode("utf-8"))
        theta = dest / f"{scenario_id}_theta_opt_hat.json"
        shutil.copy2(batch_dir / "theta_opt_hat.json", theta)
        written += [csv, theta]
        index["batches"].append(
            {
                "scenario": scenario_id,
                "backend": manifest.get("backend"),
                "seed": manifest.get("seed"),
                "rollouts": manifest.get("rollouts"),
                "git_revision": manifest.get("git_revision"),
                "soarlab_version": manifest.get("soarlab_version"),
                "table": csv.name,
            }
        )
    written.append(runs.atomic_write_json(dest / "index.json", index))
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m soarlab.report.export", description=__doc__)
    parser.add_argument("chain_dir", type=Path, help="output directory of soarlab convergence")
    parser.add_argument("dest", type=Path, help="where to copy the small results")
    args = parser.parse_args(argv)
    for path in export_chain(args.chain_dir, args.dest):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
