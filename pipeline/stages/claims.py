"""The claims stage (the checks of paper sec. III): random trials with a fixed seed, tabulated.

Writes ``results/claims/sec3/KEY/``: ``claims`` (one row per claim: what we find, the cases
meeting its premise, refusals, counterexamples, and the verdict computed from them),
``no_compass`` and ``no_compass_by_arrangement`` (fractions of trials with 1, 2, … candidate
poses after k crossings, with and without crossing directions, refusals counted; by the
arrangement of the crossed beams' lines), ``compass`` (fix after k crossings, refusals by cause,
fixes under odometry error), ``kalman`` (filterpy vs eqs. 3, 4, 7), and the data of the
swap-line figure (``swap_landmarks.csv``, ``swap_path.csv``, ``swap_events.csv``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from ..artifacts import ArtifactStore
from ..claims import section3 as fc
from . import names
from .context import StageContext, StageResult, claim, done
from .defaults import DEFAULT_SEED as DEFAULT_SEED
from .defaults import DEFAULT_TRIALS as DEFAULT_TRIALS
from .tables import read_table, table_bytes, table_path, write_table

STAGE = names.CLAIMS
GROUP = names.CLAIMS_GROUP
#: The tables (file stems) of the claims artifact.
CLAIMS_TABLES = (
    "claims",
    "no_compass",
    "no_compass_by_arrangement",
    "compass",
    "kalman",
    "swap_landmarks",
    "swap_path",
    "swap_events",
)


def read_claims_table(store: ArtifactStore, key: str, table: str) -> pd.DataFrame:
    """The table ``table`` (a stem of :data:`CLAIMS_TABLES`) of the claims artifact
    ``key``.

    Raises
    ------
    ValueError
        When ``table`` is not a claims table.
    """
    return read_table(table_path(store, STAGE, GROUP, key, table, tables=CLAIMS_TABLES))


def run_claims(
    ctx: StageContext, *, trials: int = DEFAULT_TRIALS, seed: int = DEFAULT_SEED
) -> StageResult:
    """Run the sec. III checks (skipped when the artifact exists)."""
    params = {"trials": trials, "seed": seed, "sources": list(fc.BEAM_SOURCES), "ks": list(fc.KS)}
    with claim(ctx, STAGE, GROUP, {}, params) as (key, found):
        return found or _claims(ctx, trials, seed, key, params)


def _claims(
    ctx: StageContext, trials: int, seed: int, key: str, params: dict[str, Any]
) -> StageResult:
    streams = np.random.SeedSequence(seed).spawn(3 + len(fc.BEAM_SOURCES))
    rngs = [np.random.default_rng(s) for s in streams]
    raw = pd.concat(
        [
            fc.no_compass_trials(rng, trials, src)
            for rng, src in zip(rngs[3:], fc.BEAM_SOURCES, strict=True)
        ],
        ignore_index=True,
    )
    no_compass = fc.summarize_no_compass(raw)
    by_arrangement = fc.summarize_no_compass(raw, by_arrangement=True)
    compass_raw = fc.compass_trials(rngs[0], trials)
    compass = fc.summarize_compass(compass_raw)
    kalman = fc.kalman_checks(rngs[1], trials)
    claims = fc.claims_table(compass_raw, raw, kalman)
    landmarks, path, events = fc.swap_line_example(rngs[2])
    with ctx.store.open(STAGE, GROUP, key) as w:
        write_table(w, "claims", claims)
        write_table(w, "no_compass", no_compass)
        write_table(w, "no_compass_by_arrangement", by_arrangement)
        write_table(w, "compass", compass)
        write_table(w, "kalman", kalman)
        w.write_bytes(
            "swap_landmarks.csv",
            table_bytes(
                pd.DataFrame({"name": list("ABCD"), "x": landmarks[:, 0], "y": landmarks[:, 1]})
            ),
        )
        w.write_bytes(
            "swap_path.csv",
            table_bytes(pd.DataFrame({"t": path.t, "x": path.xy[:, 0], "y": path.xy[:, 1]})),
        )
        w.write_bytes("swap_events.csv", table_bytes(events))
        path_out = ctx.store.commit(w, params=params, inputs={}, seed=seed)
    return done(ctx, STAGE, GROUP, key, path_out)
