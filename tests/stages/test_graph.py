"""The stage graph: the nodes read each other in no cycle, and a job waits for the jobs whose
resources it shares."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from pipeline.stages.graph import Job, Node, job_dependencies, node_order
from pipeline.stages.nodes import NODES


def test_the_graph_is_acyclic_and_each_node_comes_after_what_it_reads() -> None:
    order = node_order(NODES)
    assert sorted(order) == sorted(NODES)
    for name in order:
        assert all(order.index(a) < order.index(name) for a in NODES[name].after)
    assert order[:3] == ["build", "optimize", "simulate"] and order[-1] == "report"
    assert set(NODES["report"].after) == {"simulate", "sweep", "claims", "replay", "design"}


def test_node_order_rejects_a_cycle_and_an_unknown_node() -> None:
    run, jobs = NODES["build"].run, NODES["build"].jobs
    loop = {n: Node(n, (), (), (m,), (n,), jobs, run) for n, m in (("a", "b"), ("b", "a"))}
    with pytest.raises(ValueError, match="read each other"):
        node_order(loop)
    with pytest.raises(ValueError, match="unknown nodes"):
        node_order({"a": Node("a", (), (), ("zzz",), ("a",), jobs, run)})


def test_a_job_waits_for_what_it_reads_and_for_writers_of_the_same_name() -> None:
    jobs = [
        Job("scenario", "fig6.toml", 1.0, node="simulate", writes=frozenset({"simulate/fig6"})),
        Job("replay", "r.toml", 1.0, writes=frozenset({"replay/r"})),
        Job("sweep", "a.toml", 0.0, reads=frozenset({"optimize/fig6"}),
            writes=frozenset({"optimize/fig6", "sweep/a"})),
        Job("scenario", "fig7.toml", 1.0, node="simulate",
            writes=frozenset({"optimize/fig6x", "simulate/fig7"})),
        Job("sweep", "b.toml", 0.0, reads=frozenset({"optimize/fig6"}),
            writes=frozenset({"optimize/fig6", "sweep/b"})),
        Job("report", "", 0.0, reads=frozenset({"simulate/*", "sweep/*"})),
    ]  # fmt: skip
    deps = job_dependencies(jobs)
    assert deps[0] == deps[1] == deps[2] == deps[3] == frozenset()
    assert deps[4] == {2}  # the earlier sweep wrote the same schedule name
    assert deps[5] == {0, 2, 3, 4}  # every simulate and sweep writer; not the replay


RESOURCES = st.sampled_from(["a/x", "a/y", "b/x", "c/z", "a/*", "b/*"])


@given(
    st.lists(
        st.tuples(st.frozensets(RESOURCES, max_size=3), st.frozensets(RESOURCES, max_size=3)),
        max_size=12,
    )
)
def test_dependencies_point_back_and_cover_every_shared_write(
    rw: list[tuple[frozenset[str], frozenset[str]]],
) -> None:
    jobs = [
        Job("x", str(i), 0.0, reads=r, writes=frozenset(x for x in w if "*" not in x))
        for i, (r, w) in enumerate(rw)
    ]
    deps = job_dependencies(jobs)
    for j, d in enumerate(deps):
        assert all(i < j for i in d)
        for i in range(j):
            shared = jobs[i].writes & jobs[j].writes
            if shared or jobs[i].writes & jobs[j].reads:
                assert i in d
