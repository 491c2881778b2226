"""soarlab compare: the report's tables hold the numbers of the runs behind them, its normalised figures
follow their formula, its figures decode, and every number names the files it came from."""

from __future__ import annotations

import base64
import io
import json
import math
import re
import shutil
import struct
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from soarlab import runs, sim
from soarlab.batch import read_batch, read_batch_manifest, rollout_dir, rollout_seed
from soarlab.cli import main
from soarlab.control.registry import controller_names
from soarlab.errors import ParameterError, SoarlabError
from soarlab.polar import FlightSettings
from soarlab.report import compare
from soarlab.scenario import load_scenario
from soarlab.studies import compare as study

SCENARIOS = Path(__file__).parents[2] / "scenarios"
SCENARIO = SCENARIOS / "thermal_birth.yaml"
# Started in a 20 deg bank so that every flight has circling rows (|mu| >= metrics.CIRCLING_BANK_DEG) and
# a circling climb rate to normalise: the learner moves its bank by 0.003 deg per step, the climb rule
# by 3 deg/s (to 14 deg in 2 s if it rolls out), so neither gets below 10 deg in 2 s.
TINY = ("timing.control_dt_s=0.01", "duration_s=2", "initial.mu_deg=20")
N = 2
BACKENDS = ("pointmass", "jsbsim")
CONTROLLERS = ("qlearning", "climb_rule")
QUICK_POLARS = {
    # Short, loosely "steady" flights: the report's arithmetic is under test here, not the polar.
    "pointmass": study.PolarPlan(
        alphas_deg=(2.0, 5.0, 8.0),
        banks_deg=(30.0,),
        settings=FlightSettings(dt_s=0.05, window_s=4.0, settle_s=20.0, max_s=24.0, rel_tol=1.0),
    ),
    "jsbsim": study.PolarPlan(
        alphas_deg=(2.0, 5.0, 8.0),
        banks_deg=(30.0,),
        settings=FlightSettings(dt_s=0.05, window_s=2.0, settle_s=8.0, max_s=10.0, rel_tol=1.0),
        options={"dt_s": 0.005},
    ),
}
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


class ReportParser(HTMLParser):
    """Tables (id -> row key -> data-key -> text), images, links and the JSON data block of a report."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: dict[str, dict[str, dict[str, str]]] = {}
        self.images: list[str] = []
        self.links: list[str] = []
        self.data_text = ""
        self._table = self._row = self._key = None
        self._text: list[str] = []
        self._in_data = False

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "table":
            self._table = attrs.get("id")
            self.tables[self._table] = {}
        elif tag == "tr" and "data-row" in attrs:
            self._row = attrs["data-row"]
            self.tables[self._table][self._row] = {}
        elif tag == "td":
            self._key, self._text = attrs.get("data-key"), []
        elif tag == "img":
            self.images.append(attrs["src"])
        elif tag == "a":
            self.links.append(attrs["href"])
        elif tag == "script" and attrs.get("id") == compare.DATA_ID:
            self._in_data = True

    def handle_endtag(self, tag):
        if tag == "td" and self._key:
            self.tables[self._table][self._row][self._key] = "".join(self._text)
            self._key = None
        elif tag == "script":
            self._in_data = False

    def handle_data(self, data):
        if self._key:
            self._text.append(data)
        if self._in_data:
            self.data_text += data


@pytest.fixture(scope="module")
def compared(tmp_path_factory) -> Path:
    """`soarlab compare` on a tiny thermal_birth (2 s at 100 Hz, banked start), 2 roll-outs, both
    backends, two controllers; the polars flown with QUICK_POLARS."""
    out = tmp_path_factory.mktemp("compare")
    argv = [
        "compare",
        str(SCENARIO),
        "--backends",
        ",".join(BACKENDS),
        "--controllers",
        ",".join(CONTROLLERS),
    ]
    argv += ["--rollouts", str(N), "--workers", "1", "--out", str(out), "--format", "html,md"]
    argv += [f"--set={item}" for item in TINY]
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(study, "POLAR_PLANS", QUICK_POLARS)
        assert main(argv) == 0
    return out


@pytest.fixture(scope="module")
def parsed(compared) -> ReportParser:
    parser = ReportParser()
    parser.feed((compared / "report.html").read_text(encoding="utf-8"))
    return parser


@pytest.fixture(scope="module")
def data(parsed) -> dict:
    return json.loads(parsed.data_text.replace("<\\/", "</"))


def linear_quartiles(values) -> tuple[float, float, float]:
    """(25 %, 50 %, 75 %) of two values by linear interpolation between the order statistics (numpy's
    default): the p-quantile of (a <= b) is a + p (b - a)."""
    a, b = sorted(float(v) for v in values)
    return a + 0.25 * (b - a), 0.5 * (a + b), a + 0.75 * (b - a)


def batch_of(data: dict, batch_id: str) -> dict:
    return next(b for b in data["batches"] if b["id"] == batch_id)


# -- the league table ---------------------------------------------------------------------------------


def test_report_has_one_batch_per_backend_and_controller(compared, data):
    pairs = {(b["backend"], b["controller"]) for b in data["batches"]}
    assert pairs == {(b, c) for b in BACKENDS for c in CONTROLLERS}
    for b in data["batches"]:
        assert (compared / b["dir"]).name == f"{b['backend']}-{b['controller']}"
        assert len(read_batch(compared / b["dir"])) == N


def test_batch_rows_are_the_rollouts_own_summaries(compared, data):
    for b in data["batches"]:
        table = read_batch(compared / b["dir"])
        for i in range(N):
            summary = runs.read_summary(rollout_dir(compared / b["dir"], i))
            for key in ("altitude_change_m", "energy_change_m", "fraction_in_lift", "duration_s"):
                assert table[key][i] == summary[key]


def test_league_table_holds_the_medians_and_quartiles_of_the_batch_tables(compared, data, parsed):
    specs = {key: spec for key, _, _, spec in compare.LEAGUE_METRICS}
    assert len(data["league"]) == len(BACKENDS) * len(CONTROLLERS)
    for entry in data["league"]:
        table = read_batch(compared / batch_of(data, entry["batch"])["dir"])
        columns = {
            "altitude_change_m": table["altitude_change_m"],
            "energy_change_m": table["energy_change_m"],
            "time_in_lift_s": table["fraction_in_lift"] * table["duration_s"],
        }
        row = parsed.tables[f"league-{entry['backend']}"][entry["controller"]]
        for key, values in columns.items():
            q25, q50, q75 = linear_quartiles(values)
            stated = entry["metrics"][key]
            assert (stated["median"], stated["q25"], stated["q75"], stated["n"]) == pytest.approx(
                (q50, q25, q75, N), rel=1e-12, abs=1e-12
            )
            spec = specs[key]
            assert row[f"{key}/median"] == spec.format(q50)
            assert row[f"{key}/iqr"] == f"{spec.format(q25)} .. {spec.format(q75)}"
        assert row["source"].startswith(f"[{entry['batch']}]")


def test_league_is_ranked_by_median_energy_gain(data, parsed):
    for backend in BACKENDS:
        rows = parsed.tables[f"league-{backend}"]
        medians = {
            e["controller"]: e["metrics"]["energy_change_m"]["median"]
            for e in data["league"]
            if e["backend"] == backend
        }
        assert list(rows) == sorted(medians, key=lambda c: -medians[c])


def _constructed_comparison(energy_gains: dict[str, list[float]]) -> compare.CompareData:
    """A comparison on one backend, made in memory: each controller's batch table holds its roll-outs'
    energy gains (the ranking metric) and placeholder values for the other league columns."""
    import pandas as pd

    batches = []
    for i, (controller, gains) in enumerate(energy_gains.items()):
        table = pd.DataFrame(
            {
                "altitude_change_m": [-1.0] * len(gains),
                "energy_change_m": gains,
                "time_in_lift_s": [0.0] * len(gains),
                "flight_status": ["flying"] * len(gains),
            }
        )
        batches.append(
            compare.BatchData(
                id=f"B{i + 1}",
                backend="pointmass",
                controller=controller,
                dir=Path("unused"),
                rel_dir=f"batches/pointmass-{controller}",
                table=table,
                manifest={},
                rollout_revisions={},
                series=(),
                table_name="batch.csv",
            )
        )
    plan = {
        "backends": [{"label": "pointmass", "airframe": "beeler_glider"}],
        "controllers": list(energy_gains),
    }
    return compare.CompareData(Path("unused"), plan, tuple(batches), {}, {})


def test_competition_ranks_share_a_rank_on_equal_keys():
    assert compare.competition_ranks([]) == []
    assert compare.competition_ranks([1.0, 2.0, 3.0]) == [1, 2, 3]
    assert compare.competition_ranks([1.0, 1.0, 3.0]) == [1, 1, 3]
    assert compare.competition_ranks([1.0, 2.0, 2.0, 2.0, 5.0]) == [1, 2, 2, 2, 5]
    assert compare.competition_ranks([(False, -0.0), (False, 0.0), (True, 0.0), (True, 0.0)]) == [1, 1, 3, 3]


def test_league_table_ranks_exact_ties_equal_and_skips_the_next_rank():
    """Medians (over two roll-outs, the mean of the two): fixed_bank +0.8, straight +0.8 and qlearning
    +0.8 from different roll-outs (0.6 and 1.0), climb_rule -2.0, and one batch without a finite median
    last. Equal medians tie (1, 1, 1), the next is 4th; the order within a tie is the controllers'."""
    data = _constructed_comparison(
        {
            "straight": [0.8, 0.8],
            "climb_rule": [-2.0, -2.0],
            "qlearning": [0.6, 1.0],
            "fixed_bank": [0.5, 1.1],
            "broken": [math.nan, math.nan],
        }
    )
    medians = {b.controller: float(np.median(b.table["energy_change_m"])) for b in data.batches}
    assert medians["straight"] == medians["qlearning"] == medians["fixed_bank"] == 0.8  # exact ties
    table = compare._league_table(data, "pointmass")
    ranks = {key: cells[0].text for key, cells in table.rows}
    assert list(ranks) == ["straight", "qlearning", "fixed_bank", "climb_rule", "broken"]
    assert ranks == {"straight": "1", "qlearning": "1", "fixed_bank": "1", "climb_rule": "4", "broken": "5"}
    untied = compare._league_table(_constructed_comparison({"a": [1.0, 1.0], "b": [0.9, 0.9]}), "pointmass")
    assert [cells[0].text for _, cells in untied.rows] == ["1", "2"]


# -- normalised figures -------------------------------------------------------------------------------


def test_normalised_numbers_are_the_formula_on_the_stated_polar(compared, data, parsed):
    specs = {key: spec for key, _, spec in compare.NORMALISED_METRICS}
    assert len(data["normalised"]) == len(BACKENDS) * len(CONTROLLERS)
    checked = {key: 0 for key in specs}
    for entry in data["normalised"]:
        polar = data["polars"][entry["backend"]]
        s_min = polar["min_sink_mps"]
        assert s_min > 0.0
        assert entry["min_sink_mps"] == s_min
        document = json.loads((compared / polar["path"]).read_text())
        assert document["polar"]["min_sink"]["sink_mps"] == s_min
        assert parsed.tables["polars"][entry["backend"]]["min_sink_mps"] == f"{s_min:.4f}"

        table = read_batch(compared / batch_of(data, entry["batch"])["dir"])
        duration = table["duration_s"].to_numpy()
        expected = {
            "altitude_norm": table["altitude_change_m"].to_numpy() / (s_min * duration),
            "energy_norm": table["energy_change_m"].to_numpy() / (s_min * duration),
            "climb_norm": table["climb_rate_circling_mps"].to_numpy() / s_min,
            "fraction_in_lift": table["fraction_in_lift"].to_numpy(),
        }
        row = parsed.tables["normalised"][f"{entry['controller']}@{entry['backend']}"]
        assert row["source"] == f"[{entry['batch']}] [{polar['id']}]"
        assert set(expected) == set(specs)
        for key, values in expected.items():
            stated = entry["metrics"][key]
            assert np.isfinite(values).all() and stated["n"] == N, (entry["batch"], key)
            q25, q50, q75 = linear_quartiles(values)
            assert (stated["median"], stated["q25"], stated["q75"]) == pytest.approx(
                (q50, q25, q75), rel=1e-12, abs=1e-12
            )
            spec = specs[key]
            assert row[key] == f"{spec.format(q50)} ({spec.format(q25)} .. {spec.format(q75)})"
            checked[key] += 1
    assert checked == {key: len(BACKENDS) * len(CONTROLLERS) for key in specs}


def test_normalised_altitude_gain_of_a_glide_at_min_sink_is_minus_one():
    table = {
        "duration_s": [100.0, 50.0],
        "altitude_change_m": [-65.0, -32.5],
        "energy_change_m": [-65.0, 0.0],
        "climb_rate_circling_mps": [0.65, -1.3],
        "fraction_in_lift": [0.5, 0.25],
    }
    import pandas as pd

    values = compare.normalised_values(pd.DataFrame(table), 0.65)
    assert values["altitude_norm"] == pytest.approx([-1.0, -1.0])
    assert values["energy_norm"] == pytest.approx([-1.0, 0.0])
    assert values["climb_norm"] == pytest.approx([1.0, -2.0])


def test_a_batch_that_never_circled_has_no_climb_spread_and_prints_n_a():
    """No circling rows give a NaN climb rate per roll-out (metrics.summarise): n = 0 finite values."""
    import pandas as pd

    table = {
        "duration_s": [2.0, 2.0],
        "altitude_change_m": [-1.0, -1.2],
        "energy_change_m": [-0.8, -1.0],
        "climb_rate_circling_mps": [np.nan, np.nan],
        "fraction_in_lift": [0.0, 0.0],
    }
    spread = compare.Spread.of(compare.normalised_values(pd.DataFrame(table), 0.65)["climb_norm"])
    assert spread.n == 0
    assert compare._with_iqr("{:+.2f}", spread) == "n/a"


# -- figures ------------------------------------------------------------------------------------------


def test_every_embedded_png_decodes_at_its_stated_size(parsed, data):
    assert [f["id"] for f in data["figures"]] == [
        "polar",
        "turns",
        "thermal",
        "timeseries",
        "learning",
        "convergence",
    ]
    assert len(parsed.images) == len(data["figures"])
    for src, figure in zip(parsed.images, data["figures"], strict=True):
        prefix = "data:image/png;base64,"
        assert src.startswith(prefix)
        png = base64.b64decode(src[len(prefix) :], validate=True)
        assert png[:8] == PNG_SIGNATURE and png[12:16] == b"IHDR"
        width, height = struct.unpack(">II", png[16:24])
        assert (width, height) == (
            round(figure["size_in"][0] * figure["dpi"]),
            round(figure["size_in"][1] * figure["dpi"]),
        )
        pixels = imread(io.BytesIO(png), format="png")
        assert pixels.shape[:2] == (height, width)
        assert float(pixels[..., :3].std()) > 0.01  # something is drawn


def test_side_by_side_figures_have_a_panel_per_backend(data):
    sizes = {f["id"]: f["size_in"] for f in data["figures"]}
    panel_w, _ = compare.PANEL_IN
    for figure_id in ("thermal", "timeseries", "learning"):
        assert sizes[figure_id][0] == pytest.approx(panel_w * len(BACKENDS))
    for figure_id in ("polar", "turns"):  # plus the normalised overlay
        assert sizes[figure_id][0] == pytest.approx(panel_w * (len(BACKENDS) + 1))


# -- provenance ---------------------------------------------------------------------------------------


def test_provenance_names_manifests_revisions_and_seeds(compared, data, parsed):
    base = load_scenario(SCENARIO, TINY)
    all_seeds = set()
    for b in data["batches"]:
        manifest = read_batch_manifest(compared / b["dir"])
        table = read_batch(compared / b["dir"])
        row = parsed.tables["batches"][b["id"]]
        assert manifest["status"] == "complete"
        assert b["git_revision"] == manifest["git_revision"]
        assert manifest["git_revision"][:12] in row["git"]
        assert row["seed"] == str(manifest["seed"]) == str(base.seed)
        seeds = [int(s) for s in table["seed"]]
        assert seeds == [rollout_seed(base.seed, i) for i in range(N)]
        assert row["rollout_seeds"] == " ".join(map(str, seeds))
        revisions = [
            runs.read_manifest(rollout_dir(compared / b["dir"], i))["git_revision"] for i in range(N)
        ]
        assert b["rollout_git_revisions"] == {r: revisions.count(r) for r in set(revisions)}
        all_seeds.add(tuple(seeds))
    assert len(all_seeds) == 1  # the same roll-out seeds for every backend and controller


def test_every_link_resolves_to_a_file_of_the_comparison(compared, parsed):
    assert parsed.links
    text = (compared / "report.html").read_text(encoding="utf-8")
    for href in parsed.links:
        if href.startswith("#"):
            assert f'id="{href[1:]}"' in text, href
            continue
        assert (compared / href).exists(), href
    tables = {href for href in parsed.links if href.endswith((".parquet", ".csv"))}
    assert len(tables) == len(BACKENDS) * len(CONTROLLERS)


def test_markdown_report_holds_the_same_tables_and_decodable_figures(compared, parsed, data):
    numbers = json.loads((compared / "report_data.json").read_text())
    assert numbers == data  # one build, two formats
    text = (compared / "report.md").read_text(encoding="utf-8")
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert len(images) == len(numbers["figures"])
    for image in images:
        assert (compared / image).read_bytes()[:8] == PNG_SIGNATURE
    for backend in BACKENDS:
        for controller, cells in parsed.tables[f"league-{backend}"].items():
            line = next(
                ln
                for ln in text.splitlines()
                if f"| {controller} |" in ln and f"batches/{backend}-{controller}/" in ln
            )
            for key in ("altitude_change_m/median", "energy_change_m/iqr", "time_in_lift_s/median"):
                assert f"| {cells[key]} |" in line


def test_rerun_flies_nothing_and_reuses_every_rollout(compared):
    scenario = load_scenario(SCENARIO, TINY)
    plan = (compared / study.PLAN).read_text()
    result = study.run_compare(
        scenario,
        compared,
        backends=study.parse_backends(",".join(BACKENDS)),
        controllers=CONTROLLERS,
        n_rollouts=N,
        workers=1,
        polar_plans=QUICK_POLARS,
        scenario_path=str(SCENARIO),
        overrides=TINY,
    )
    assert (compared / study.PLAN).read_text() == plan
    assert [r.computed for r in result.batches] == [()] * len(BACKENDS) * len(CONTROLLERS)
    assert [r.reused for r in result.batches] == [tuple(range(N))] * len(BACKENDS) * len(CONTROLLERS)


# -- the plan -----------------------------------------------------------------------------------------


def test_derive_scenario_switches_controller_with_its_own_defaults():
    base = load_scenario(SCENARIO, TINY)
    assert base.controller.type == "qlearning" and base.controller.params
    rule = study.derive_scenario(base, controller="climb_rule")
    assert rule.controller.type == "climb_rule"
    assert rule.controller.params == {} and rule.controller.warm_start is None
    assert rule.controller.alpha == base.controller.alpha
    assert (rule.seed, rule.atmosphere, rule.initial) == (base.seed, base.atmosphere, base.initial)
    sim.build(rule)
    same = study.derive_scenario(base, backend="jsbsim", controller="qlearning")
    assert same.backend == "jsbsim" and same.controller.params == base.controller.params
    unknown = "controller: unknown controller 'warp'; expected one of "
    unknown += str(controller_names())
    with pytest.raises(ParameterError, match=re.escape(unknown)):
        study.derive_scenario(base, controller="warp")


def test_parse_backends_and_controllers():
    specs = study.parse_backends("pointmass, jsbsim:sgs126")
    assert specs == (study.BackendSpec("pointmass"), study.BackendSpec("jsbsim", "sgs126"))
    assert [s.label for s in specs] == ["pointmass", "jsbsim_sgs126"]
    assert study.batch_name(specs[1], "straight") == "jsbsim_sgs126-straight"
    for bad, message in (
        (
            "pointmass,warp",
            "--backends: unknown backend 'warp' in 'pointmass,warp'; expected NAME or NAME:AIRFRAME "
            "with NAME one of ['jsbsim', 'pointmass']",
        ),
        ("", "--backends: expected a comma-separated list of at least one name, got ''"),
        ("jsbsim,jsbsim", "--backends: 'jsbsim' appears more than once in 'jsbsim,jsbsim'"),
    ):
        with pytest.raises(ParameterError, match=re.escape(message)):
            study.parse_backends(bad)
    assert study.parse_controllers("straight,fixed_bank") == ("straight", "fixed_bank")
    unknown = "--controllers: unknown controller 'glide' in 'straight,glide'; expected some of "
    unknown += str(controller_names())
    with pytest.raises(ParameterError, match=re.escape(unknown)):
        study.parse_controllers("straight,glide")


@pytest.mark.parametrize(
    ("option", "value", "named"),
    [
        ("--backends", "pointmass,warp", "'warp'"),
        ("--controllers", "glide", "'glide'"),
        ("--format", "pdf", "'pdf'"),
    ],
)
def test_command_reports_a_bad_option_before_writing(tmp_path, capsys, option, value, named):
    code = main(["compare", str(SCENARIO), option, value, "--out", str(tmp_path / "x")])
    assert code == 2
    assert named in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


# -- series and curves --------------------------------------------------------------------------------


def test_series_is_the_decimated_log_relative_to_the_thermal(tmp_path):
    scenario = load_scenario(SCENARIO, [*TINY, "logging.figures=false"])
    sim.run(scenario, tmp_path, progress=False)
    path = study.write_series(tmp_path)
    series = runs.read_table(tmp_path, study.SERIES)
    traj = runs.read_trajectory(tmp_path)
    every = round(scenario.logging.rate_hz / study.SERIES_RATE_HZ)
    rows = sorted({*range(0, len(traj), every), len(traj) - 1})
    assert path.name.startswith(study.SERIES)
    assert series["t_s"].tolist() == traj["t_s"].iloc[rows].tolist()
    assert series["z_m"].tolist() == traj["z_m"].iloc[rows].tolist()
    # thermal_birth's one thermal sits still at (0, 0): the offsets are the position itself
    assert series["thermal_dx_m"].tolist() == traj["x_m"].iloc[rows].tolist()
    assert series["thermal_dy_m"].tolist() == traj["y_m"].iloc[rows].tolist()


def test_trailing_energy_rate_is_the_mean_reward_over_the_window():
    import pandas as pd

    t = np.linspace(0.0, 20.0, 201)
    s = pd.DataFrame({"t_s": t, "energy_height_m": 0.3 * t**2})  # dE/dt = 0.6 t
    grid = np.arange(0.0, 20.01, 0.5)
    rate = compare.trailing_energy_rate(s, grid, 4.0)
    # the mean of 0.6 t over [t - 4, t] is 0.6 (t - 2); t and t - 4 fall on samples, where the
    # interpolated E is exact
    assert np.isnan(rate[grid < 4.0 - 1e-9]).all()
    assert rate[grid >= 4.0] == pytest.approx(0.6 * (grid[grid >= 4.0] - 2.0), abs=1e-9)


def test_band_is_the_median_and_quartiles_of_the_rollouts_present():
    import pandas as pd

    long = pd.DataFrame({"t_s": np.arange(0.0, 10.01, 0.2), "z_m": np.arange(0.0, 10.01, 0.2)})
    short = pd.DataFrame({"t_s": np.arange(0.0, 5.01, 0.5), "z_m": 2.0 * np.arange(0.0, 5.01, 0.5)})
    grid = compare.common_time_grid([long, short])
    assert grid[-1] == pytest.approx(10.0) and grid.size == round(10.0 * compare.SERIES_RATE_HZ) + 1
    median, q25, q75 = compare.band([long, short], compare.column_at("z_m"), grid)
    both = grid <= 5.0 + 1e-9
    # two roll-outs, z = t and z = 2 t: quartiles a + p (b - a) with a = t, b = 2 t
    assert median[both] == pytest.approx(1.5 * grid[both])
    assert q25[both] == pytest.approx(1.25 * grid[both])
    assert q75[both] == pytest.approx(1.75 * grid[both])
    # after the short one ended, only the long one is left
    assert median[~both] == pytest.approx(grid[~both])
    assert q25[~both] == pytest.approx(grid[~both]) and q75[~both] == pytest.approx(grid[~both])
    rate = compare.band(
        [long, short],
        lambda s, t: compare.trailing_energy_rate(s.assign(energy_height_m=s["z_m"]), t, 1.0),
        grid,
    )[0]
    assert np.isnan(rate[grid < 1.0 - 1e-9]).all()
    assert rate[(grid >= 1.0) & both] == pytest.approx(1.5)
    assert rate[~both] == pytest.approx(1.0)


# -- the study and its report -------------------------------------------------------------------------


def fly_tiny_comparison(out: Path, **extra):
    """``run_compare`` of the tiny setting (both backends, the controllers, N roll-outs, quick polars)."""
    return study.run_compare(
        load_scenario(SCENARIO, TINY),
        out,
        backends=study.parse_backends(",".join(BACKENDS)),
        controllers=CONTROLLERS,
        n_rollouts=N,
        workers=1,
        polar_plans=QUICK_POLARS,
        **extra,
    )


def test_rerun_reports_each_polar_once_as_reused(compared):
    seen = []
    fly_tiny_comparison(
        compared, on_polar=lambda record, flown_now: seen.append((record.label, record.path, flown_now))
    )
    assert seen == [(b, compared / study.POLARS / b / study.POLAR_FILE, False) for b in BACKENDS]


@pytest.mark.parametrize("holds", ["a person's report", "a run"])
def test_a_directory_holding_anything_but_a_comparison_is_refused_untouched(tmp_path, holds):
    """``--out`` into a directory without ``compare.json`` would write batches, polars and a report in
    among its files: refused before anything is flown or written, naming what is there."""
    out = tmp_path / "out"
    out.mkdir()
    name = "report.html" if holds == "a person's report" else "manifest.json"
    (out / name).write_text("mine")
    with pytest.raises(
        SoarlabError, match=f"--out {out}: not empty \\({name}\\) and not a soarlab comparison"
    ):
        fly_tiny_comparison(out)
    assert [p.name for p in out.iterdir()] == [name]
    assert (out / name).read_text() == "mine"


def test_writing_the_report_loads_nothing_that_flies(compared, tmp_path):
    """The report reads files: rendering a finished comparison in a fresh interpreter imports neither
    the simulator, the engines, the aircraft backends nor the study that flew it."""
    copy = shutil.copytree(compared, tmp_path / "copy")
    code = (
        "import sys\n"
        "from soarlab.report import compare\n"
        f"compare.write_report({str(copy)!r}, 'md')\n"
        "print('\\n'.join(sorted(sys.modules)))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    loaded = done.stdout.split()
    assert "soarlab.report.compare" in loaded and (copy / "report.md").exists()
    flying = ("soarlab.sim", "soarlab.fast", "soarlab.studies.compare", "soarlab.aircraft.registry")
    flying += ("soarlab.aircraft.point_mass", "soarlab.aircraft.jsbsim", "jsbsim", "numba")
    assert [m for m in loaded if m in flying or m.startswith(tuple(f + "." for f in flying))] == []
