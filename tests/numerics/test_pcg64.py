"""numerics.pcg64 against numpy itself: the seeded uniforms are numpy's ``Generator(PCG64(SeedSequence))``
draws to the bit, for the seeds and keys soarlab uses and for large entropies."""

from __future__ import annotations

import re

import numpy as np
import pytest

from soarlab import seeding
from soarlab.errors import ParameterError
from soarlab.numerics import pcg64
from soarlab.scenario.rollouts import rollout_seed
from soarlab.seeding import seed_sequence


def _draws(sequence: np.random.SeedSequence, lows: np.ndarray, highs: np.ndarray) -> np.ndarray:
    words = pcg64.entropy_words(sequence)
    state = np.empty(pcg64.STATE_SIZE, dtype=np.uint64)
    pcg64.seeded_state(words, len(words), state)
    return np.array([pcg64.uniform(state, lo, hi) for lo, hi in zip(lows, highs, strict=True)])


def _cases():
    pick = np.random.default_rng(20261221)
    yield 0, ()
    yield 1, (0,)
    yield 2**32 - 1, (2**32 - 1, 0)
    yield 2**32, (5,)
    yield 2**64 + 12345, (1, 2, 3)  # entropy of three words
    yield 2**200 + 7, ()  # more words than the pool: the remaining-entropy loop
    for purpose in ("thermals", "noise", "exploration"):
        for index in range(3):
            sequence = seed_sequence(rollout_seed(4, index), purpose)
            yield sequence.entropy, (*sequence.spawn_key, 7, index)  # a slot's generation
    for _ in range(40):
        entropy = int(pick.integers(0, 2**63))
        yield entropy, tuple(int(k) for k in pick.integers(0, 2**32, size=int(pick.integers(0, 5))))


@pytest.mark.parametrize(("entropy", "key"), list(_cases()))
def test_uniforms_are_numpys_to_the_bit(entropy, key):
    sequence = np.random.SeedSequence(entropy, spawn_key=key)
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(entropy, spawn_key=key)))
    lows = np.array([0.0, 0.0, -3.5, 1200.0, 0.2] * 8)
    highs = np.array([1.0, 1.0, 2.25, 1400.0, 0.8] * 8)
    expected = np.array([rng.uniform(lo, hi) for lo, hi in zip(lows, highs, strict=True)])
    assert np.array_equal(_draws(sequence, lows, highs), expected)


def test_entropy_words_append_extra_keys_as_numpy_would():
    base = seed_sequence(99, "thermals")
    extended = np.random.SeedSequence(base.entropy, spawn_key=(*base.spawn_key, 3, 11))
    words = pcg64.entropy_words(base, 3, 11)
    state = np.empty(pcg64.STATE_SIZE, dtype=np.uint64)
    pcg64.seeded_state(words, len(words), state)
    expected = np.random.Generator(np.random.PCG64(extended)).random(3)
    assert np.array_equal([pcg64.next_double(state) for _ in range(3)], expected)


def test_the_pool_is_numpys_pool():
    sequence = np.random.SeedSequence(2**70 + 3, spawn_key=(1, 2))
    words = pcg64.entropy_words(sequence)
    pool = np.empty(pcg64.POOL_SIZE, dtype=np.uint64)
    pcg64.seed_pool(words, len(words), pool)
    assert np.array_equal(pool, sequence.pool.astype(np.uint64))


@pytest.mark.parametrize(
    ("sequence", "extra", "message"),
    [
        (np.random.SeedSequence([1, 2]), (), "SeedSequence entropy: expected a non-negative int"),
        (np.random.SeedSequence(1, pool_size=8), (), "SeedSequence pool_size: expected 4, got 8"),
        (np.random.SeedSequence(1), (2**32,), "extra_key: expected ints in [0, 2^32), got (4294967296,)"),
    ],
)
def test_unsupported_sequences_are_refused_by_name(sequence, extra, message):
    with pytest.raises(ParameterError, match=re.escape(message)):
        pcg64.entropy_words(sequence, *extra)


@pytest.mark.parametrize("purpose", ["thermals", "noise", "exploration", "initial_state"])
def test_a_purposes_compiled_generator_is_its_numpy_generator(purpose):
    for seed in (0, 9001, rollout_seed(4, 19)):
        assert np.array_equal(
            seeding.entropy_words(seed, purpose), pcg64.entropy_words(seed_sequence(seed, purpose))
        )
        state = seeding.compiled_generator(seed, purpose)
        drawn = np.empty(5000)  # more than one of the engine's 4096 blocks
        pcg64.fill_doubles(state, drawn)
        assert np.array_equal(drawn, seeding.generator(seed, purpose).random(5000))
