"""Scripted connection strategies: the paper's three (Section V-C: Random Search, Grid Search, Force-Position
Hybrid) and a force-guided spiral search, the common industrial peg-in-hole method.

They see only the observation and the public info (:data:`~connector_envs.contract.PUBLIC_INFO`): the
believed offset of the held attachment from its target (``obs[OBS.believed_error]``), the wrist wrench
(``obs[OBS.force]``, flange frame, tool axis vertical), the screw flags, and the catalogue size of the held
attachment (its diameter and insertion depth). Every one of them, once a screw has engaged, turns it home
(clockwise seen from above, descending at the pitch). Parameters are module constants, tuned on seeds
below 10 000 (``benchmarks/tune_strategies.py``); the leaderboard draws its seeds from 10 000 on.

Heights are measured from the first contact: the hidden offset moves the fixed component up or down as well,
so the believed height of the hole's mouth is only known once something touches. The highest contact seen
is the surface; sinking below it by more than the connector's insertion depth means the part slid off an
edge (beside the hole's part), not that it went in.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..contract import ACTION_SIZE, MAX_TILT, MAX_TRANSLATION, OBS, SERVO_LAG, screw_engaged
from .base import screw_pitch, screw_turn

#: Each scripted strategy's version (its class's ``version``), in every record it makes (``model_sha``):
#: bump a class's with any change of its behaviour, so that a resumed or reused leaderboard reruns that
#: strategy's trials instead of counting another version's (the others' records stay valid).
#: 1: the first release's; 2: sized grid centre out, guards, the paper's Random, the spiral;
#: 3 (Grid, Hybrid): a bottomed-out socket beside a stud is no insertion, a move caught on a neighbour
#: ends in an attempt where it stands, lifts clear of a neighbour met above the mouth's heights;
#: 4 (Grid, Hybrid): a first contact up to ENTRY below the mouth's heights is the mouth (a chamfer).

#: Hover height above the surface while moving between attempts (m).
HOVER = 0.0008
#: Downward speed of an insertion attempt (action units) and the push once in contact.
DESCEND = 1.0
PUSH = 0.5
#: A step that moves less than this (m, believed z) while pushing down, with more than CONTACT_FORCE on
#: the wrist, counts as stalled (contact).
STALL = 0.05e-3
CONTACT_FORCE = 2.0
#: Below the surface by this much (m), or by half the insertion depth if that is less: the held part
#: went in. Deeper than the insertion depth plus SLID_OFF: it slid off an edge.
INSERTED = 1.0e-3
SLID_OFF = 0.8e-3
#: The hole's mouth lies within the perturbation bound of its believed height; a contact further than
#: that plus Z_MARGIN (m) above or below it is something else (a neighbour, the table beside the part).
Z_MARGIN = 0.5e-3
#: Random Search (the paper's): lateral perturbations around the believed target, drawn afresh each step
#: (m, standard deviation), while pushing down.
RANDOM_SPREAD = 0.3e-3
#: Grid Search: square side (m), as in the paper, and resolution: the paper's 2 mm at most, and at most
#: a fraction FINE_FRACTION of the attachment's diameter, so that neighbouring attempts' capture regions
#: overlap (measured: about 1 mm of lateral error for an 8 mm dowel, 0.7 mm for a 3.2 mm LEGO pin);
#: at least MIN_RESOLUTION.
GRID_SIDE = 0.01
GRID_RESOLUTION = 0.002
FINE_FRACTION = 0.19
MIN_RESOLUTION = 0.0012
#: Perturbation on a jam (m); steps to spend on a jam on the surface, and on one that went partly in
#: (deeper than PARTLY_IN, m).
WIGGLE = 0.3e-3
WIGGLE_STEPS = 2
SETTLE_STEPS = 6
#: Hybrid: steps on a jam that feels no lateral force (flat surface).
FLAT_STEPS = 1
PARTLY_IN = 0.15e-3
#: Gain of a lateral move (each step's action is this fraction of the remaining way: the servo's target
#: runs ahead of the part, so a full step overshoots).
MOVE_GAIN = 0.5
#: Close enough to a grid point (and to hover height) to start the attempt (m).
ARRIVED = 0.3e-3
#: Stall guard: a move that has not come PROGRESS (m) closer for GUARD_STEPS steps is abandoned (a part
#: caught against a neighbour); an insertion that has not gone deeper for STUCK_STEPS is pulled out and
#: tried again at the same point RETRIES times (a wedged tenon), then abandoned.
PROGRESS = 0.05e-3
GUARD_STEPS = 3
STUCK_STEPS = 12
RETRIES = 1
#: Sunk to within BOTTOMED (m) of the insertion depth: held still (no correction) so that a real
#: insertion can seat (the env fastens a part that rests in place for a few steps); not fastened after
#: BOTTOMED_STEPS, it bottomed out beside the peg or hole (a socket slid down beside a stud reaches the
#: same depth as one over it), not in it: the next point, no retry.
BOTTOMED = 0.3e-3
BOTTOMED_STEPS = 6
#: Grid / Hybrid: how far below the mouth's lowest height a first contact may be and still be the mouth
#: (a tip caught in its chamfer), m.
ENTRY = 1.0e-3
#: Hybrid: lateral force that starts a force-guided correction (N), the virtual stiffness that turns it
#: into a step (N/m) and the largest step (m).
LATERAL_FORCE = 1.0
FORCE_STIFFNESS = 5000.0
FINE_STEP = 0.6e-3
#: How far below the held part the servo target is held while pushing in contact (m): the push's force
#: is SERVO_STIFFNESS times this.
PRESS = 0.003
#: Spiral: how far below the part the servo target is held while sliding (m: a push of SERVO_STIFFNESS
#: times this), the spiral's pitch as a fraction of the grid's resolution for the attachment, the speed
#: along it (m per step), its largest radius (m: the paper's 1 cm square's half side) and the steps a
#: pause over a possible mouth lasts before the spiral goes on.
SPIRAL_PRESS = 0.00125
SPIRAL_FRACTION = 1.0
SPIRAL_SPEED = 0.35e-3
PROBE_STEPS = 3
#: Spiral steps skipped by a hop over whatever stopped the slide (a neighbour, an edge).
HOP = 6
SPIRAL_RADIUS = 0.005


def grid_waypoints(side: float = GRID_SIDE, resolution: float = GRID_RESOLUTION) -> np.ndarray:
    """The (n, 2) offsets of an S-shaped traversal of a ``side`` square at ``resolution``, centred on 0:
    rows along x, alternating direction, rows ordered along y (the paper's order)."""
    n = round(side / resolution) + 1
    axis = np.linspace(-side / 2, side / 2, n)
    rows = [[(x, y) for x in (axis if i % 2 == 0 else axis[::-1])] for i, y in enumerate(axis)]
    return np.array([p for row in rows for p in row])


def centre_out(points: np.ndarray) -> np.ndarray:
    """``points`` from the centre outwards (by distance, then by angle): a uniform offset is covered by
    the inner points first, and the square's corners, which lie outside a small perturbation, come last."""
    r = np.round(np.linalg.norm(points, axis=1), 9)
    angle = np.arctan2(points[:, 1], points[:, 0])
    return points[np.lexsort((angle, r))]


def grid_resolution(diameter: float) -> float:
    """Grid step for a held attachment of ``diameter`` (m; 0 if unknown): the paper's 2 mm, finer for a
    narrow one (its capture region is smaller)."""
    if diameter <= 0:
        return GRID_RESOLUTION
    return float(np.clip(FINE_FRACTION * diameter, MIN_RESOLUTION, GRID_RESOLUTION))


def search_grid(diameter: float) -> np.ndarray:
    """The paper's 1 cm square at :func:`grid_resolution`, centre out."""
    return centre_out(grid_waypoints(GRID_SIDE, grid_resolution(diameter)))


def _height(obs: np.ndarray) -> float:
    """Believed height of the held attachment above its target (m), as the observation holds it."""
    return float(obs[OBS.believed_error][2])


class _Base:
    name = "base"
    version = 2

    def __init__(self, seed: int = 0):
        self.rng = np.random.default_rng(seed)

    def reset(self, obs: np.ndarray, info: Mapping[str, Any]) -> None:
        self.pitch = screw_pitch(info)
        # A screw passes through its clearance hole before its thread catches (the engaged flag says when):
        # its depth is not the insertion test's.
        fastening = info.get("operation_stage") == "fastening"
        self.diameter = float(info.get("attachment_diameter", 0.0) or 0.0)
        self.depth = 0.0 if fastening else float(info.get("insertion_depth", 0.0) or 0.0)
        # The held attachment meets the hole's mouth about its insertion depth above its target, give or
        # take the perturbation: a contact outside that window of believed heights is not the hole's
        # surface (above it a neighbour blocks the way, below it the part went past the fixed one's edge).
        bound = float(info.get("perturbation", 0.0) or 0.0)
        self.window = bound + Z_MARGIN if bound > 0 and self.depth > 0 else np.inf
        self.surface: float | None = None  # believed z of the highest contact
        self.last_z = _height(obs)
        # Where the gripper's servo target is (believed frame): every action moves it, and the gripper
        # keeps it within SERVO_LAG of where the flange is, as the robot's own controller does.
        self.cmd = np.asarray(obs[OBS.believed_error], dtype=float).copy()

    @property
    def inserted(self) -> bool:
        """The held part went in (deep enough, not past its depth): it is being pushed home."""
        return getattr(self, "phase", "") == "inserted"

    def _commit(self, a: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """Finish an action: keep the tool level and follow the servo target it sets."""
        a = self._keep_level(np.clip(a, -1.0, 1.0), obs)
        self._before = (self.cmd.copy(), np.asarray(obs[OBS.believed_error], dtype=float))
        self.executed(a)
        return a

    def executed(self, action: np.ndarray) -> None:
        """The env got ``action`` for the last observation (a residual policy changes this strategy's
        action before the env gets it): follow the servo target it really sets."""
        cmd, q = self._before
        step = np.clip(np.asarray(action, dtype=float)[:3], -1.0, 1.0) * MAX_TRANSLATION
        self.cmd = np.clip(cmd + step, q - SERVO_LAG, q + SERVO_LAG)

    def _servo_to_xy(self, xy: np.ndarray) -> np.ndarray:
        """Lateral action that puts the servo target at ``xy`` (in one step where it can)."""
        return np.clip((xy - self.cmd[:2]) / MAX_TRANSLATION, -1.0, 1.0)

    def _servo_to_z(self, z: float) -> float:
        return float(np.clip((z - self.cmd[2]) / MAX_TRANSLATION, -1.0, 1.0))

    def _press(self, obs: np.ndarray) -> float:
        """Vertical action that keeps the servo target PRESS below the held part: a steady push of about
        SERVO_STIFFNESS * PRESS, which a lift undoes in one step."""
        return self._servo_to_z(_height(obs) - PRESS)

    def act(self, obs: np.ndarray, info: Mapping[str, Any] | None = None) -> np.ndarray:
        """An engaged screw is turned home; otherwise the strategy's own :meth:`_decide`."""
        return self._commit(self._screw() if screw_engaged(obs) else self._decide(obs), obs)

    def _decide(self, obs: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _screw(self) -> np.ndarray:
        return screw_turn(self.pitch)

    @staticmethod
    def _toward(obs: np.ndarray, xy: np.ndarray) -> np.ndarray:
        """Lateral action that moves the believed attachment to ``xy`` (believed offset from the target)."""
        return np.clip(MOVE_GAIN * (xy - obs[OBS.believed_error][:2]) / MAX_TRANSLATION, -1.0, 1.0)

    def _stalled(self, obs: np.ndarray) -> bool:
        """Pushing down, barely moving, and the wrist feels the push: in contact."""
        return self._stopped(obs) and abs(float(obs[OBS.force][2])) > CONTACT_FORCE

    def _stopped(self, obs: np.ndarray) -> bool:
        """Moved down less than STALL since the last call (the first call after ``last_z = inf``: no)."""
        z = _height(obs)
        moved, self.last_z = self.last_z - z, z
        return moved < STALL

    def _touch(self, z: float) -> bool:
        """A contact at believed height ``z``: the surface is the highest contact seen within the window
        of heights the hole's mouth can have. False for a contact outside it (not the surface)."""
        if not self._in_window(z):
            return False
        self.surface = z if self.surface is None else max(self.surface, z)
        return True

    def _hover_z(self, unknown: float = 0.0) -> float:
        """Above the surface; before the surface is known, above the highest the mouth can be (without a
        perturbation bound: above ``unknown``)."""
        if self.surface is not None:
            return self.surface + HOVER
        return (self.depth + self.window if np.isfinite(self.window) else unknown) + HOVER

    def _in_window(self, z: float) -> bool:
        """Whether believed height ``z`` is one at which the held attachment can meet the hole's mouth."""
        return abs(z - self.depth) <= self.window

    def _sunk(self, obs: np.ndarray) -> float:
        """How far below the surface the held attachment is (m; 0 before any contact)."""
        return 0.0 if self.surface is None else self.surface - _height(obs)

    def _went_in(self, sunk: float) -> bool:
        """Sunk like an insertion: deep enough to be in the hole, not so deep it slid off an edge."""
        deep = min(INSERTED, 0.5 * self.depth) if self.depth else INSERTED
        return deep < sunk and not self._slid_off(sunk)

    def _slid_off(self, sunk: float) -> bool:
        return bool(self.depth) and sunk > self.depth + SLID_OFF

    @staticmethod
    def _keep_level(a: np.ndarray, obs: np.ndarray) -> np.ndarray:
        a[3:5] = np.clip(-0.5 * obs[OBS.tool_rotation][:2] / MAX_TILT, -1, 1)
        return a


class RandomSearch(_Base):
    """The paper's Random Search: lower the held part until the believed distance to the target stops
    decreasing, then push down with small random lateral perturbations around the believed target (drawn
    afresh each step, not a walk: it searches nothing beyond its spread)."""

    name = "random"

    def reset(self, obs: np.ndarray, info: Mapping[str, Any]) -> None:
        super().reset(obs, info)
        self.best = float(np.linalg.norm(obs[OBS.believed_error]))
        self.pressing = False

    def _decide(self, obs: np.ndarray) -> np.ndarray:
        a = np.zeros(ACTION_SIZE)
        d = float(np.linalg.norm(obs[OBS.believed_error]))
        if not self.pressing:
            a[:2] = self._toward(obs, np.zeros(2))
            a[2] = -DESCEND
            if d > self.best - STALL:
                self.pressing = True
            self.best = min(self.best, d)
        else:
            a[:2] = self._toward(obs, self.rng.normal(0.0, RANDOM_SPREAD, 2))
            a[2] = -PUSH
        return a


class GridSearch(_Base):
    """The paper's 1 cm square around the believed target, at 2 mm (finer for a narrow attachment:
    :func:`grid_resolution`), visited centre out; at each point an insertion attempt: descend until it
    stops moving (position only: Grid Search has no force sensor). A jam that went partly in (on a
    chamfer) is wiggled around where it stands for a few steps, a jam on the surface briefly; then the
    next point. A move that stops getting closer (caught on a neighbour) is abandoned, and so is a
    contact outside the heights the hole's mouth can have (on a neighbour, or beside the part); an
    insertion that stops going deeper is pulled out and retried once, and one that sinks deeper than the
    connector's insertion depth (it slid off an edge) is abandoned."""

    name = "grid"
    version = 4

    def reset(self, obs: np.ndarray, info: Mapping[str, Any]) -> None:
        super().reset(obs, info)
        self.points = search_grid(self.diameter)
        self.i = 0
        self.phase = "move"
        self.timer = 0
        self.target = self.points[0].copy()
        self.best_sunk = 0.0
        self.best_distance = np.inf
        self.retries = 0
        self.move_z: float | None = None  # height of the moves; None: the start height

    def _next_point(self, above: float = -np.inf) -> None:
        """Lift (clear of a neighbour met at believed height ``above``) and go to the next point."""
        self.i = (self.i + 1) % len(self.points)
        self.target = self.points[self.i].copy()
        self.phase, self.timer, self.best_distance, self.retries = "lift", 0, np.inf, 0
        self.move_z = max(self._hover_z(), above + HOVER)

    def _retry(self) -> None:
        """Stuck part way in (wedged): pull out and try the same point again, RETRIES times."""
        if self.retries >= RETRIES:
            return self._next_point()
        self.retries += 1
        self.phase, self.timer, self.best_distance = "lift", 0, np.inf
        self.move_z = self._hover_z()

    def _decide(self, obs: np.ndarray) -> np.ndarray:
        a = np.zeros(ACTION_SIZE)
        sunk, z = self._sunk(obs), _height(obs)
        descending_in = self.phase == "descend" and self._in_window(z)
        if (self.phase == "jammed" or descending_in) and self._went_in(sunk):
            self.phase, self.timer, self.best_sunk, self.bottomed = "inserted", 0, sunk, 0
        if self.phase == "inserted":  # in: push home, correcting laterally as a jam would
            a[2] = self._press(obs)
            self.timer += 1
            if sunk > self.best_sunk + STALL:
                self.best_sunk, self.timer = sunk, 0
            if self._bottom(sunk):
                self.bottomed += 1
            elif self.timer > 1:
                a[:2] = self.correction(obs)
            if self._slid_off(sunk) or self.bottomed >= BOTTOMED_STEPS:
                self._next_point()
            elif self.timer >= STUCK_STEPS:
                self._retry()
            return a
        hover = self.cmd[2] if self.move_z is None else self.move_z
        if self.phase == "lift":  # straight up to hover height (no lateral push: free of a neighbour)
            a[:2], a[2] = self._servo_to_xy(obs[OBS.believed_error][:2]), self._servo_to_z(hover)
            if z > hover - 0.5 * HOVER:
                self.phase = "move"
        if self.phase == "move":  # at hover height (before the first contact: at the start height)
            a[:2], a[2] = self._servo_to_xy(self.target), self._servo_to_z(hover)
            distance = float(np.linalg.norm(obs[OBS.believed_error][:2] - self.target))
            if distance < self.best_distance - PROGRESS:
                self.best_distance, self.timer = distance, 0
            else:
                self.timer += 1
            if distance < ARRIVED and z >= hover - ARRIVED:
                self.phase, self.last_z = "descend", np.inf  # judged from its first step down
            elif self.timer >= GUARD_STEPS:  # caught on a neighbour: an attempt where it stands
                self.phase, self.last_z = "descend", np.inf
        elif self.phase == "descend":  # laterally compliant: a chamfer may centre it
            a[2] = -DESCEND
            if self.contact(obs):
                if self._touch(z):
                    self.phase, self.timer, self.best_sunk = "jammed", 0, self._sunk(obs)
                else:  # on a neighbour, or beside the part: nothing to insert here
                    self._next_point(above=z)
        elif self.phase == "jammed":
            a[2] = self._press(obs)
            a[:2] = self.correction(obs)
            self.timer += 1
            if sunk > self.best_sunk + STALL:  # still going in: keep at it
                self.best_sunk, self.timer = sunk, 0
            if self.timer >= self.jam_patience(obs):
                self._next_point()
        return a

    def _in_window(self, z: float) -> bool:
        """As the base's, and down to ENTRY further below: a first contact can be a tip already in the
        mouth's chamfer (with a 1 mm bound the window is 1.5 mm, and a tenon caught 0.9 mm into its
        chamfer was taken for one beside the part)."""
        return -self.window - ENTRY <= z - self.depth <= self.window

    def _bottom(self, sunk: float) -> bool:
        """Sunk about the insertion depth: where a real insertion seats."""
        return bool(self.depth) and sunk > self.depth - BOTTOMED

    def contact(self, obs: np.ndarray) -> bool:
        """The descent has met something: position only (no force sensor), it stopped moving."""
        return self._stopped(obs)

    def jam_patience(self, obs: np.ndarray) -> int:
        """Steps to spend on a jam: more on one that went partly in (on a chamfer)."""
        return SETTLE_STEPS if self.best_sunk > PARTLY_IN else WIGGLE_STEPS

    def correction(self, obs: np.ndarray) -> np.ndarray:
        """Lateral action while jammed: small random perturbations around where it stands."""
        return np.clip(self.rng.uniform(-WIGGLE, WIGGLE, 2) / MAX_TRANSLATION, -1, 1)


def force_correction(obs: np.ndarray) -> np.ndarray | None:
    """Lateral step against the lateral wrist force (its magnitude sets the step, its direction the way),
    as an action; None when the lateral force is too small to say where the hole is."""
    lateral = np.asarray(obs[OBS.force][:2], dtype=float)
    if float(np.linalg.norm(lateral)) < LATERAL_FORCE:
        return None
    step = -lateral / FORCE_STIFFNESS
    norm = float(np.linalg.norm(step))
    if norm > FINE_STEP:
        step *= FINE_STEP / norm
    return np.clip(step / MAX_TRANSLATION, -1, 1)


class ForcePositionHybrid(GridSearch):
    """Grid Search plus the wrist force sensor: while jammed, the held part is moved against the lateral
    contact force (its magnitude sets the step, its direction the way), which walks a tip caught on a
    hole's edge or chamfer into the hole; a jam that feels no lateral force (flat on the surface, no
    edge to follow) is left at once. (Detecting the contact itself by force, a step before the motion
    stops, was tried and lost: the first touch is often the tip entering a chamfer.)"""

    name = "hybrid"

    def jam_patience(self, obs: np.ndarray) -> int:
        """A jam on the flat surface pushes straight back (no lateral force): no edge to walk into the
        hole, so the next point at once; one on an edge or chamfer gets Grid Search's patience."""
        lateral = float(np.linalg.norm(obs[OBS.force][:2]))
        if self.best_sunk <= PARTLY_IN and lateral < LATERAL_FORCE:
            return FLAT_STEPS
        return super().jam_patience(obs)

    def correction(self, obs: np.ndarray) -> np.ndarray:
        step = force_correction(obs)
        return super().correction(obs) if step is None else step


class SpiralSearch(_Base):
    """Force-guided spiral search (beyond the paper; the common industrial peg-in-hole method): descend to
    the first contact, then slide the held part over the surface along an Archimedean spiral around the
    believed target with a constant light push. Where it sinks a little (the tip over the hole's mouth)
    the spiral pauses and the part is pushed in, moved against the lateral wrist force; deep enough, it
    is pushed home; if not, the spiral goes on. The spiral's pitch is sized to the attachment's diameter;
    a part that slides off an edge, or stays stuck part way, is lifted back to the surface and the spiral
    goes on."""

    name = "spiral"

    def reset(self, obs: np.ndarray, info: Mapping[str, Any]) -> None:
        super().reset(obs, info)
        self.spacing = grid_resolution(self.diameter) * SPIRAL_FRACTION
        self.theta = 0.0
        self.phase = "descend"
        self.timer = 0
        self.best_sunk = 0.0

    def _spiral_point(self) -> np.ndarray:
        r = self.spacing * self.theta / (2 * np.pi)
        return r * np.array([np.cos(self.theta), np.sin(self.theta)])

    def _advance(self) -> None:
        """Move the spiral's point on by SPIRAL_SPEED of arc length (restarting beyond its radius)."""
        r = max(self.spacing * self.theta / (2 * np.pi), 0.5 * self.spacing)
        self.theta += SPIRAL_SPEED / r
        if self.spacing * self.theta / (2 * np.pi) > SPIRAL_RADIUS:
            self.theta = 0.0

    def _hold(self, obs: np.ndarray) -> np.ndarray:
        """Lateral action while probing: against the lateral force, else stay where it is."""
        step = force_correction(obs)
        return (
            self._servo_to_xy(np.asarray(obs[OBS.believed_error][:2], dtype=float)) if step is None else step
        )

    def _decide(self, obs: np.ndarray) -> np.ndarray:
        a = np.zeros(ACTION_SIZE)
        sunk, z = self._sunk(obs), _height(obs)
        if self.phase == "descend":
            a[:2] = self._servo_to_xy(self._spiral_point())
            a[2] = -DESCEND
            if self._stalled(obs):  # on the surface, or (outside the window) on a neighbour: hop on
                self.phase = "slide" if self._touch(z) else "climb"
        elif self.phase == "slide":
            if self._slid_off(sunk):
                self.phase = "climb"
            elif sunk > PARTLY_IN:  # over the mouth: stop and push
                self.phase, self.timer, self.best_sunk = "probe", 0, sunk
            else:
                self._advance()
                a[:2] = self._servo_to_xy(self._spiral_point())
                a[2] = self._servo_to_z(z - SPIRAL_PRESS)
                if abs(float(obs[OBS.force][2])) > CONTACT_FORCE:
                    self._touch(z)
        if self.phase in ("probe", "inserted"):
            a[:2] = self._hold(obs)
            a[2] = self._press(obs)
            self.timer += 1
            if sunk > self.best_sunk + STALL:
                self.best_sunk, self.timer = sunk, 0
            if self._went_in(sunk):
                self.phase = "inserted"
            if self._slid_off(sunk) or self.timer >= (
                STUCK_STEPS if self.phase == "inserted" else PROBE_STEPS
            ):
                self.phase = "climb"  # back onto the surface, and the spiral goes on
        if self.phase == "climb":
            a[:2] = 0.0
            hover = self._hover_z(unknown=z)
            a[2] = self._servo_to_z(hover)
            if z > hover - 0.5 * HOVER:
                self.phase, self.last_z = "descend", np.inf
                for _ in range(HOP):
                    self._advance()
        return a


STRATEGIES = {s.name: s for s in (RandomSearch, GridSearch, ForcePositionHybrid, SpiralSearch)}
