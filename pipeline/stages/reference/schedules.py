"""The reference schedules: what they keep of an optimize artifact's schedule, the planning
check of a rerun's schedules against them (eq. (R.1) of docs/method/reference-check.md), and their
files (``schedules/SCENARIO.json``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ...errors import StageError

#: Largest difference of a switching time (s), and relative difference of the cost J.
TIME_TOL = 1e-6
COST_RTOL = 1e-8


def schedule_record(schedule: dict[str, Any]) -> dict[str, Any]:
    """What a reference schedule keeps of an optimize artifact's ``schedule.json``."""
    return {
        "method": schedule["method"],
        "modes": len(schedule["sequence"]),
        "sequence": list(schedule["sequence"]),
        "times": [float(t) for t in schedule["times"]],
        "cost": float(schedule["cost"]),
    }


def planning_problem(scenario: str, new: dict[str, Any], ref: dict[str, Any]) -> str | None:
    """``None`` when ``new`` is the reference schedule ``ref``, else one ``planning changed``
    line naming the first difference (sequence, then times, then cost) and the costs.

    Parameters
    ----------
    scenario
        The scenario's name.
    new, ref
        Records of :func:`schedule_record`.
    """
    sa, sb = list(new["sequence"]), list(ref["sequence"])
    ta, tb = np.asarray(new["times"], dtype=float), np.asarray(ref["times"], dtype=float)
    ja, jb = float(new["cost"]), float(ref["cost"])
    costs = f"cost J {ja:.10g} vs {jb:.10g}"
    if sa != sb:
        first = next((i for i, (p, q) in enumerate(zip(sa, sb, strict=False)) if p != q), None)
        i = min(len(sa), len(sb)) if first is None else first
        if len(sa) != len(sb):
            what = (
                f"{len(sa)} modes vs {len(sb)} in the reference (first difference at mode {i + 1})"
            )
        else:
            what = f"mode {i + 1} chases {sa[i]} vs {sb[i]} in the reference ({len(sa)} modes)"
        return f"planning changed: {scenario}: {what}; {costs}"
    dt = np.abs(ta - tb)
    if dt.size and not (dt.max() <= TIME_TOL):
        k = int(np.argmax(~(dt <= TIME_TOL)))
        return (
            f"planning changed: {scenario}: switching times differ by up to {dt.max():.2g} s "
            f"(tolerance {TIME_TOL:g} s; first at switch {k + 1}: {ta[k]:.9g} s vs {tb[k]:.9g} s "
            f"in the reference); {costs}"
        )
    rel = abs(ja - jb) / max(abs(jb), 1e-300)
    if not rel <= COST_RTOL:
        return (
            f"planning changed: {scenario}: {costs} in the reference (relative difference "
            f"{rel:.2g}, tolerance {COST_RTOL:g}); same sequence and times"
        )
    return None


class ScheduleComparison(NamedTuple):
    """The current schedules against the reference schedules.

    Attributes
    ----------
    changes
        ``planning changed: ...`` lines (:func:`planning_problem`), one per scenario.
    problems
        Other problems: a reference scenario without a current schedule.
    """

    changes: list[str]
    problems: list[str]


def compare_schedules(
    current: dict[str, dict[str, Any]], reference: dict[str, dict[str, Any]]
) -> ScheduleComparison:
    """The planning changes and other problems of the current schedules against the
    reference (scenario → :func:`schedule_record` each)."""
    changes, problems = [], []
    for scen in sorted(reference):
        if scen not in current:
            problems.append(f"{scen}: no schedule in the current results")
            continue
        line = planning_problem(scen, current[scen], reference[scen])
        if line is not None:
            changes.append(line)
    return ScheduleComparison(changes, problems)


def read_schedules(directory: Path) -> dict[str, dict[str, Any]]:
    """The reference schedules of ``directory`` (``SCENARIO.json`` each)."""
    if not directory.is_dir():
        raise StageError(f"{directory}: no reference schedules (write them with --update)")
    out: dict[str, dict[str, Any]] = {}
    for path in sorted(directory.glob("*.json")):
        try:
            value = json.loads(path.read_text())
            out[path.stem] = {k: value[k] for k in ("sequence", "times", "cost")}
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise StageError(f"{path}: cannot read reference schedule: {exc}") from None
    return out


def schedule_bytes(record: dict[str, Any]) -> bytes:
    """A reference schedule file: JSON, floats written to round-trip exactly."""
    return (json.dumps(record, indent=1) + "\n").encode()
