"""The compiled engine's seeding (:mod:`pipeline.sim.epuck.seeding`) against numpy's own: the
same ``PCG64`` state words and the same draws as ``default_rng(substream(seed, i))``."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.sim.epuck.config import substream
from pipeline.sim.epuck.seeding import HASH_SEEDS, child_states, generator

#: Seed lists that take every path of the hash: spawned children (small keys), a fresh
#: entropy of 128 bits, a larger pool, an entropy longer than the pool, entropy 0, a sequence
#: entropy with a key word above 2³², grandchildren, numpy integers, and mixed entropy lengths
#: in one call.
CASES = {
    "spawned": np.random.SeedSequence(1).spawn(40),
    "os-entropy": np.random.SeedSequence().spawn(HASH_SEEDS + 3),
    "pool-8": np.random.SeedSequence(2**200 + 5, pool_size=8).spawn(HASH_SEEDS),
    "long-entropy": np.random.SeedSequence(2**300 + 11).spawn(HASH_SEEDS),
    "zero": [np.random.SeedSequence(0)] * HASH_SEEDS,
    "sequence-entropy": [np.random.SeedSequence([1, 2, 3], spawn_key=(4, 2**40))] * HASH_SEEDS,
    "grandchildren": np.random.SeedSequence(5).spawn(3)[1].spawn(HASH_SEEDS + 1),
    "numpy-ints": [np.random.SeedSequence(np.uint32(7), spawn_key=(np.int64(3),))] * HASH_SEEDS,
    "mixed": [np.random.SeedSequence(2**64, pool_size=5), np.random.SeedSequence(1)] * HASH_SEEDS,
    "few": np.random.SeedSequence(9).spawn(HASH_SEEDS - 1),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_state_words_are_numpys(name: str) -> None:
    seeds = CASES[name]
    ours = child_states(seeds, (0, 1, 2, 3, 7))
    for c, index in enumerate((0, 1, 2, 3, 7)):
        ref = np.array([substream(s, index).generate_state(4, np.uint64) for s in seeds])
        assert np.array_equal(ours[:, c], ref)


def test_the_generators_draw_as_default_rng() -> None:
    seeds = CASES["spawned"]
    words = child_states(seeds, (0, 3))
    for i in (0, 17, 39):
        for c, index in enumerate((0, 3)):
            ours = generator(words[i, c])
            ref = np.random.default_rng(substream(seeds[i], index))
            assert np.array_equal(ours.standard_normal(50), ref.standard_normal(50))
            assert np.array_equal(ours.random((4, 3)), ref.random((4, 3)))


def test_the_words_serve_pcg64_only() -> None:
    words = child_states(CASES["spawned"], (0,))[0, 0]
    with pytest.raises(ValueError, match="PCG64 only"):
        np.random.Philox(generator(words).bit_generator.seed_seq)  # asks for (2, uint64) words
