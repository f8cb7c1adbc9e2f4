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


def test_a_move_that_stops_getting_closer_ends_in_an_attempt_where_it_stands():
    # Caught on a neighbour (a leg beside the one being placed), the hole is often right below: the
    # point beyond it is what the neighbour blocks.
    s = GridSearch(seed=0)
    s.reset(obs_at((0, 0, 0.02)), INFO)
    s.surface, s.phase, s.i = 0.01, "move", 1
    s.target = s.points[1].copy()
    far = s.target + 0.002  # caught 2.8 mm from its point: no progress
    seen = _moving(s, search.GUARD_STEPS + 1, far)  # (its first step sets the distance to beat)
    assert s.phase == "descend" and seen[-1] == 1  # down where it stands, still for this point
    a = s.act(obs_at((*far, s._hover_z())), INFO)
    assert a[2] < 0 and np.allclose(a[:2], 0)  # straight down, not pushing on toward the point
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


def test_a_neighbour_met_above_the_mouths_heights_is_cleared_before_the_next_move():
    depth, bound = INFO["insertion_depth"], INFO["perturbation"]
    on_top = depth + bound + 0.008  # resting on a neighbour 8 mm above the highest the mouth can be
    s = GridSearch(seed=0)
    s.reset(obs_at((0, 0, 0.03)), INFO)
    s.target = s.points[0].copy()
    _descend_onto(s, on_top)
    assert s.phase == "lift" and s.move_z >= on_top + search.HOVER - 1e-6  # (float32 observations)
    s.cmd = np.array([0.001, 0.0, on_top - 0.003])  # the servo presses down and sideways into it
    a = s.act(obs_at((0, 0, on_top), (3, 0, -10)), INFO)
    assert a[2] > 0 and np.allclose(s.cmd[:2], 0, atol=1e-9)  # up, the sideways press released
    for _ in range(3):  # then over to the next point, at the height clear of the neighbour
        s.act(obs_at((0, 0, s.move_z), (0, 0, 0)), INFO)
    assert s.phase == "move" and s.cmd[2] >= on_top + search.HOVER - 1e-6
    np.testing.assert_allclose(s.cmd[:2], s.target, atol=1e-6)
    # positive control: after a contact on the surface the moves are at the surface's hover height
    s = GridSearch(seed=0)
    s.reset(obs_at((0, 0, 0.03)), INFO)
    s.target = s.points[0].copy()
    _descend_onto(s, depth)
    s.phase, s.timer = "jammed", 99
    s.act(obs_at((*s.target, depth), (0, 0, -10)), INFO)
    assert s.phase == "lift" and s.move_z == pytest.approx(depth + search.HOVER)


def _pressed_in(strategy: GridSearch, sunk: float, steps: int) -> None:
    """Hold the part ``sunk`` below the surface, pushing, with a lateral force on the wrist."""
    for _ in range(steps):
        strategy.act(obs_at((*strategy.target, strategy.surface - sunk), (2, 0, -10)), INFO)


def test_bottoming_out_without_being_fastened_is_beside_the_stud_not_in_the_hole():
    depth = INFO["insertion_depth"]
    for cls in (GridSearch, ForcePositionHybrid):
        s = cls(seed=0)
        s.reset(obs_at((0, 0, 0.03)), INFO)
        s.surface, s.phase, s.timer, s.best_sunk, s.i = depth, "jammed", 0, 0.0, 2
        s.target = s.points[2].copy()
        actions = []
        for _ in range(search.BOTTOMED_STEPS):  # sunk its whole depth: a real insertion would seat now
            actions.append(s.act(obs_at((*s.target, 0.0001), (2, 0, -10)), INFO))
            if s.phase != "inserted":
                break
        assert all(np.allclose(a[:2], 0) for a in actions)  # held still so that it can seat
        assert s.phase == "lift" and s.i == 3 and s.retries == 0  # not fastened: the next point
        # positive control: one wedged half way in is corrected and pulled out for another try there
        s = cls(seed=0)
        s.reset(obs_at((0, 0, 0.03)), INFO)
        s.surface, s.phase, s.timer, s.best_sunk, s.i = depth, "jammed", 0, 0.0, 2
        s.target = s.points[2].copy()
        _pressed_in(s, 0.5 * depth + 0.001, search.STUCK_STEPS + 1)
        assert s.phase == "lift" and s.i == 2 and s.retries == 1


def test_a_first_contact_a_little_below_the_mouths_heights_is_a_tip_in_its_chamfer():
    depth, bound = INFO["insertion_depth"], INFO["perturbation"]
    lowest = depth - bound - search.Z_MARGIN  # the lowest height the mouth can have
    for height, surface in ((lowest - 0.5 * search.ENTRY, True), (lowest - search.ENTRY - 0.0005, False)):
        s = GridSearch(seed=0)
        s.reset(obs_at((0, 0, 0.03)), INFO)
        s.target = s.points[0].copy()
        _descend_onto(s, height)
        assert (s.surface is not None) == surface and (s.phase == "jammed") == surface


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


def test_scripted_records_carry_their_own_strategys_version():
    assert model_fingerprint("grid") == f"scripted-{search.GridSearch.version}"
    assert model_fingerprint("hybrid") == model_fingerprint("grid")  # the Hybrid is a Grid Search
    # A change of one strategy leaves the others' records valid: Random and Spiral are still version 2.
    assert (
        model_fingerprint("random")
        == model_fingerprint("spiral")
        == "scripted-2"
        != model_fingerprint("grid")
    )
    assert model_fingerprint("py:my.module:Mine") == "py-missing"  # no such source on sys.path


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
