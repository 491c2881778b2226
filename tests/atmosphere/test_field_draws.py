"""The field's compiled draws against a numpy oracle: each generation of a random slot is what a numpy
Generator seeded ``SeedSequence(thermal_seed.entropy, spawn_key=(*key, slot, generation))`` draws, in
the order the module docstring of ``soarlab.atmosphere.field`` gives (birth place, then each range;
generation 0 by length-biased rejection and a uniform age), to the bit."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from soarlab.atmosphere.field import Thermal, ThermalField, ThermalRanges
from soarlab.atmosphere.lanes import lane_rows
from soarlab.errors import ParameterError

_RANGES = ("vx_mps", "vy_mps", "w_star_mps", "zi_m", "t_off_s", "t_life_s", "xi")


def numpy_generation(
    field: ThermalField, slot: int, generation: int, t_birth_s: float
) -> tuple[Thermal, int]:
    """The test oracle: one generation drawn with numpy's own Generator; also how many tries the
    rejection of generation 0 took."""
    seed = field._thermal_seed
    sequence = np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, slot, generation))
    rng = np.random.Generator(np.random.PCG64(sequence))

    def parameters() -> dict[str, float]:
        radius = field.arena_radius_m * math.sqrt(rng.uniform())
        angle = 2.0 * math.pi * rng.uniform()
        drawn = {"x0_m": radius * math.cos(angle), "y0_m": radius * math.sin(angle)}
        for name in _RANGES:
            low, high = getattr(field.ranges, name)
            drawn[name] = float(rng.uniform(low, high))
        return drawn

    if generation > 0:
        return Thermal(t_birth_s=t_birth_s, **parameters()), 1
    longest = field.ranges.t_off_s[1] + field.ranges.t_life_s[1]
    tries = 0
    while True:
        tries += 1
        drawn = parameters()
        cycle = drawn["t_off_s"] + drawn["t_life_s"]
        if rng.uniform() * longest < cycle:
            return Thermal(t_birth_s=-rng.uniform() * cycle, **drawn), tries


_MANY = ThermalRanges(t_off_s=(0.0, 2.0), t_life_s=(5.0, 10.0))
_REJECTIONS = ThermalRanges(t_off_s=(0.0, 1000.0), t_life_s=(1.0, 2000.0))
_ONE_VALUE = ThermalRanges(t_off_s=(3.0, 3.0), t_life_s=(20.0, 20.0), xi=(0.5, 0.5))
_DRIFTING = ThermalRanges(vx_mps=(-2.0, 1.0), vy_mps=(0.5, 3.0))
CASES = {
    "defaults": (300.0, {"n_thermals": 6}),
    # 240 generations per slot: slot_lanes' table grows from 8 rows several times.
    "many generations": (2000.0, {"n_thermals": 4, "ranges": _MANY}),
    # Cycles from 1 s to 3000 s: generation 0's rejection loop takes several tries.
    "rejections": (50.0, {"n_thermals": 20, "ranges": _REJECTIONS}),
    "ranges of one value": (500.0, {"n_thermals": 3, "ranges": _ONE_VALUE}),
    "drifting": (900.0, {"n_thermals": 5, "ranges": _DRIFTING}),
}


@pytest.mark.parametrize("case", list(CASES))
def test_slot_lanes_and_chains_are_numpys_draws(case):
    t_end, options = CASES[case]
    field = ThermalField.from_seed(11, arena_radius_m=1000.0, **options)
    table = field.slot_lanes(t_end)
    most_tries = 0
    for slot in range(field.n_thermals):
        first, tries = numpy_generation(field, slot, 0, 0.0)
        most_tries = max(most_tries, tries)
        chain = [first]
        while chain[-1].t_death_s <= t_end:  # a next generation is born at every death up to t_end
            chain.append(numpy_generation(field, slot, len(chain), chain[-1].t_death_s)[0])
        assert np.array_equal(table[slot, : len(chain)], lane_rows(chain))
        assert np.all(np.isinf(table[slot, len(chain) :]))
        field._generation_at(slot, t_end)  # the readable field's own chain, drawn lazily
        assert field._chains[slot][: len(chain)] == chain
    if case == "rejections":
        assert most_tries > 1
    if case == "many generations":
        assert table.shape[1] > 9


@pytest.mark.parametrize(
    ("words", "message"),
    [
        (np.random.SeedSequence(3), "thermal_entropy: expected a seed's entropy words"),
        (np.array([1.5]), "thermal_entropy: expected a seed's entropy words"),
        (np.array([2**40], dtype=np.uint64), "thermal_entropy: expected 32-bit words"),
    ],
)
def test_another_seeds_lanes_need_its_entropy_words(words, message):
    field = ThermalField.from_seed(1, n_thermals=2)
    with pytest.raises(ParameterError, match=re.escape(message)):
        field.slot_lanes(10.0, words)


def test_a_field_seed_must_be_an_integer_sequence():
    with pytest.raises(
        ParameterError, match=re.escape("thermal_seed entropy: expected a non-negative integer")
    ):
        ThermalField(1, thermal_seed=np.random.SeedSequence([1, 2]), noise_seed=np.random.SeedSequence(2))
    numpy_int = ThermalField(
        2, thermal_seed=np.random.SeedSequence(np.int64(5)), noise_seed=np.random.SeedSequence(2)
    )
    python_int = ThermalField(2, thermal_seed=np.random.SeedSequence(5), noise_seed=np.random.SeedSequence(2))
    assert np.array_equal(numpy_int.slot_lanes(600.0), python_int.slot_lanes(600.0))
