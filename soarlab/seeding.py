"""One scenario seed, spawned into an independent numpy Generator per purpose.

``SeedSequence(seed).spawn`` depends on the order of spawning, so each purpose is instead given a fixed
spawn key: adding a purpose later never changes the streams of the existing ones.
"""

from __future__ import annotations

from typing import Final

import numpy as np

from soarlab.errors import ParameterError

PURPOSES: Final = ("thermals", "noise", "exploration", "initial_state", "rollouts", "cue_noise")


def check_seed(seed: object) -> int:
    """Return ``seed`` as a non-negative int, or raise naming it."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or int(seed) < 0:
        raise ParameterError(f"seed: expected a non-negative integer, got {seed!r}")
    return int(seed)


def seed_sequence(seed: int, purpose: str) -> np.random.SeedSequence:
    """The SeedSequence of one purpose, independent of every other purpose of the same seed."""
    if purpose not in PURPOSES:
        raise ParameterError(f"purpose: expected one of {PURPOSES}, got {purpose!r}")
    return np.random.SeedSequence(check_seed(seed), spawn_key=(PURPOSES.index(purpose),))


def generator(seed: int, purpose: str) -> np.random.Generator:
    """A fresh Generator for one purpose of a scenario seed."""
    return np.random.Generator(np.random.PCG64(seed_sequence(seed, purpose)))


def entropy_words(seed: int, purpose: str) -> np.ndarray:
    """``seed_sequence(seed, purpose)``'s assembled entropy words (``numerics.pcg64``), without building
    the SeedSequence: what the compiled draws start from."""
    from soarlab.numerics.pcg64 import entropy_words_of

    if purpose not in PURPOSES:
        raise ParameterError(f"purpose: expected one of {PURPOSES}, got {purpose!r}")
    return entropy_words_of(check_seed(seed), (PURPOSES.index(purpose),))


def compiled_generator(seed: int, purpose: str) -> np.ndarray:
    """The state of ``generator(seed, purpose)`` for the compiled draws (``numerics.pcg64``): they give
    that Generator's ``random()`` numbers, to the bit."""
    from soarlab.numerics.pcg64 import STATE_SIZE, seeded_state

    words = entropy_words(seed, purpose)
    state = np.empty(STATE_SIZE, dtype=np.uint64)
    seeded_state(words, len(words), state)
    return state
