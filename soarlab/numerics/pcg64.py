"""numpy's seeded uniform draws, as kernels: ``Generator(PCG64(SeedSequence(...))).uniform`` to the bit.

soarlab gives every thermal generation and every noise block its own ``SeedSequence`` (so that a draw
never depends on how many were made before it). Building a numpy ``Generator`` for each costs tens of
microseconds of Python; these kernels make the same numbers from compiled code:

- ``seed_pool``: ``SeedSequence``'s entropy pool from its assembled entropy words (numpy's
  ``SeedSequence.mix_entropy``: the hash ``hashmix`` and the mixing function ``mix`` of Melissa O'Neill's
  ``seed_seq_fe``, on 32-bit words);
- ``pcg64_seed``: ``PCG64``'s state from the pool (``SeedSequence.generate_state(4, uint64)``, then
  ``pcg_setseq_128_srandom_r``: state and increment as 128-bit integers);
- ``next_double``: one step of the 128-bit LCG, the XSL-RR output, and numpy's ``next_double``
  (``(next64 >> 11) * 2^-53``); ``uniform`` is numpy's ``random_uniform``, ``low + (high - low) u``.

128-bit numbers are four 32-bit limbs held in uint64 (least significant first), so that no product or
sum ever exceeds 64 bits: the kernels give the same bits compiled and as plain Python. ``entropy_words``
(Python) assembles a ``SeedSequence``'s entropy as numpy does; the tests check every kernel against numpy
itself.
"""

from __future__ import annotations

from typing import Final

import numpy as np
from numpy.typing import NDArray

from soarlab.errors import ParameterError
from soarlab.numerics import kernel

_M32 = np.uint64(0xFFFFFFFF)
_S16 = np.uint64(16)
_S32 = np.uint64(32)
_INIT_A = np.uint64(0x43B0D7E5)
_MULT_A = np.uint64(0x931E8875)
_INIT_B = np.uint64(0x8B51F9DD)
_MULT_B = np.uint64(0x58F38DED)
_MIX_MULT_L = np.uint64(0xCA01F9DD)
_MIX_MULT_R = np.uint64(0x4973F715)
_TWO32 = np.uint64(0x100000000)
_ZERO = np.uint64(0)
_ONE = np.uint64(1)
_PCG_MULT = np.array([0x9FCCF645, 0x4385DF64, 0x1FC65DA4, 0x2360ED05], dtype=np.uint64)
"""PCG's default 128-bit multiplier 0x2360ED051FC65DA4_4385DF649FCCF645, as four 32-bit limbs."""
_TO_UNIT: Final = 1.0 / 9007199254740992.0
"""2^-53: numpy's ``next_double`` scale."""
POOL_SIZE: Final = 4
"""numpy's default ``SeedSequence`` pool size, the only one these kernels implement."""
STATE_SIZE: Final = 8
"""A PCG64 state: the 128-bit state, then the 128-bit increment, as 32-bit limbs."""


@kernel(inline=True)
def _hashmix(value, hash_const):
    """numpy's ``hashmix``: ``(hashed value, next hash constant)``, on 32-bit words."""
    value = value ^ hash_const
    hash_const = (hash_const * _MULT_A) & _M32
    value = (value * hash_const) & _M32
    return value ^ (value >> _S16), hash_const


@kernel(inline=True)
def _mix(x, y):
    """numpy's ``mix``: ``(MIX_MULT_L x - MIX_MULT_R y) mod 2^32``, then ``^= >> 16``."""
    result = (((_MIX_MULT_L * x) & _M32) + (_TWO32 - ((_MIX_MULT_R * y) & _M32))) & _M32
    return result ^ (result >> _S16)


@kernel
def seed_pool(entropy: NDArray, n: int, pool: NDArray) -> None:
    """The pool of ``SeedSequence`` (size ``POOL_SIZE``) whose assembled entropy is ``entropy[:n]``
    (32-bit words in uint64, ``entropy_words``), into ``pool``."""
    hash_const = _INIT_A
    for i in range(POOL_SIZE):
        word = entropy[i] if i < n else _ZERO
        pool[i], hash_const = _hashmix(word, hash_const)
    for i_src in range(POOL_SIZE):
        for i_dst in range(POOL_SIZE):
            if i_src != i_dst:
                hashed, hash_const = _hashmix(pool[i_src], hash_const)
                pool[i_dst] = _mix(pool[i_dst], hashed)
    for i_src in range(POOL_SIZE, n):
        for i_dst in range(POOL_SIZE):
            hashed, hash_const = _hashmix(entropy[i_src], hash_const)
            pool[i_dst] = _mix(pool[i_dst], hashed)


@kernel(inline=True)
def _multiply_add(s: NDArray, m: NDArray, a: NDArray) -> None:
    """``s[:4] = s[:4] * m + a[:4]`` modulo 2^128, on 32-bit limbs (``m`` and ``a`` may be views of
    other arrays, never of ``s[:4]``)."""
    s0, s1, s2, s3 = s[0], s[1], s[2], s[3]
    m0, m1, m2, m3 = m[0], m[1], m[2], m[3]
    # Column k sums the low halves of the products of limbs i + j = k and the high halves of those of
    # i + j = k - 1: at most seven terms below 2^32, so no column reaches 2^64.
    p00 = s0 * m0
    p01, p10 = s0 * m1, s1 * m0
    p02, p11, p20 = s0 * m2, s1 * m1, s2 * m0
    c0 = (p00 & _M32) + a[0]
    c1 = (p01 & _M32) + (p10 & _M32) + (p00 >> _S32) + a[1] + (c0 >> _S32)
    c2 = (p02 & _M32) + (p11 & _M32) + (p20 & _M32) + (p01 >> _S32) + (p10 >> _S32) + a[2] + (c1 >> _S32)
    c3 = (
        ((s0 * m3) & _M32) + ((s1 * m2) & _M32) + ((s2 * m1) & _M32) + ((s3 * m0) & _M32)
        + (p02 >> _S32) + (p11 >> _S32) + (p20 >> _S32) + a[3] + (c2 >> _S32)
    )  # fmt: skip
    s[0], s[1], s[2], s[3] = c0 & _M32, c1 & _M32, c2 & _M32, c3 & _M32


@kernel
def pcg64_seed(pool: NDArray, state: NDArray) -> None:
    """``PCG64(SeedSequence)``'s state from the sequence's pool, into ``state`` (``STATE_SIZE`` limbs):
    ``generate_state(4, uint64)`` gives ``(seed_hi, seed_lo, inc_hi, inc_lo)``; then
    ``pcg_setseq_128_srandom_r``: ``inc = 2 initseq + 1``, ``state = 0``, a step, ``state += seed``, a
    step."""
    words = np.empty(8, dtype=np.uint64)
    hash_const = _INIT_B
    for i in range(8):
        value = pool[i % POOL_SIZE] ^ hash_const
        hash_const = (hash_const * _MULT_B) & _M32
        value = (value * hash_const) & _M32
        words[i] = value ^ (value >> _S16)
    # uint64 word j is 32-bit words (2j, 2j + 1), little-endian; word 0 is the seed's high half.
    seed = np.empty(4, dtype=np.uint64)
    seed[0], seed[1], seed[2], seed[3] = words[2], words[3], words[0], words[1]
    initseq0, initseq1, initseq2, initseq3 = words[6], words[7], words[4], words[5]
    state[4] = ((initseq0 << _ONE) & _M32) | _ONE
    state[5] = ((initseq1 << _ONE) & _M32) | (initseq0 >> np.uint64(31))
    state[6] = ((initseq2 << _ONE) & _M32) | (initseq1 >> np.uint64(31))
    state[7] = ((initseq3 << _ONE) & _M32) | (initseq2 >> np.uint64(31))
    state[0], state[1], state[2], state[3] = _ZERO, _ZERO, _ZERO, _ZERO
    _multiply_add(state, _PCG_MULT, state[4:])
    carry = _ZERO
    for i in range(4):
        total = state[i] + seed[i] + carry
        state[i] = total & _M32
        carry = total >> _S32
    _multiply_add(state, _PCG_MULT, state[4:])


@kernel(inline=True)
def next_double(state: NDArray) -> float:
    """numpy's ``PCG64`` ``next_double``: a step, the XSL-RR output ``rotr64(hi ^ lo, state >> 122)``,
    then ``(next64 >> 11) * 2^-53``."""
    _multiply_add(state, _PCG_MULT, state[4:])
    high = (state[3] << _S32) | state[2]
    low = (state[1] << _S32) | state[0]
    x = high ^ low
    rot = state[3] >> np.uint64(26)
    out = (x >> rot) | (x << ((np.uint64(64) - rot) & np.uint64(63)))
    return float(out >> np.uint64(11)) * _TO_UNIT


@kernel(inline=True)
def uniform(state: NDArray, low: float, high: float) -> float:
    """numpy's ``Generator.uniform(low, high)``: ``low + (high - low) next_double``."""
    return low + (high - low) * next_double(state)


def entropy_words(
    sequence: np.random.SeedSequence, *extra_key: int, name: str = "SeedSequence"
) -> NDArray[np.uint64]:
    """The assembled entropy of ``SeedSequence(sequence.entropy, spawn_key=(*sequence.spawn_key,
    *extra_key))`` (``entropy_words_of``; errors name ``name``). ``extra_key`` values must lie in
    ``[0, 2^32)`` (one word each), so that a kernel may append them itself."""
    if not isinstance(sequence, np.random.SeedSequence):
        raise ParameterError(f"{name}: expected a numpy.random.SeedSequence, got {sequence!r:.80}")
    if sequence.pool_size != POOL_SIZE:
        raise ParameterError(f"{name} pool_size: expected {POOL_SIZE}, got {sequence.pool_size!r}")
    if any(isinstance(key, bool) or not isinstance(key, int) or not 0 <= key < 2**32 for key in extra_key):
        raise ParameterError(f"extra_key: expected ints in [0, 2^32), got {extra_key!r:.80}")
    return entropy_words_of(sequence.entropy, (*sequence.spawn_key, *extra_key), name=name)


def entropy_words_of(
    entropy: int, spawn_key: tuple[int, ...], name: str = "SeedSequence"
) -> NDArray[np.uint64]:
    """The assembled entropy of ``SeedSequence(entropy, spawn_key=spawn_key)`` as numpy assembles it,
    without building the sequence: the entropy's 32-bit words (little-endian), zero-padded to the pool
    size when there is a spawn key, then each key's words. Integer entropy only (soarlab's seeds are
    integers, ``soarlab.seeding``); errors name ``name``."""
    if isinstance(entropy, bool) or not isinstance(entropy, int | np.integer) or entropy < 0:
        raise ParameterError(
            f"{name} entropy: expected a non-negative integer (soarlab.seeding), got {entropy!r:.80}"
        )
    if any(isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 0 for k in spawn_key):
        raise ParameterError(f"{name} spawn_key: expected non-negative integers, got {spawn_key!r:.80}")
    run = _int_words(int(entropy))
    spawn = [word for key in spawn_key for word in _int_words(int(key))]
    if spawn and len(run) < POOL_SIZE:
        run += [0] * (POOL_SIZE - len(run))
    return np.array(run + spawn, dtype=np.uint64)


def _int_words(value: int) -> list[int]:
    """numpy's ``_coerce_to_uint32_array`` of a non-negative int: its 32-bit words, least first."""
    words = [value & 0xFFFFFFFF]
    value >>= 32
    while value:
        words.append(value & 0xFFFFFFFF)
        value >>= 32
    return words


@kernel
def seeded_state(entropy: NDArray, n: int, state: NDArray) -> None:
    """The PCG64 state of the ``SeedSequence`` whose assembled entropy is ``entropy[:n]``."""
    pool = np.empty(POOL_SIZE, dtype=np.uint64)
    seed_pool(entropy, n, pool)
    pcg64_seed(pool, state)


@kernel
def fill_doubles(state: NDArray, out: NDArray) -> None:
    """``out[:] = Generator.random(len(out))`` of the generator whose state is ``state`` (advanced)."""
    for i in range(out.shape[0]):
        out[i] = next_double(state)
