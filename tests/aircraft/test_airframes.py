"""The one lookup of the Beeler airframe an airframe flies: itself, the one a JSBSim twin copies, or none."""

from __future__ import annotations

import math

import numpy as np
import pytest

from soarlab.aircraft.airframes import AIRFRAMES, BeelerAirframe, beeler_airframe_of
from soarlab.aircraft.jsbsim.glider import load_airframe
from soarlab.control.registry import build_controller
from soarlab.errors import ParameterError


class Full:
    """A JSBSim airframe that copies no Beeler airframe (only the attributes the lookup reads)."""

    name = "sgs126"
    twin_of = None

    def best_glide_alpha_rad(self) -> float:
        return 0.07


def test_a_beeler_airframe_is_its_own():
    airframe = BeelerAirframe(name="mine", mass_kg=2.0)
    assert beeler_airframe_of(airframe) is airframe


def test_the_repositorys_twin_flies_the_beeler_airframe_it_copies():
    twin = load_airframe("beeler_glider")
    assert twin.twin_of == "beeler_glider"
    assert beeler_airframe_of(twin) is AIRFRAMES["beeler_glider"]


def test_a_twin_of_another_beeler_airframe_gets_that_one():
    class Twin:
        twin_of = "beeler_3m"

    assert beeler_airframe_of(Twin()) is AIRFRAMES["beeler_3m"]


def test_an_airframe_that_copies_none_comes_back_unchanged_and_a_bad_name_is_refused():
    full = Full()
    assert beeler_airframe_of(full) is full

    class Misnamed:
        twin_of = "beeler_glidr"

    with pytest.raises(ParameterError, match="unknown point-mass airframe 'beeler_glidr'"):
        beeler_airframe_of(Misnamed())


def test_the_cue_learner_takes_a_twins_span_and_baseline_from_the_airframe_it_copies():
    # Through the registry, as a JSBSim scenario builds it: the same config as on the Beeler airframe.
    def config(airframe):
        rng = np.random.default_rng(0)
        return build_controller("cue_sarsa", {}, airframe=airframe, rng=rng, control_dt_s=0.1).config

    on_twin, on_beeler = config(load_airframe("beeler_glider")), config(AIRFRAMES["beeler_glider"])
    assert on_twin == on_beeler
    assert on_twin.span_m == AIRFRAMES["beeler_glider"].span_m
    assert not math.isnan(on_twin.reward_baseline_mps)
    with pytest.raises(ParameterError, match="span_m: required for an airframe without a span"):
        config(Full())
