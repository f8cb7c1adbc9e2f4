"""The scripted strategies' behaviour, one rule at a time: the grid is sized to the attachment and visited
centre out, Random Search perturbs around the believed target (no walk), the guards abandon a blocked
move, a contact outside the mouth's heights and a part that slid off an edge; and, on the real envs, the
operations they used to miss and the ordering the protocol expects (tuning seeds only, below 10 000)."""

from __future__ import annotations

import numpy as np
import pytest

from connector_envs.benchmark import TrialKey, run_trial
from connector_envs.benchmark.records import model_fingerprint
from connector_envs.contract import MAX_TRANSLATION, OBS, OBS_SIZE
from connector_envs.env import AssemblyEnv
from connector_envs.strategies import search
from connector_envs.strategies.search import (
    ForcePositionHybrid,
    GridSearch,
    RandomSearch,
    SpiralSearch,
    centre_out,
    grid_resolution,
    grid_waypoints,
    search_grid,
)

INFO = {
    "operation": 0,
    "operation_type": "dowel",
    "operation_stage": "insertion",
    "screw_pitch": 0.0,
    "step_budget": 400,
    "attachment_diameter": 0.008,
    "insertion_depth": 0.01,
    "perturbation": 0.003,
}


def obs_at(xyz, force=(0.0, 0.0, 0.0)) -> np.ndarray:
    """An observation with the believed error ``xyz`` (m) and the wrist force ``force`` (N)."""
    o = np.zeros(OBS_SIZE, dtype=np.float32)
    o[OBS.believed_error] = xyz
    o[OBS.force] = force
    return o


def test_the_grid_is_the_papers_square_sized_to_the_attachment_centre_out():
    assert grid_resolution(0.0) == search.GRID_RESOLUTION  # unknown size: the paper's 2 mm
    assert grid_resolution(0.02) == search.GRID_RESOLUTION  # wide: the paper's 2 mm
    assert grid_resolution(0.008) == pytest.approx(search.FINE_FRACTION * 0.008)
    assert grid_resolution(0.0032) == search.MIN_RESOLUTION  # a LEGO pin: as fine as it goes
    for diameter in (0.0, 0.008, 0.0032):
        pts = search_grid(diameter)
        assert np.allclose(np.abs(pts).max(axis=0), search.GRID_SIDE / 2)  # the whole 1 cm square
        r = np.linalg.norm(pts, axis=1)
        assert np.all(np.diff(r) >= -1e-12)  # centre out
        assert {tuple(p) for p in np.round(pts, 9)} == {
            tuple(p) for p in np.round(grid_waypoints(search.GRID_SIDE, grid_resolution(diameter)), 9)
        }
    # finer for a narrower attachment, so more points
    assert len(search_grid(0.0032)) > len(search_grid(0.008)) > len(search_grid(0.0))
    # a uniform offset in the 3 mm square is covered by the first points, not the corners
    pts = search_grid(0.0)
    assert np.abs(pts[:16]).max() < 0.0031 and np.abs(pts[-4:]).min() > 0.0049
    np.testing.assert_array_equal(centre_out(pts[::-1]), pts)


def test_random_search_perturbs_around_the_believed_target_and_does_not_walk():
    s = RandomSearch(seed=3)
    s.reset(obs_at((0, 0, 0.01)), INFO)
    targets = []
    for _ in range(3000):  # pressing on the surface at the believed target
        a = s.act(obs_at((0, 0, 0.0), (0, 0, -10)), INFO)
        targets.append(a[:2] * MAX_TRANSLATION / search.MOVE_GAIN)  # where it asked to go
    t = np.array(targets[5:])
    assert np.allclose(t.mean(axis=0), 0, atol=3e-5)
    early, late = t[:1000].std(), t[-1000:].std()
    assert early == pytest.approx(search.RANDOM_SPREAD, rel=0.15) and late == pytest.approx(early, rel=0.15)
    walk = np.cumsum(t, axis=0)  # positive control: the same draws added up do walk away
    assert walk[-1000:].std() > 10 * late


def _moving(strategy: GridSearch, steps: int, xy) -> list[int]:
    """Points the strategy aims at while the held part stays at believed ``xy`` at hover height."""
    seen = []
    for _ in range(steps):
        strategy.act(obs_at((*xy, strategy._hover_z())), INFO)
        seen.append(strategy.i)
    return seen


def test_a_move_that_stops_getting_closer_is_abandoned():
    s = GridSearch(seed=0)
    s.reset(obs_at((0, 0, 0.02)), INFO)
    s.surface, s.phase, s.i = 0.01, "move", 1
    s.target = s.points[1].copy()
    far = s.target + 0.002  # caught 2.8 mm from its point: no progress
    seen = _moving(s, search.GUARD_STEPS + 2, far)
    assert seen[-1] != 1  # it moved on to another point
    # positive control: a part that keeps coming closer keeps its point
    s.reset(obs_at((0, 0, 0.02)), INFO)
    s.surface, s.phase, s.i = 0.01, "move", 1
    s.target = s.points[1].copy()
    for k in range(search.GUARD_STEPS + 2):
        xy = s.target + 0.002 * (1 - (k + 1) / 10)
        s.act(obs_at((*xy, s._hover_z())), INFO)
        assert s.i == 1 and s.phase == "move"


def _descend_onto(strategy: GridSearch, height: float) -> None:
    """Let the held part come down to believed ``height`` and stop there (a contact)."""
    strategy.phase, strategy.last_z = "descend", np.inf
    for z in (height + 0.002, height, height):
        strategy.act(obs_at((*strategy.target, z), (0, 0, -10)), INFO)


def test_a_contact_where_the_mouth_cannot_be_is_not_the_surface():
    depth, bound = INFO["insertion_depth"], INFO["perturbation"]
    for height in (depth + bound + 0.004, depth - bound - 0.004):  # on a neighbour; beside the part
        s = GridSearch(seed=0)
        s.reset(obs_at((0, 0, 0.03)), INFO)
        s.target = s.points[0].copy()
        _descend_onto(s, height)
        assert s.surface is None and s.i == 1 and s.phase == "lift"
    s = GridSearch(seed=0)  # positive control: a contact where the mouth can be is the surface
    s.reset(obs_at((0, 0, 0.03)), INFO)
    s.target = s.points[0].copy()
    _descend_onto(s, depth + 0.001)
    assert s.surface == pytest.approx(depth + 0.001, abs=1e-6) and s.phase == "jammed" and s.i == 0


def test_sinking_deeper_than_the_connector_is_sliding_off_not_an_insertion():
    depth = INFO["insertion_depth"]
    s = GridSearch(seed=0)
    s.reset(obs_at((0, 0, 0.03)), INFO)
    s.surface, s.phase, s.timer, s.best_sunk = depth, "jammed", 0, 0.0
    s.act(obs_at((0, 0, depth - 0.004), (0, 0, -5)), INFO)  # 4 mm in: an insertion
    assert s.phase == "inserted"
    s.act(obs_at((0, 0, depth - 0.008), (0, 0, -5)), INFO)  # 8 mm: still within its 10 mm
    assert s.phase == "inserted"
    s.act(obs_at((0, 0, depth - depth - search.SLID_OFF - 0.001), (0, 0, -5)), INFO)  # past its depth
    assert s.phase == "lift" and s.i == 1


def test_the_catalogue_sizes_are_public_and_never_depend_on_the_hidden_offset():
    env = AssemblyEnv("lego_figure", operation=0)
    sizes = set()
    for seed in range(4):
        _, info = env.reset(seed=seed)
        sizes.add((info["attachment_diameter"], info["insertion_depth"], info["perturbation"]))
        assert np.any(info["hidden_offset"] != 0)  # positive control: the offsets do differ
    assert sizes == {(0.0032, 0.003, 0.003)}  # the hand's pin in the graph, the protocol's bound


def test_scripted_records_carry_their_version():
    assert model_fingerprint("grid") == f"scripted-{search.VERSION}"
    assert model_fingerprint("py:my.module:Mine") == ""


def test_strategies_solve_operations_the_previous_release_missed():
    # The chair seat between the side frames (0 of 100 for Grid and Hybrid before the stall guard) and a
    # LEGO hand onto its arm (a 1 cm grid at 2 mm on a 3.2 mm pin: 0 of 100).
    for task, op in (("chair", 16), ("lego_figure", 1)):
        for name in ("grid", "hybrid", "spiral"):
            wins = sum(run_trial(TrialKey(task, op, name, s), isolate=False).success for s in range(3))
            assert wins >= 2, (task, op, name, wins)


def test_random_search_fails_where_the_searches_succeed():
    seeds = range(4)
    rate = {
        n: np.mean([run_trial(TrialKey("plane", 5, n, s), isolate=False).success for s in seeds])
        for n in ("random", "hybrid", "spiral")
    }
    assert rate["random"] <= 0.25 < 0.75 <= min(rate["hybrid"], rate["spiral"]), rate


@pytest.mark.parametrize("cls", [GridSearch, ForcePositionHybrid, SpiralSearch, RandomSearch])
def test_an_engaged_screw_is_turned_home_by_every_strategy(cls):
    s = cls(seed=0)
    s.reset(obs_at((0, 0, 0.05)), {**INFO, "operation_stage": "fastening", "screw_pitch": 0.0018})
    o = obs_at((0, 0, 0.01))
    o[OBS.screw_engaged] = 1.0
    a = s.act(o, INFO)
    assert a[5] == -1.0 and a[2] < 0  # clockwise, down at the pitch
