"""A layout design from start to end: search with the objective, then validate by Monte Carlo
(the pure core the ``design`` stage calls)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..errors import InputError
from ..sim.epuck.config import EpuckConfig
from .error import ErrorObjective, expected_error_stepwise, misspecified
from .layouts import Layout, LayoutSpace
from .nominal import NominalPath, nominal_path
from .objective import LayoutObjective, expected_covariance_stepwise
from .sampled import SampledObjective
from .search import (
    Progress,
    SearchOptions,
    SearchResult,
    encode_lines,
    random_layouts,
    search_layout,
)
from .validation import Candidate, layout_table, paired_table, ranking_table, run_candidates

#: The first word of the random layouts' spawn key (``(RANDOM_LAYOUT_BRANCH, 0)`` of the
#: validation's root): two words, so never a validation robot's ``(i,)``, and another first word
#: than the design robots' (:data:`~pipeline.design.sampled.DESIGN_BRANCH`).
RANDOM_LAYOUT_BRANCH = 8


def random_layout_seed(seed: int) -> np.random.SeedSequence:
    """The seed sequence the random layouts are drawn from: ``(RANDOM_LAYOUT_BRANCH, 0)`` of the
    validation's root ``seed``, never a validation or design robot's."""
    return np.random.SeedSequence(seed, spawn_key=(RANDOM_LAYOUT_BRANCH, 0))


#: The filters a layout is validated with: the pose-only filter and the self-calibrating one.
VALIDATION_CONDITIONS = ("beam-updates", "self-calibrating")


@dataclass(frozen=True)
class ValidationOptions:
    """How the designed layout is validated.

    Attributes
    ----------
    seeds
        Robots (seeds) drawn from the prior, the same for every layout.
    random_layouts
        Random layouts of the same space validated beside it.
    seed
        Root seed of the validation's robots and random layouts (not used by the search).
    conditions
        The filters the layouts are run with.
    """

    seeds: int = 30
    random_layouts: int = 20
    seed: int = 2026
    conditions: tuple[str, ...] = VALIDATION_CONDITIONS

    def __post_init__(self) -> None:
        if self.seeds < 2:
            raise InputError("command line", "--validate-seeds", "must be at least 2")
        if self.random_layouts < 0:
            raise InputError("command line", "--random-layouts", "must not be negative")


def designed_label(name: str) -> str:
    """The validation's label of the layout designed for the filter ``name``."""
    return f"designed-{name}"


@dataclass(frozen=True)
class Design:
    """What a design gives.

    Attributes
    ----------
    searches
        Per filter designed for, the search's result (layout, score, history), in the
        request's order.
    runs, layouts, paired, ranking
        The Monte Carlo runs of the validated layouts (``designed-FILTER`` for each filter
        designed for, ``scenario`` when it has markings, ``random-NN``), per-layout summary
        (with ``designed_for``: the filter a layout was designed for, empty for the others),
        paired differences of each designed layout against every other one, and the
        objective-vs-Monte-Carlo rank correlation per filter
        (:mod:`pipeline.design.validation`).
    series
        Each design filter's expected position σ (m) along the path for the layout designed
        for it and the scenario's: of its error for a pose-only filter (``sqrt(tr C_xy)``), of
        its covariance otherwise (``sqrt(tr P_xy)``) (columns ``filter``, ``t``, ``layout``,
        ``position_sigma_m``, ``heading_sigma_rad``, and ``belief_sigma_m``, the filter's own
        ``sqrt(tr P_xy)``).
    path
        The nominal path.
    sampled
        Per filter designed for by the sampled objective, that objective (m, the Monte Carlo
        RMS on the design robots) for the designed layout and the scenario's (None: it has not
        K lines); empty for a design by the linear objective.
    """

    searches: dict[str, SearchResult]
    runs: pd.DataFrame
    layouts: pd.DataFrame
    paired: pd.DataFrame
    ranking: pd.DataFrame
    series: pd.DataFrame
    path: NominalPath
    sampled: dict[str, tuple[float, float | None]] = dataclasses.field(default_factory=dict)


def validated_filters(filters: Sequence[str], validation: ValidationOptions) -> tuple[str, ...]:
    """The filters the layouts are run with: the validation's, then any filter designed for
    that is not among them (a layout is always validated with the filter it was designed
    for)."""
    return tuple(dict.fromkeys([*validation.conditions, *filters]))


def run_design(
    cfg: EpuckConfig,
    space: LayoutSpace,
    filters: Sequence[str],
    search: SearchOptions,
    validation: ValidationOptions,
    *,
    scenario: str,
    scenario_layout: Layout | None,
    progress: Progress | None = None,
    echo: Callable[[str], None] | None = None,
) -> Design:
    """Design ``space.markings`` markings for ``cfg``'s planned path once per filter of
    ``filters``, each with that filter's own objective (:func:`layout_objective`: the error
    covariance of a pose-only filter, the covariance of one whose state holds the ratios) and,
    when :func:`uses_sampled` says so, then by its Monte Carlo RMS on the design robots
    (:func:`sampled_search`), then validate every designed layout with every filter, each
    layout's ``objective_m`` that filter's linear objective (see the module docstrings of
    :mod:`pipeline.design`)."""
    say = echo or (lambda _m: None)
    path = nominal_path(cfg)
    conditions = validated_filters(filters, validation)
    objectives = {c: layout_objective(cfg, path, c) for c in dict.fromkeys([*filters, *conditions])}
    searches: dict[str, SearchResult] = {}
    sampled: dict[str, tuple[float, float | None]] = {}
    for f in filters:
        res = chained_search(objectives[f].scores, space, search, scenario_layout, progress)
        say(f"design for {f}: best {res.score * 1000:.2f} mm after {res.evaluations} evaluations")
        if uses_sampled(search, f):
            obj = SampledObjective(
                cfg, f, robots=search.robots, seed=search.seed, scenario=scenario
            )
            res = sampled_search(obj, space, search, res, scenario_layout, progress)
            own_mc = None
            if scenario_layout is not None and scenario_layout.lines.shape[0] == space.markings:
                own_mc = float(obj.scores([scenario_layout])[0])
            sampled[f] = (res.score, own_mc)
            say(
                f"design for {f}: sampled best {res.score * 1000:.2f} mm on "
                f"{search.robots} design robots after {res.evaluations} evaluations"
            )
        searches[f] = res
    rng = np.random.default_rng(random_layout_seed(validation.seed))
    layouts: list[tuple[str, Layout, str]] = [
        (designed_label(f), res.layout, f) for f, res in searches.items()
    ]
    if scenario_layout is not None and scenario_layout.lines.shape[0] > 0:
        layouts.append(("scenario", scenario_layout, ""))
    layouts += [
        (f"random-{i:02d}", lay, "")
        for i, lay in enumerate(random_layouts(space, validation.random_layouts, rng))
    ]
    runs_parts = []
    for cond in conditions:
        scores = objectives[cond].scores([lay for _, lay, _ in layouts])
        cands = [
            Candidate(lab, lay, float(s), f)
            for (lab, lay, f), s in zip(layouts, scores, strict=True)
        ]
        say(f"design: validating {len(cands)} layouts with {cond} on {validation.seeds} robots")
        runs_parts.append(
            run_candidates(
                cfg, cands, [cond], seeds=validation.seeds, seed=validation.seed, scenario=scenario
            )
        )
    runs = pd.concat(runs_parts, ignore_index=True)
    summary = layout_table(runs)
    labels = [lab for lab, _, _ in layouts]
    paired = pd.concat(
        [
            paired_table(
                runs, designed_label(f), [x for x in labels if x != designed_label(f)]
            ).assign(designed_for=f)
            for f in filters
        ],
        ignore_index=True,
    )
    ranking = ranking_table(summary)
    own = [(lab, lay) for lab, lay, _ in layouts if lab == "scenario"]
    series = pd.concat(
        [
            _series(cfg, path, f, [(designed_label(f), searches[f].layout), *own]).assign(filter=f)
            for f in filters
        ],
        ignore_index=True,
    )
    series = series[["filter", *[c for c in series.columns if c != "filter"]]]
    return Design(searches, runs, summary, paired, ranking, series, path, sampled)


def uses_sampled(search: SearchOptions, condition: str) -> bool:
    """Whether the layout for the filter ``condition`` is designed by the sampled objective:
    ``search.objective`` ``"sampled"``, or ``"auto"`` and a pose-only filter
    (:class:`SearchOptions`)."""
    return search.objective == "sampled" or (search.objective == "auto" and misspecified(condition))


def sampled_search(
    objective: SampledObjective,
    space: LayoutSpace,
    options: SearchOptions,
    linear: SearchResult,
    scenario_layout: Layout | None,
    progress: Progress | None,
) -> SearchResult:
    """The second stage of a design by the sampled objective: CMA-ES on ``objective`` (the
    filter's Monte Carlo RMS on the design robots, m) for ``space.markings`` markings, with
    ``options``' restarts and generations, started from the linear search's best layout
    (``linear``) and from the scenario's layout when it has as many lines; both are candidates
    themselves, so the result is never worse on the design robots than either. The history is
    the linear search's (``objective`` ``linear``) then this one's (``sampled``); the
    evaluations are both searches'."""
    starts = [linear.u]
    if scenario_layout is not None:
        own = encode_lines(space, scenario_layout.lines)
        if own is not None:
            starts.append(own)
    res = search_layout(space, objective.scores, options, starts=starts, progress=progress)
    history = pd.concat(
        [
            linear.history.assign(objective="linear"),
            res.history.assign(markings=space.markings, objective="sampled"),
        ],
        ignore_index=True,
    )
    return dataclasses.replace(
        res, history=history, evaluations=linear.evaluations + res.evaluations
    )


def layout_objective(
    cfg: EpuckConfig, path: NominalPath, condition: str
) -> LayoutObjective | ErrorObjective:
    """The objective a layout is designed and ranked by for the filter ``condition``: its
    error covariance (:class:`ErrorObjective`) for a pose-only filter, whose covariance is a
    belief under the robots' unmodelled ratios; its own covariance
    (:class:`LayoutObjective`) for a filter whose state holds them (eqs. (G.1), (G.6)-(G.7) of
    docs/method/layout-design.md)."""
    if misspecified(condition):
        return ErrorObjective(cfg, path, condition)
    return LayoutObjective(cfg, path, condition)


def chained_search(
    score: Callable[[Sequence[Layout]], np.ndarray],
    space: LayoutSpace,
    options: SearchOptions,
    scenario_layout: Layout | None,
    progress: Progress | None,
) -> SearchResult:
    """The search for ``space.markings`` markings, chained from one marking up: the search for
    k markings starts from the best layout for k − 1 plus one marking (drawn from the search's
    seed) and from the scenario's layout when it has k lines. A start is a candidate itself
    and another marking never raises the objective (eq. (G.5) ff. of
    docs/method/layout-design.md), so the score cannot grow with K; each K repeats the
    cheaper searches below it, so a design for any K runs alone (on any executor) and gives
    the same layout. The history has a ``markings`` column."""
    prev: np.ndarray | None = None
    histories = []
    total = 0
    result: SearchResult | None = None
    for k in range(1, space.markings + 1):
        sub = dataclasses.replace(space, markings=k)
        starts = []
        if prev is not None:
            extra = np.random.default_rng(
                np.random.SeedSequence(options.seed, spawn_key=(k,))
            ).random(sub.per_marking)
            starts.append(np.concatenate([prev, extra]))
        if scenario_layout is not None:
            own = encode_lines(sub, scenario_layout.lines)
            if own is not None:
                starts.append(own)
        result = search_layout(
            sub,
            score,
            options,
            starts=starts,
            progress=progress if k == space.markings else None,
        )
        prev = result.u
        histories.append(result.history.assign(markings=k))
        total += result.evaluations
    assert result is not None
    history = pd.concat(histories, ignore_index=True)
    return dataclasses.replace(result, history=history, evaluations=total)


def _series(
    cfg: EpuckConfig, path: NominalPath, condition: str, layouts: Sequence[tuple[str, Layout]]
) -> pd.DataFrame:
    """The expected σ along the path of ``layouts`` (every 10th step): of the error for a
    pose-only filter (its objective, eqs. (G.6)-(G.7)), of the filter's covariance otherwise;
    ``belief_sigma_m`` is the filter's own position σ either way."""
    lays = [lay for _, lay in layouts]
    if misspecified(condition):
        es = expected_error_stepwise(cfg, path, lays, condition)
        trace, heading, belief = es.error_trace, es.error_heading, es.belief_trace
    else:
        ec = expected_covariance_stepwise(cfg, path, lays, condition)
        trace, heading, belief = ec.position_trace, ec.heading_variance, ec.position_trace
    every = slice(None, None, 10)
    parts = [
        pd.DataFrame(
            {
                "t": path.t[every],
                "layout": label,
                "position_sigma_m": np.sqrt(trace[i][every]),
                "heading_sigma_rad": np.sqrt(heading[i][every]),
                "belief_sigma_m": np.sqrt(belief[i][every]),
            }
        )
        for i, (label, _) in enumerate(layouts)
    ]
    return pd.concat(parts, ignore_index=True)
