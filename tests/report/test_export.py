"""Exporting a convergence chain copies its numbers unchanged and names their provenance."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from soarlab import runs
from soarlab.convergence import run_chain
from soarlab.report.export import export_chain
from soarlab.report.model_figures import convergence_plot

TINY = ("duration_s=1", "timing.control_dt_s=0.01", "logging.theta_rate_hz=10", "logging.figures=false")


@pytest.fixture(scope="module")
def chain(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("chain")
    run_chain(
        ["still_air", "thermal_death"], out, 2, overrides=TINY, workers=1, tail_s=0.5, draw=convergence_plot
    )
    return out


def test_export_copies_every_table_unchanged(chain: Path, tmp_path: Path):
    dest = tmp_path / "results"
    export_chain(chain, dest)
    for scenario_id in ("still_air", "thermal_death"):
        exported = pd.read_csv(dest / f"{scenario_id}_rollouts.csv")
        original = runs.read_table(chain / scenario_id, "batch")
        assert len(exported) == 2
        for column in ("altitude_change_m", "energy_change_m", "mean_abs_mu_deg", "theta_norm_final"):
            assert exported[column].tolist() == pytest.approx(original[column].tolist(), rel=1e-15)
        assert json.loads((dest / f"{scenario_id}_theta_opt_hat.json").read_text()) == json.loads(
            (chain / scenario_id / "theta_opt_hat.json").read_text()
        )
    assert (dest / "settling_times.csv").read_bytes() == (chain / "settling_times.csv").read_bytes()
    assert (dest / "convergence.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_export_names_the_revision_and_seed_of_every_batch(chain: Path, tmp_path: Path):
    export_chain(chain, tmp_path)
    index = json.loads((tmp_path / "index.json").read_text())
    assert [b["scenario"] for b in index["batches"]] == ["still_air", "thermal_death"]
    for entry in index["batches"]:
        manifest = json.loads((chain / entry["scenario"] / "batch_manifest.json").read_text())
        assert entry["git_revision"] == manifest["git_revision"] and entry["git_revision"]
        assert entry["seed"] == manifest["seed"] and entry["rollouts"] == 2
