"""The benchmark's protocol: every setting that can change a trial's outcome, in one frozen, named and hashed
object that the env, the runner, the records and the CLI share.

A :class:`Protocol` is checked by :class:`~connector_envs.config.EnvConfig` (whose defaults are the paper's
setting, written once there) and identified by :attr:`Protocol.sha` over its settings, not its name: two
runs are comparable exactly when their protocols' hashes are equal. :data:`PROTOCOLS` holds the named
levels; ``paper`` is the paper's protocol (Table 4), unchanged.

Settings that shape only learning (the reward weights) or only the picture (render mode, camera) are not
part of it: they change no trial's success.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

from .config import EnvConfig

_DEFAULT = EnvConfig()


@dataclass(frozen=True)
class Protocol:
    """A named protocol: the hidden pose uncertainty (translation bound per axis in m, spin bound in rad;
    ``rotation_reach``, if not 0, bounds the spin further so that it moves no point of the fixed component
    farther than that many m),
    the wrist sensor's model (its noise as a multiple of the datasheet's; an episode's constant bias, at most
    ``force_bias`` N and ``torque_bias`` N m per axis, and its force drift, at most ``force_drift`` N/s per
    axis; ``latency``: the observation is that many control steps old), the parts' sliding friction (each
    body's drawn per episode in ``[friction_min, friction_max]``), the step budgets of an insertion and a screw,
    the success thresholds (m, rad), the physics timestep (s) and control rate (Hz), the start height above
    the target (m), how a single operation's fixed component is held and the embodiment (``robot``: the
    floating gripper or the Franka Panda).

    Raises:
        ValueError: a setting out of range (the message names it and its range, as the env's do).
    """

    name: str = "paper"
    perturbation: float = _DEFAULT.perturbation
    rotation_perturbation: float = _DEFAULT.rotation_perturbation
    rotation_reach: float = _DEFAULT.rotation_reach
    sensor_noise: float = _DEFAULT.sensor_noise
    force_bias: float = _DEFAULT.force_bias
    torque_bias: float = _DEFAULT.torque_bias
    force_drift: float = _DEFAULT.force_drift
    latency: int = _DEFAULT.latency
    friction_min: float = _DEFAULT.friction_min
    friction_max: float = _DEFAULT.friction_max
    insertion_budget: int = _DEFAULT.insertion_budget
    screw_budget: int = _DEFAULT.screw_budget
    success_translation: float = _DEFAULT.success_translation
    success_rotation: float = _DEFAULT.success_rotation
    timestep: float = _DEFAULT.timestep
    control_frequency: float = _DEFAULT.control_frequency
    start_height: float = _DEFAULT.start_height
    fixture: str = _DEFAULT.fixture
    robot: str = _DEFAULT.robot

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"a protocol's name must be a non-empty string, got {self.name!r}")
        checked = EnvConfig(**self.settings())  # the env's checks, and its normalised values
        for field in SETTINGS:
            object.__setattr__(self, field, getattr(checked, field))

    def settings(self) -> dict[str, Any]:
        """The settings by field name (no name)."""
        return {field: getattr(self, field) for field in SETTINGS}

    @property
    def sha(self) -> str:
        """12 hex digits of the sha256 of the settings (not the name): what records and runs match on. A
        setting added after the first protocols (:data:`ADDED_OFF`) counts only when it is on, so adding one
        keeps the hash of every protocol made before."""
        hashed = {k: v for k, v in self.settings().items() if not (k in ADDED_OFF and v == ADDED_OFF[k])}
        text = json.dumps(hashed, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:12]

    def with_settings(self, **settings: Any) -> Protocol:
        """This protocol with ``settings`` changed; named ``<name>+<field>=<value>,...`` for each one that
        differs (the same protocol, and name, if none does; a named level's if its settings are that level's).

        Raises:
            KeyError: an unknown setting (the message lists the valid ones).
            ValueError: a value out of range.
        """
        unknown = sorted(set(settings) - set(SETTINGS))
        if unknown:
            raise KeyError(f"unknown protocol setting(s) {unknown}; valid: {', '.join(SETTINGS)}")
        changed = dataclasses.replace(self, **settings)
        diff = [_shown(f, v) for f, v in changed.changes(self).items()]
        if not diff:
            return self
        named = _NAMED.get(changed.sha)  # the settings of a named level are that level, by its name
        return (
            named if named is not None else dataclasses.replace(changed, name=f"{self.name}+{','.join(diff)}")
        )

    def changes(self, base: Protocol) -> dict[str, Any]:
        """This protocol's settings that differ from ``base``'s, by field (empty: the same settings)."""
        return {f: getattr(self, f) for f in SETTINGS if getattr(self, f) != getattr(base, f)}

    def differences(self, other: Protocol) -> list[str]:
        """``field: mine != theirs`` for every setting in which ``other`` differs (empty: comparable)."""
        return [f"{f}: {getattr(self, f)!r} != {theirs!r}" for f, theirs in other.changes(self).items()]

    def record(self) -> dict[str, Any]:
        """What a run's settings and a training run's config keep of it (name, hash and settings)."""
        return {"name": self.name, "sha": self.sha, **self.settings()}


#: Settings added after the first protocols had hashes, with the value that leaves the simulation as it was
#: before them ("off").
ADDED_OFF: dict[str, Any] = {
    "rotation_reach": 0.0,
    "force_bias": 0.0,
    "torque_bias": 0.0,
    "force_drift": 0.0,
    "latency": 0,
    "friction_min": _DEFAULT.friction_min,
    "friction_max": _DEFAULT.friction_max,
    "robot": "floating",
}
#: The protocol's settings, in field order.
SETTINGS: tuple[str, ...] = tuple(f.name for f in fields(Protocol) if f.name != "name")
_TYPES = typing.get_type_hints(Protocol)


def _shown(field: str, value: Any) -> str:
    return f"{field}={value:g}" if _TYPES[field] in (int, float) else f"{field}={value}"


#: Named protocols by hash (filled below, once they are defined).
_NAMED: dict[str, Protocol] = {}
#: The paper's protocol (Table 4): the benchmark's default.
PAPER = Protocol()
#: A research lab's sensing and control: the paper's pose uncertainty (wider than the 1-2 mm of the Isaac
#: assembly suites' perceived socket), one control step (50 ms) of sensing latency (learned policies'
#: sense-to-act delay is tens to hundreds of ms) and a wrist sensor's zero drift (0.17 N in 10 min measured on
#: an ATI Mini45). It left the Spiral at 0.95-0.99 on every task, so :data:`PERCEPTION` adds the next real
#: condition. Sources: docs/leaderboard.md, "Levels".
SENSING = dataclasses.replace(PAPER.with_settings(latency=1, force_drift=0.17 / 600), name="sensing")
#: :data:`SENSING` with a vision pipeline's yaw error: a hidden spin of up to 5 degrees (AutoMate's perceived
#: socket rotation noise; IndustReal's real-robot yaw perturbation), bounded so that it moves no point of the
#: fixed component farther than the pose's 3 mm (a pose estimate is judged by how far it moves the object's
#: points; AutoMate's 5 degrees move a point 23 mm off the axis by its 2 mm). Sources: docs/leaderboard.md,
#: "Levels".
PERCEPTION = dataclasses.replace(
    SENSING.with_settings(rotation_perturbation=math.radians(5.0), rotation_reach=0.003), name="perception"
)
#: A production cell's cycle time: 3 s a peg insertion (60 control steps), at the paper's pose uncertainty
#: (a fixtured cell's 1 mm, IndustReal's socket observation noise, let a blind push seat 38 % of the dowels and
#: 30 % of the mortise-tenon joints here, and catch every screw: no search left to measure). The screw budget
#: stays the paper's: this gripper turns at most 0.3 rad a step, far below a powered driver. Sources:
#: docs/leaderboard.md, "Levels".
PRODUCTION = dataclasses.replace(PAPER.with_settings(insertion_budget=60), name="production")
#: The named protocols (levels).
PROTOCOLS: dict[str, Protocol] = {p.name: p for p in (PAPER, SENSING, PERCEPTION, PRODUCTION)}
_NAMED.update({p.sha: p for p in PROTOCOLS.values()})


def get_protocol(protocol: str | Protocol | Mapping[str, Any] | None = None) -> Protocol:
    """A protocol by name (``None``: the paper's), the one given, or the one a run's settings recorded
    (:meth:`Protocol.record`).

    Raises:
        KeyError: an unknown name (the message lists the valid ones).
    """
    if protocol is None:
        return PAPER
    if isinstance(protocol, Protocol):
        return protocol
    if isinstance(protocol, Mapping):
        return protocol_of({"protocol": protocol})
    if protocol not in PROTOCOLS:
        raise KeyError(f"unknown protocol {protocol!r}; valid: {', '.join(PROTOCOLS)}")
    return PROTOCOLS[protocol]


def parse_settings(items: Sequence[str]) -> dict[str, Any]:
    """``["field=value", ...]`` (the CLI's ``--set``) as typed settings.

    Raises:
        ValueError: an item that is not ``field=value``, a value not of the field's type, or an unknown
            field (the message lists the valid ones).
    """
    out: dict[str, Any] = {}
    for item in items:
        field, sep, text = item.partition("=")
        field = field.strip().replace("-", "_")
        if not sep or not field:
            raise ValueError(f"--set takes field=value, got {item!r}; fields: {', '.join(SETTINGS)}")
        if field not in SETTINGS:
            raise ValueError(f"unknown protocol setting {field!r}; valid: {', '.join(SETTINGS)}")
        kind = _TYPES[field]
        try:
            out[field] = kind(text.strip()) if kind in (int, float) else text.strip()
        except ValueError:
            raise ValueError(f"{field} takes {kind.__name__}, got {text!r}") from None
    return out


def protocol_of(settings: Mapping[str, Any]) -> Protocol:
    """The protocol that a run's ``settings.json`` (or a record) names: its ``protocol`` entry, or, for one
    made before protocols had a name, the paper's with its ``perturbation``."""
    given = settings.get("protocol")
    if isinstance(given, Mapping):
        name = given.get("name", "custom")
        return Protocol(name=name, **{f: given[f] for f in SETTINGS if f in given})
    perturbation = settings.get("perturbation")
    return PAPER if perturbation is None else PAPER.with_settings(perturbation=perturbation)
