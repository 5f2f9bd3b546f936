"""One seed's random numbers for the compiled e-puck run (:mod:`pipeline.sim.epuck.compiled`),
bit for bit the draws of :class:`~pipeline.sim.epuck.config.SeedStreams`: the same per-seed
generators, drawn in Python a chunk of steps at a time, and the entry normals a block at a time
(the next block always drawn ahead)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import config as epuck_config
from .seeding import generator

#: The children of a seed whose generators :class:`_SeedDraws` makes, by position: motion,
#: sensing, robot, entry (:func:`~pipeline.sim.epuck.seeding.child_states` of these).
CHILDREN = (0, 1, 2, 3)


class _SeedDraws:
    """One seed's streams of :class:`~pipeline.sim.epuck.config.SeedStreams`, drawn in the same
    order: the motion stream (child 0: 3 initial normals, then 2 wheel normals per step), the
    sensing stream (child 1: M + 3 uniforms per step), the robot stream (child 2: 3 ratio normals,
    for a population) and the entry stream (child 3: blocks of ``ENTRY_BLOCK × M`` normals, the
    first two drawn here). Without misses and false detections (``sensing`` False) the uniforms
    are never read, and the sensing stream is not drawn at all. ``words`` (4, 4) are the
    children's ``PCG64`` state words (:func:`~pipeline.sim.epuck.seeding.child_states` of
    :data:`CHILDREN`), so the generators are those of ``default_rng(substream(seed, i))``."""

    def __init__(
        self, words: NDArray[np.uint64], n_markings: int, population: bool, sensing: bool
    ) -> None:
        self.motion = generator(words[0])
        self.sensing = generator(words[1]) if sensing else None
        self.initial = self.motion.standard_normal(3)
        self.ratio_normals = generator(words[2]).standard_normal(3) if population else np.zeros(3)
        self.entry = generator(words[3])
        self.m = n_markings
        self.first_entries = self.entry_block()
        self.next_entries = self.entry_block()

    def steps(self, normals: NDArray[np.float64], uniforms: NDArray[np.float64]) -> None:
        """Fill ``normals`` (n, 2) and ``uniforms`` (n, M + 3) with the next n steps' draws."""
        self.motion.standard_normal(out=normals)
        if self.sensing is not None:
            self.sensing.random(out=uniforms)

    def entry_block(self) -> NDArray[np.float64]:
        """The next block of entry normals (ENTRY_BLOCK, M); the block size is read when drawn,
        as :class:`SeedStreams` reads it."""
        return self.entry.standard_normal((epuck_config.ENTRY_BLOCK, self.m))
