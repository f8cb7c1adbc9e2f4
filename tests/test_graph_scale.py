"""Graphs from strangers: size, depth and magnitude limits with clear errors, iterative (any depth) and
near-linear validation and planning, and errors instead of tracebacks for files that are not graphs."""

from __future__ import annotations

import json

import pytest

from connector_envs.graph import AssemblyGraph, GraphError, load_graph
from connector_envs.graph import plan as planning
from connector_envs.graph import validate as rules
from connector_envs.graph.model import Join, Operation
from tests.graphgen import deep_graph, wide_graph


def _between(groups: dict, edge, fixed, held) -> bool:
    """Whether ``edge`` joins the two groups being joined (the recursive planner's test)."""
    a, b = groups[edge.nodes[0]], groups[edge.nodes[1]]
    return (a is fixed and b is held) or (a is held and b is fixed)


def quadratic_plan(g: AssemblyGraph) -> tuple[tuple[Operation, ...], tuple[Join, ...]]:
    """The planner as it was before it was made iterative and near-linear (recursive, scanning every edge
    for every join): the reference the fast one must agree with, operation for operation."""
    ops: list[Operation] = []
    joins: list[Join] = []

    def build(node: str) -> planning._Group:
        kids = g.children.get(node, ())
        if not kids:
            return planning._Group(members={node}, bodies=[node])
        child_groups = {k: build(k) for k in kids}
        groups = {
            k: planning._Group(members={k}, bodies=list(c.bodies), frontier=set(c.frontier))
            for k, c in child_groups.items()
        }
        edges = [e for e in g.connections if e.nodes[0] in groups and e.nodes[1] in groups]
        done: set[int] = set()
        for ei, edge in enumerate(edges):
            if ei in done:
                continue
            g1, g2 = groups[edge.nodes[0]], groups[edge.nodes[1]]
            fixed, held = (g2, g1) if len(g2.bodies) > len(g1.bodies) else (g1, g2)
            batch = [
                (ej, e) for ej, e in enumerate(edges) if ej not in done and _between(groups, e, fixed, held)
            ]
            done.update(ej for ej, _ in batch)
            first = len(ops)
            join_edges = [e for _, e in batch]
            start = (tuple(fixed.bodies), tuple(held.bodies))
            planning._join(g, node, fixed, held, join_edges, ops)
            instances = tuple(i.id for e in join_edges for i in e.instances)
            joins.append(Join(len(joins), node, *start, instances, tuple(range(first, len(ops)))))
            for m in held.members:
                groups[m] = fixed
            fixed.members |= held.members
        return groups[kids[0]]

    build(g.root)
    return tuple(ops), tuple(joins)


@pytest.mark.parametrize("seed", range(12))
def test_the_fast_planner_agrees_with_the_quadratic_one(seed):
    n, branching = (5, 20, 60, 150)[seed % 4], (2, 3, 6)[seed % 3]
    g = load_graph(wide_graph(n, branching, seed))
    assert g.operations() and (g.operations(), g.joins()) == quadratic_plan(g)


def test_the_shipped_graphs_plan_as_before():
    from connector_envs.registry import TASKS
    from connector_envs.resources import graphs_dir

    for task in TASKS:
        g = load_graph(graphs_dir() / f"{task}.json")
        assert (g.operations(), g.joins()) == quadratic_plan(g), task


def test_a_ten_thousand_part_graph_validates_and_plans():
    data = wide_graph(10_000, 8, 0)
    g = load_graph(data)  # ~2 s; it took 7 s validating and minutes planning flat ones before
    ops = g.operations()
    assert len(g.parts) == 10_000 and len(ops) >= len(data["connections"])
    assert len(g.leaves(g.root)) == 10_000


def test_a_composition_deeper_than_pythons_recursion_limit_works_up_to_the_limit():
    g = load_graph(deep_graph(rules.MAX_DEPTH))  # recursion failed at 500 levels before
    assert len(g.operations()) >= rules.MAX_DEPTH and len(g.leaves(g.root)) == rules.MAX_DEPTH + 1
    with pytest.raises(GraphError, match=f"deeper than {rules.MAX_DEPTH} levels"):
        load_graph(deep_graph(rules.MAX_DEPTH + 1))


def test_a_cycle_is_still_named():
    data = wide_graph(6, 2, 0)
    data["assemblies"] += [{"id": "x", "name": "x"}, {"id": "y", "name": "y"}]
    data["composition"] += [["x", "y"], ["y", "x"]]  # each has a parent, so the root stays the only one
    with pytest.raises(GraphError, match=r"cycle through '[xy]'"):
        load_graph(data)


@pytest.mark.parametrize(
    ("where", "value", "words"),
    [
        (("parts", 0, "attachments", 0, "position"), [1e300, 0.0, 0.0], "within 100 m"),
        (("parts", 0, "attachments", 0, "diameter"), 1e300, "at most 10 m"),
        (("connectors", 0, "length"), 1e6, "at most 10 m"),
    ],
)
def test_huge_magnitudes_are_refused(where, value, words):
    data = wide_graph(3, 2, 0)
    obj = data
    for key in where[:-1]:
        obj = obj[key]
    obj[where[-1]] = value
    with pytest.raises(GraphError, match=words):
        load_graph(data)
    obj[where[-1]] = [0.01, 0.0, 0.0] if where[-1] == "position" else 0.005  # positive control
    load_graph(data)


def test_size_limits_are_clear(monkeypatch):
    monkeypatch.setattr(rules, "MAX_NODES", 50)
    with pytest.raises(GraphError, match="at most 50 are supported"):
        load_graph(wide_graph(60, 4, 0))
    monkeypatch.setattr(rules, "MAX_CHILDREN", 3)
    with pytest.raises(GraphError, match="more than 3 children"):
        load_graph(wide_graph(20, 4, 0))


def test_error_messages_list_a_few_names_not_ten_thousand():
    data = wide_graph(5_000, 8, 0)
    data["connections"][0]["nodes"][0] = "nowhere"
    with pytest.raises(GraphError, match=r"and 5[0-9]{3} more") as err:
        load_graph(data)
    assert len(str(err.value)) < 600


def test_files_that_are_not_graphs_give_graph_errors(tmp_path):
    path = tmp_path / "g.json"
    path.write_bytes(b'{"name": "caf\xe9"}')
    with pytest.raises(GraphError, match="not UTF-8"):
        load_graph(path)
    path.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(GraphError, match=r"nests too deeply|not valid JSON"):
        load_graph(path)
    # from_json parses the text it is given; a JSON string is not a file name to open
    with pytest.raises(GraphError, match="a graph is a JSON object, got str"):
        AssemblyGraph.from_json(json.dumps("graphs/chair.json"))
    with pytest.raises(GraphError, match="got list"):
        AssemblyGraph.from_json("[]")
    with pytest.raises(TypeError, match="path or parsed JSON"):
        load_graph(42)  # type: ignore[arg-type]
    assert AssemblyGraph.from_json(json.dumps(wide_graph(3, 2, 0))).parts  # positive control


def recursive_align(g: AssemblyGraph, alpha: float = 1.0) -> dict:
    """align_graph as it was written first (recursive; every node scans every connection): the reference the
    iterative one must agree with exactly."""
    from dataclasses import replace

    from connector_envs.alignment import _points_from, align
    from connector_envs.geometry import Pose

    def frame(node):
        kids = g.children.get(node, ())
        if not kids:
            return {node: Pose.identity()}
        sub = {k: frame(k) for k in kids}
        placed = {kids[0]: Pose.identity()}
        edges = [e for e in g.connections if e.nodes[0] in sub and e.nodes[1] in sub]
        while len(placed) < len(kids):
            for e in edges:
                a, b = e.nodes
                if (a in placed) == (b in placed):
                    continue
                anchor, moving = (a, b) if a in placed else (b, a)
                ra = [i.attachment_1 if anchor == a else i.attachment_2 for i in e.instances]
                rm = [i.attachment_2 if anchor == a else i.attachment_1 for i in e.instances]
                anchor_frame = {p: placed[anchor].compose(q) for p, q in sub[anchor].items()}
                xb, nb = _points_from(g.attachment, ra, anchor_frame.__getitem__)
                xa, na = _points_from(g.attachment, rm, sub[moving].__getitem__)
                pose = align(xa, na, xb, nb, alpha)
                if pose.free_axis is None and placed[anchor].free_axis is not None:
                    pose = replace(pose, free_axis=placed[anchor].free_axis)
                placed[moving] = pose
                break
        return {p: placed[k].compose(q) for k in kids for p, q in sub[k].items()}

    return frame(g.root)


def _same_poses(a: dict, b: dict, atol: float = 0.0) -> bool:
    import numpy as np

    def same(x, y) -> bool:
        axes = (x.free_axis is None and y.free_axis is None) or (
            x.free_axis is not None
            and y.free_axis is not None
            and np.allclose(x.free_axis, y.free_axis, rtol=0, atol=atol)
        )
        return np.allclose(x.R, y.R, rtol=0, atol=atol) and np.allclose(x.t, y.t, rtol=0, atol=atol) and axes

    return list(a) == list(b) and all(same(a[k], b[k]) for k in a)


def _depth(g: AssemblyGraph) -> int:
    depth, stack = 0, [(g.root, 1)]
    while stack:
        node, d = stack.pop()
        depth = max(depth, d)
        stack.extend((k, d + 1) for k in g.children.get(node, ()))
    return depth


@pytest.mark.parametrize("seed", range(6))
def test_the_iterative_alignment_agrees_with_the_recursive_one(seed):
    from connector_envs.alignment import align_graph

    g = load_graph(wide_graph((5, 20, 60)[seed % 3], (2, 3, 6)[seed % 3], seed))
    # bit for bit where a part sits at most two sub-assemblies deep (as in every shipped task); deeper, the
    # union-find's compressed chains associate their products differently: last-bit differences only
    exact = _depth(g) <= 3
    assert _same_poses(align_graph(g), recursive_align(g), atol=0.0 if exact else 1e-12)


def test_the_shipped_graphs_align_as_before():
    from connector_envs.alignment import align_graph
    from connector_envs.registry import TASKS
    from connector_envs.resources import graphs_dir

    for task in TASKS:
        g = load_graph(graphs_dir() / f"{task}.json")
        assert _depth(g) <= 3, task
        # bit for bit: the scene's design poses come from align_graph, so the simulation is unchanged
        assert _same_poses(align_graph(g), recursive_align(g)), task


def test_alignment_work_grows_linearly_with_depth(monkeypatch):
    """Counted, not timed: the pose compositions a deep chain costs. The recursive reference re-composes every
    part below at every level (quadratic: the positive control); the union-find with path compression costs
    O(n log n) amortised (each doubling a little over twice the work)."""
    import math

    from connector_envs.alignment import align_graph
    from connector_envs.geometry import Pose

    calls = [0]
    compose = Pose.compose

    def counted(self, other):
        calls[0] += 1
        return compose(self, other)

    monkeypatch.setattr(Pose, "compose", counted)

    def work(align, depth: int) -> int:
        g = load_graph(deep_graph(depth))
        calls[0] = 0
        align(g)
        return calls[0]

    fast = [work(align_graph, d) for d in (100, 200, 400)]
    slow = [work(recursive_align, d) for d in (100, 200, 400)]
    assert slow[2] / slow[1] > 3.5 and slow[1] / slow[0] > 3.5  # positive control: quadratic
    assert fast[2] / fast[1] < 2.6 and fast[1] / fast[0] < 2.6, fast
    assert fast[2] < 400 * math.log2(400), fast


def test_a_composition_as_deep_as_allowed_aligns():
    import sys

    from connector_envs.alignment import align_graph

    g = load_graph(deep_graph(rules.MAX_DEPTH))
    limit = sys.getrecursionlimit()
    with pytest.raises(RecursionError):  # positive control: recursion cannot go this deep
        recursive_align(g)
    assert sys.getrecursionlimit() == limit
    poses = align_graph(g)
    assert len(poses) == rules.MAX_DEPTH + 1


def test_a_huge_integer_and_an_endless_file_are_graph_errors(tmp_path, monkeypatch):
    path = tmp_path / "g.json"
    path.write_text('{"schema_version": ' + "9" * 5000 + "}")
    with pytest.raises(GraphError, match="number too long"):
        load_graph(path)
    from connector_envs.graph import parse

    monkeypatch.setattr(parse, "MAX_GRAPH_BYTES", 1 << 20)
    with pytest.raises(
        GraphError, match="larger than 1048576 bytes"
    ):  # read 1 MiB + 1, not until memory runs out
        load_graph("/dev/zero")
    path.write_text(json.dumps(wide_graph(5, 2, 0)))
    assert load_graph(path).parts  # positive control: a graph file still loads
