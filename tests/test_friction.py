"""The parts' sliding friction is a protocol setting: a fixed value or drawn per episode within a range,
and it means what it says (a part slid across another's face takes a sideways force of friction times
the normal force)."""

from __future__ import annotations

import numpy as np
import pytest

from connector_envs.config import SLIDING_FRICTION
from connector_envs.contract import OBS
from connector_envs.env import AssemblyEnv


def _sliding_ratio(friction: float) -> float:
    """Sideways over normal force at the wrist while the held dowel is pressed on the chair part's face,
    off its hole, and slid along it (the median of 20 steps of steady sliding)."""
    env = AssemblyEnv(
        "chair", operation=0, perturbation=0.0, sensor_noise=0.0, friction_min=friction, friction_max=friction
    )
    env.reset(seed=0)
    for _ in range(8):  # 5 mm sideways, off the hole
        env.step(np.array([0.0, 0.6, 0.0, 0.0, 0.0, 0.0]))
    ratios = []
    for t in range(60):  # pressed down (15 N), then slid along x while pressed
        obs, *_ = env.step(np.array([0.3 if t >= 30 else 0.0, 0.0, -0.5, 0.0, 0.0, 0.0]))
        if t >= 40:
            force = obs[OBS.force]
            assert abs(force[2]) > 10.0, "not pressed on the face"
            ratios.append(abs(force[0]) / abs(force[2]))
    return float(np.median(ratios))


@pytest.mark.parametrize("friction", [0.2, 0.8])
def test_a_part_slides_on_a_face_at_the_protocols_friction(friction):
    # Coulomb's law at the wrist: each is within 0.05 of its coefficient, so the two differ by ~0.6 (the
    # positive control that the setting reaches the contacts at all)
    assert _sliding_ratio(friction) == pytest.approx(friction, abs=0.05)


def _frictions(env: AssemblyEnv) -> dict[str, float]:
    return {
        name: float(env.model.geom_friction[ids[0], 0]) for name, ids in env.index.geoms.items() if len(ids)
    }


def test_friction_is_drawn_per_episode_per_body_within_its_range():
    env = AssemblyEnv("chair", operation=16, friction_min=0.25, friction_max=0.5)
    env.reset(seed=1)
    drawn = _frictions(env)
    assert len(set(drawn.values())) == len(drawn) > 1  # each body its own
    assert all(0.25 <= v <= 0.5 for v in drawn.values())
    env.reset(seed=2)
    assert _frictions(env) != drawn  # per episode
    _, again = env.reset(seed=1)
    assert _frictions(env) == drawn  # seeded
    # from a stream of its own: the hidden offset and the noise are those of the same seed without it
    plain = AssemblyEnv("chair", operation=16)
    _, info_plain = plain.reset(seed=1)
    np.testing.assert_array_equal(info_plain["hidden_offset"], again["hidden_offset"])
    assert set(_frictions(plain).values()) == {SLIDING_FRICTION}  # the default touches nothing


def test_friction_settings_are_checked():
    with pytest.raises(ValueError, match="friction_min must be <= friction_max"):
        AssemblyEnv("chair", operation=0, friction_min=0.6, friction_max=0.4)
    with pytest.raises(ValueError, match="friction_max must be a finite number"):
        AssemblyEnv("chair", operation=0, friction_max=float("nan"))
