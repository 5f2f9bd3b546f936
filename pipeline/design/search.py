"""The search over layouts: CMA-ES (Hansen's ``cma`` package) on the unit cube of
:class:`~pipeline.design.layouts.LayoutSpace`, with restarts.

The objective is not smooth: a marking that slides off the path loses its crossings at once,
the allowed directions make the angle a choice among a few, and the constraints enter as a
penalty. CMA-ES needs no gradient, adapts its sampling to the objective's valleys and is
invariant to monotone changes of the objective; restarts from other points guard against the
many local optima of a layout (every permutation of the markings is the same layout). The
fitness of a vector ``u`` is ``score(u) + penalty · violation(u)`` (m; the penalty per metre
or radian of violation, :meth:`LayoutSpace.violation`), and the result is the best layout that
meets the constraints.

Randomness: each restart draws its start and its samples from its own
``numpy.random.Generator`` (children of one ``SeedSequence``), passed to ``cma`` as its normal
sampler, so a design is reproduced from its seed and nothing touches numpy's global state.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from ..errors import InputError
from .layouts import Layout, LayoutSpace

Array = NDArray[np.float64]

#: The objectives a search may minimize (:class:`SearchOptions`).
OBJECTIVES = ("auto", "linear", "sampled")

#: ``(description, completed, total)`` during the search.
Progress = Callable[[str, int, int], None]


@dataclass(frozen=True)
class SearchOptions:
    """How the layout search runs.

    Attributes
    ----------
    restarts
        Independent CMA-ES runs (the first ones from the given starts, the others from random
        points).
    generations
        Generations per run.
    population
        Samples per generation (0: CMA-ES's default ``4 + ⌊3 ln n⌋``).
    sigma0
        Initial step size on the unit cube.
    seed
        Root seed of the search.
    penalty
        Fitness added per unit of constraint violation (m per m or rad).
    objective
        ``"linear"``: the search minimizes the filter's linearized score alone
        (:func:`~pipeline.design.plan.layout_objective`). ``"sampled"``: after it, a second
        search for the K markings minimizes the filter's Monte Carlo RMS on ``robots`` design
        robots (:class:`~pipeline.design.sampled.SampledObjective`), started from the linear
        search's best layout and the scenario's (:func:`~pipeline.design.plan.sampled_search`).
        ``"auto"`` (the default): ``"sampled"`` for a pose-only filter (whose linearized error
        covariance does not predict its Monte Carlo on the prior's tails,
        :func:`~pipeline.design.error.misspecified`), ``"linear"`` for the others.
    robots
        Design robots of the sampled objective (unused by a linear design).
    """

    restarts: int = 2
    generations: int = 30
    population: int = 0
    sigma0: float = 0.25
    seed: int = 0
    penalty: float = 1.0
    objective: str = "auto"
    robots: int = 30

    def __post_init__(self) -> None:
        if self.objective not in OBJECTIVES:
            raise InputError(
                "command line",
                "--objective",
                f"expected one of {', '.join(OBJECTIVES)}, got {self.objective!r}",
            )
        if self.robots < 2:
            raise InputError("command line", "--design-robots", "must be at least 2")
        for name in ("restarts", "generations"):
            if getattr(self, name) < 1:
                raise InputError("command line", f"--{name}", "must be at least 1")
        if self.population < 0:
            raise InputError("command line", "--population", "must not be negative")
        if not self.sigma0 > 0.0:
            raise InputError("command line", "--sigma0", "must be positive")


@dataclass(frozen=True)
class SearchResult:
    """The best layout found and how the search got there.

    Attributes
    ----------
    layout, u, score
        The best layout that meets the constraints, its search vector and its score (m).
    history
        One row per generation: ``restart``, ``generation``, ``evaluations`` (so far),
        ``best_m`` (best feasible score so far), ``generation_best_m``, ``generation_median_m``
        (fitness, m) and ``feasible`` (the generation's fraction meeting the constraints).
    evaluations
        Objective evaluations in all.
    """

    layout: Layout
    u: Array
    score: float
    history: pd.DataFrame
    evaluations: int


def search_layout(
    space: LayoutSpace,
    score: Callable[[Sequence[Layout]], Array],
    options: SearchOptions,
    *,
    starts: Sequence[Array] = (),
    progress: Progress | None = None,
) -> SearchResult:
    """Minimize ``score`` (m) over the layouts of ``space`` meeting its constraints.

    Parameters
    ----------
    space
        The markings and the constraints.
    score
        The objective of each of a generation's layouts (m; for example
        :meth:`~pipeline.design.objective.LayoutObjective.scores`).
    options
        Restarts, generations, seed.
    starts
        Search vectors to start the first runs from (the scenario's own layout, the design for
        one marking fewer plus one): each is evaluated itself, so the result is never worse
        than the best of them.
    progress
        Told ``("design", generations done, generations in all)``.

    Raises
    ------
    InputError
        When no evaluated layout meets the constraints.
    """
    import cma  # deferred: only the design needs it

    n = space.dimension
    children = np.random.SeedSequence(options.seed).spawn(options.restarts)
    rows: list[dict[str, float | int]] = []
    best: tuple[float, Array] | None = None
    evaluations = 0
    total = options.restarts * options.generations
    done = 0
    given = [np.clip(np.asarray(x, dtype=float), 0.0, 1.0) for x in starts]
    for x in given:  # each start is a candidate itself (CMA-ES samples around it)
        lay = space.decode(x)
        f0 = float(np.asarray(score([lay]), dtype=float)[0])
        evaluations += 1
        if space.violation(lay) == 0.0 and (best is None or f0 < best[0]):
            best = (f0, x.copy())
    for r, child in enumerate(children):
        rng = np.random.default_rng(child)
        x0 = given[r] if r < len(given) else rng.random(n)
        opts: dict[str, object] = {
            "bounds": [0.0, 1.0],
            "randn": lambda *shape, g=rng: g.standard_normal(shape),
            "verbose": -9,
            "maxiter": options.generations,
            "tolfun": 0.0,
            "tolx": 1e-9,
        }
        if options.population:
            opts["popsize"] = options.population
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            es = cma.CMAEvolutionStrategy(x0, options.sigma0, opts)
        for g in range(options.generations):
            if es.stop():
                break
            xs = [np.asarray(x, dtype=float) for x in es.ask()]
            lays = [space.decode(x) for x in xs]
            viol = np.array([space.violation(lay) for lay in lays])
            f = np.asarray(score(lays), dtype=float)
            evaluations += len(xs)
            ok = np.flatnonzero(viol == 0.0)
            if ok.size:
                i = int(ok[np.argmin(f[ok])])
                if best is None or f[i] < best[0]:
                    best = (float(f[i]), xs[i].copy())
            fit = list(f + options.penalty * viol)
            feasible = int(ok.size)
            es.tell(xs, fit)
            done += 1
            rows.append(
                {
                    "restart": r,
                    "generation": g,
                    "evaluations": evaluations,
                    "best_m": math.nan if best is None else best[0],
                    "generation_best_m": float(np.min(fit)),
                    "generation_median_m": float(np.median(fit)),
                    "feasible": feasible / len(xs),
                }
            )
            if progress is not None:
                progress("design", done, total)
    if best is None:
        raise InputError(
            "command line", "constraints", "no layout the search tried meets the constraints"
        )
    return SearchResult(space.decode(best[1]), best[1], best[0], pd.DataFrame(rows), evaluations)


def encode_lines(space: LayoutSpace, lines: Array) -> Array | None:
    """The search vector of ``space`` whose layout is the lines ``lines`` (K, 3; unit
    normals), or None when ``space`` is not of K lines (the scenario's layout cannot start the
    search then)."""
    if space.kind != "line" or lines.shape[0] != space.markings:
        return None
    c, (w, h) = space.floor.centre, space.floor.size
    u = np.empty((space.markings, 2))
    for i, (a, b, cc) in enumerate(lines):
        psi = math.atan2(a, -b) % math.pi  # the direction (−b, a), modulo π
        if space.directions:
            d = np.mod(np.asarray(space.directions, dtype=float), math.pi)
            gap = np.minimum(np.abs(d - psi), math.pi - np.abs(d - psi))
            idx = int(np.argmin(gap))
            u[i, 0] = (idx + 0.5) / d.size
            psi = float(space.directions[idx])
        else:
            u[i, 0] = psi / math.pi
        phi = psi + 0.5 * math.pi
        n = np.array([math.cos(phi), math.sin(phi)])
        sign = 1.0 if n @ np.array([a, b]) >= 0 else -1.0
        rho = -sign * cc - n @ c
        extent = 0.5 * w * abs(n[0]) + 0.5 * h * abs(n[1])
        u[i, 1] = 0.5 * (rho / extent + 1.0)
    return np.asarray(np.clip(u.reshape(-1), 0.0, 1.0))


def random_layouts(space: LayoutSpace, count: int, rng: np.random.Generator) -> list[Layout]:
    """``count`` layouts of ``space`` drawn uniformly on its cube among those meeting its
    constraints (up to 1000 draws per layout; fewer layouts when the constraints are rare)."""
    out: list[Layout] = []
    tries = 0
    while len(out) < count and tries < 1000 * count:
        lay = space.decode(rng.random(space.dimension))
        tries += 1
        if space.violation(lay) == 0.0:
            out.append(lay)
    return out
