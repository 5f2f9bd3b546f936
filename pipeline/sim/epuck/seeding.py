"""numpy's ``SeedSequence`` → ``PCG64`` seeding for many seeds at once, bit for bit: the
generators of :func:`~pipeline.sim.epuck.config.substream` children without building a
``SeedSequence`` per child.

``numpy.random.default_rng(SeedSequence(entropy, spawn_key=key, pool_size=p))`` seeds ``PCG64``
from the four 64-bit words of ``generate_state(4, uint64)``, and that is a fixed hash (numpy's
``bit_generator.pyx``; NumPy's stream-compatibility policy keeps it). With ``A = 0x43b0d7e5``,
``a = 0x931e8875``, ``B = 0x8b51f9dd``, ``b = 0x58f38ded``, all arithmetic modulo 2³²:

* the *assembled entropy* ``e`` is the entropy's 32-bit words (least significant first; 0 is
  one word), padded with zero words to ``p`` when there is a spawn key, then the spawn key's
  words;
* ``hashmix(v)``: ``v ← v ⊕ h; h ← h·a; v ← v·h; v ← v ⊕ (v ≫ 16)``, with ``h`` starting at
  ``A`` and carried from call to call;
* ``mix(x, y) = r ⊕ (r ≫ 16)`` with ``r = 0xca01f9dd·x − 0x4973f715·y``;
* the pool ``m`` (``p`` words): ``m_i = hashmix(e_i)`` (0 beyond ``e``); then
  ``m_d ← mix(m_d, hashmix(m_s))`` for every source ``s`` and destination ``d ≠ s`` in order,
  then ``m_d ← mix(m_d, hashmix(e_s))`` for each further word ``e_s`` (``s ≥ p``);
* the state words ``w_k``, ``k = 0 … 7``: ``v = m_{k mod p} ⊕ g; g ← g·b; v ← v·g;
  w_k = v ⊕ (v ≫ 16)``, ``g`` starting at ``B``; the 64-bit words are ``w_{2j} + 2³² w_{2j+1}``.

The hash runs on arrays whose rows are the children (one numpy operation per step of the hash,
whatever the number of seeds; below :data:`HASH_SEEDS` seeds numpy's own seeding is faster); a
child whose entropy is not a non-negative integer or a sequence of them is seeded by numpy
itself. ``tests/sim/epuck/test_seeding.py`` holds the words to
numpy's.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.random.bit_generator import ISeedSequence
from numpy.typing import NDArray

from .config import substream

INIT_A, MULT_A = 0x43B0D7E5, 0x931E8875
INIT_B, MULT_B = 0x8B51F9DD, 0x58F38DED
MIX_MULT_L, MIX_MULT_R = 0xCA01F9DD, 0x4973F715
XSHIFT = 16
_MASK32 = 0xFFFFFFFF
#: Seeds from which :func:`child_states` runs the hash on arrays (below, numpy's own seeding
#: is faster; both give the same words).
HASH_SEEDS = 8


def _words(x: Any) -> list[int] | None:
    """The 32-bit words of ``x`` as numpy's ``_coerce_to_uint32_array`` makes them (least
    significant first; ``0`` is one word), for a non-negative integer or a sequence of them;
    None for anything else (numpy then decides)."""
    if isinstance(x, (int, np.integer)) and not isinstance(x, (bool, np.bool_)):
        n = int(x)
        if n < 0:
            return None
        out = [n & _MASK32]
        n >>= 32
        while n > 0:
            out.append(n & _MASK32)
            n >>= 32
        return out
    if isinstance(x, Sequence) and not isinstance(x, (str, bytes)):
        out = []
        for v in x:
            w = _words(v)
            if w is None:
                return None
            out += w
        return out
    return None


def _assembled(
    seed: np.random.SeedSequence, run_words: dict[Any, list[int] | None]
) -> list[int] | None:
    """The assembled entropy (32-bit words) of the children of ``seed`` (entropy, spawn key
    ``(*seed.spawn_key, index)``, pool size) but for the index's word at the end; None when
    numpy must decide. ``run_words`` caches the entropy's words by entropy (the seeds of a run
    share it)."""
    entropy = seed.entropy
    key = entropy if isinstance(entropy, int) else None
    if key is not None and key in run_words:
        run = run_words[key]
    else:
        run = _words(entropy)
        if key is not None:
            run_words[key] = run
    spawn: Sequence[int] | None = seed.spawn_key
    if not all(type(k) is int and 0 <= k <= _MASK32 for k in seed.spawn_key):
        spawn = _words(seed.spawn_key)
    if run is None or spawn is None:
        return None
    return [*run, *([0] * (seed.pool_size - len(run))), *spawn]


def _hashmix(value: NDArray[np.uint32], h: NDArray[np.uint32]) -> NDArray[np.uint32]:
    """``hashmix`` of each row's ``value`` with its hash constant ``h`` (advanced in place)."""
    value = value ^ h
    h *= np.uint32(MULT_A)
    value = value * h
    return value ^ (value >> np.uint32(XSHIFT))


def _mix(x: NDArray[np.uint32], y: NDArray[np.uint32]) -> NDArray[np.uint32]:
    """``mix(x, y)`` elementwise."""
    r = np.uint32(MIX_MULT_L) * x - np.uint32(MIX_MULT_R) * y
    return r ^ (r >> np.uint32(XSHIFT))  # type: ignore[no-any-return]


def _state_words(entropy: NDArray[np.uint32], pool_size: int) -> NDArray[np.uint64]:
    """``generate_state(4, uint64)`` of each row of assembled entropy ``entropy`` (K, n)."""
    K, n = entropy.shape
    h = np.full(K, INIT_A, dtype=np.uint32)
    zero = np.zeros(K, dtype=np.uint32)
    pool = [_hashmix(entropy[:, i] if i < n else zero, h) for i in range(pool_size)]
    for s in range(pool_size):
        for d in range(pool_size):
            if s != d:
                pool[d] = _mix(pool[d], _hashmix(pool[s], h))
    for s in range(pool_size, n):
        for d in range(pool_size):
            pool[d] = _mix(pool[d], _hashmix(entropy[:, s], h))
    g = np.full(K, INIT_B, dtype=np.uint32)
    words = np.empty((K, 8), dtype=np.uint32)
    for k in range(8):
        v = pool[k % pool_size] ^ g
        g *= np.uint32(MULT_B)
        v = v * g
        words[:, k] = v ^ (v >> np.uint32(XSHIFT))
    lo, hi = words[:, 0::2].astype(np.uint64), words[:, 1::2].astype(np.uint64)
    return lo | (hi << np.uint64(32))


def child_states(
    seeds: Sequence[np.random.SeedSequence], indices: Sequence[int]
) -> NDArray[np.uint64]:
    """``substream(seed, i).generate_state(4, np.uint64)`` of every seed and each child index
    ``i`` of ``indices`` (each below 2³²): (S, len(indices), 4), the words that seed ``PCG64``
    (module docstring)."""
    S, n_idx = len(seeds), len(indices)
    out = np.empty((S, n_idx, 4), dtype=np.uint64)
    if S < HASH_SEEDS:  # numpy's own seeding is faster for so few
        for i, seed in enumerate(seeds):
            for c, index in enumerate(indices):
                out[i, c] = substream(seed, index).generate_state(4, np.uint64)
        return out
    groups: dict[tuple[int, int], list[tuple[int, list[int]]]] = {}
    run_words: dict[Any, list[int] | None] = {}
    for i, seed in enumerate(seeds):
        e = _assembled(seed, run_words)
        if e is None:
            for c, index in enumerate(indices):
                out[i, c] = substream(seed, index).generate_state(4, np.uint64)
        else:
            groups.setdefault((len(e), seed.pool_size), []).append((i, e))
    for (n, pool_size), rows in groups.items():
        entropy = np.empty((len(rows), n_idx, n + 1), dtype=np.uint32)
        entropy[:, :, :n] = np.array([e for _, e in rows], dtype=np.uint32)[:, None, :]
        entropy[:, :, n] = np.asarray(indices, dtype=np.uint32)
        words = _state_words(entropy.reshape(-1, n + 1), pool_size)
        out[[i for i, _ in rows]] = words.reshape(len(rows), n_idx, 4)
    return out


class _Words(ISeedSequence):
    """A seed sequence that hands ``PCG64`` its four precomputed state words."""

    __slots__ = ("words",)

    def __init__(self, words: NDArray[np.uint64]) -> None:
        self.words = words

    def generate_state(self, n_words: int, dtype: Any = np.uint32) -> NDArray[Any]:
        """The words (only as ``PCG64`` asks: four of 64 bits)."""
        if n_words != 4 or np.dtype(dtype) != np.uint64:
            raise ValueError("precomputed words serve PCG64 only: 4 words of uint64")
        return self.words


def generator(words: NDArray[np.uint64]) -> np.random.Generator:
    """The ``Generator`` of ``default_rng`` on the seed sequence whose state words are ``words``
    (a row of :func:`child_states`)."""
    # numpy's stubs list SeedSequence, not the ISeedSequence its PCG64 accepts
    return np.random.Generator(np.random.PCG64(_Words(words)))  # type: ignore[arg-type]
