"""The encounter study's plumbing: its seeds, one short chain's warm start, and the optimistic theta."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from soarlab import sim
from soarlab.batch import rollout_scenario
from soarlab.control.features import quadratic_features
from soarlab.control.q_learning import load_theta
from soarlab.errors import ParameterError, SoarlabError
from soarlab.fast import engine
from soarlab.study.sweep import variant_scenario

EXPERIMENT = Path(__file__).resolve().parents[2] / "experiments" / "encounters.py"


def _load(path: Path) -> ModuleType:
    """The experiment script as a module: it lives outside the package, so it is loaded by its path."""
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


study = _load(EXPERIMENT)
ENCOUNTERS, FRESH_INDEX0, HELD_OUT, MIXED, N_CHAINS, N_EVAL = (
    study.ENCOUNTERS,
    study.FRESH_INDEX0,
    study.HELD_OUT,
    study.MIXED,
    study.N_CHAINS,
    study.N_EVAL,
)
Curriculum, check_disjoint, check_seeds, fly_chains = (
    study.Curriculum,
    study.check_disjoint,
    study.check_seeds,
    study.fly_chains,
)
learner_discount, optimistic_theta, training_index, with_warm_start = (
    study.learner_discount,
    study.optimistic_theta,
    study.training_index,
    study.with_warm_start,
)

TOLERANCE = 1e-9
"""The fast engine's bound on |fast - reference| for every logged value (tests/fast)."""


def test_training_seeds_are_disjoint_from_the_evaluation_seeds():
    """A roll-out's seed depends on its condition's scenario seed and index only, so each index set
    has one seed per (condition, index): 3 x 20 evaluation seeds, 20 x 10 young-thermal encounters,
    20 x 12 mixed ones and 20 fresh ones, all distinct and none an evaluation seed (check_seeds raises)."""
    assert check_seeds() == {
        "evaluation": 3 * N_EVAL,
        "held_out": 3 * len(HELD_OUT),
        "encounters": N_CHAINS * ENCOUNTERS.n_encounters,
        "mixed": N_CHAINS * MIXED.n_encounters,
        "confirm": N_CHAINS,
    }
    # Chain c's encounter e: index 10000 + 20 e + c, above every evaluation index (< 40).
    assert training_index(0, 0) == 10_000 and training_index(19, 9) == 10_199
    assert training_index(3, 0, FRESH_INDEX0) == 20_003
    with pytest.raises(SoarlabError, match="shared with evaluation: \\[7\\]"):
        check_disjoint([5, 7], {7, 8}, "probe")
    with pytest.raises(SoarlabError, match="1 repeated"):
        check_disjoint([5, 5], {8}, "probe")


def test_a_chain_warm_starts_each_encounter_from_the_last_final_theta(tmp_path):
    """Two 2 s young-thermal encounters, two chains: encounter 1's final theta is saved exactly, and
    encounter 2 flown through the reference loop from that theta ends where the chain ended (to the
    engine's bound), and away from a cold encounter 2 (so the warm start is what it used)."""
    settings = {**study.learners()["best"], "duration_s": 2.0}
    two = Curriculum("probe", "p", ("young_thermal",), 2, (2,), "")
    chains = fly_chains(settings, two, tmp_path / "theta", n_chains=2)
    base = variant_scenario("young_thermal", settings)
    learner = sim.build(base).learner
    name, scales = learner.reading, learner.config.scales()
    for c in range(2):
        theta1, theta2 = chains.thetas[1][c], chains.thetas[2][c]
        assert np.abs(theta1).max() > 0.0
        saved = load_theta(chains.paths[1][c], reading=name, scales=scales)
        assert np.array_equal(saved, theta1)
        cold2 = rollout_scenario(base, training_index(c, 1))
        encounter2 = with_warm_start(cold2, chains.paths[1][c])
        (tmp_path / f"ref{c}").mkdir()
        sim.run(encounter2, tmp_path / f"ref{c}", progress=False)
        reference = load_theta(tmp_path / f"ref{c}" / "theta_final.json", reading=name, scales=scales)
        np.testing.assert_allclose(theta2, reference, rtol=0, atol=TOLERANCE)
        cold = engine.fly([cold2], parallel=False)[0].theta_final
        assert np.abs(theta2 - cold).max() > 1e3 * TOLERANCE
    assert [row["encounter"] for row in chains.log] == [1, 2]
    assert chains.paths[2][1].name == "chain01_after02.json"


def test_optimistic_weight_is_r0_over_one_minus_discount_in_the_named_slot():
    """best: 100 Hz, 2 s horizon, so eta = 1 - 0.01 / 2 = 0.995 and r0 = 2 m/s gives 2 / 0.005 = 400.
    On the constant feature Q = 400 whatever x; on x3^2 Q = 400 x3^2 (MODELS.md's quadratic features)."""
    discount = learner_discount(variant_scenario("young_thermal", study.learners()["best"]))
    assert discount == pytest.approx(0.995, abs=1e-12)
    x = (0.3, -0.2, 0.5, 0.1)
    phi = quadratic_features(*x)
    all_actions = optimistic_theta((15,), "1", discount, 2.0)
    assert all_actions @ phi == pytest.approx(400.0)
    assert np.count_nonzero(all_actions) == 1
    banked = optimistic_theta((15,), "x3^2", discount, 2.0)
    assert banked @ phi == pytest.approx(400.0 * x[2] ** 2)
    assert np.count_nonzero(banked) == 1
    per_action = optimistic_theta((9, 15), "1", 0.99, 0.5)
    np.testing.assert_allclose(per_action @ phi, np.full(9, 0.5 / 0.01))
    assert np.count_nonzero(per_action) == 9
    with pytest.raises(ParameterError, match="discount"):
        optimistic_theta((15,), "1", 1.0, 0.5)
    with pytest.raises(ParameterError, match="feature"):
        optimistic_theta((15,), "x5", 0.99, 0.5)
