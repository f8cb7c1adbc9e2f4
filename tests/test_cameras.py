"""Image observations (obs_mode): the spaces, what the cameras see, and that images change nothing else."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import connector_envs  # noqa: F401  (registers the ids)
from connector_envs.cameras import DEPTH_FAR, OBS_MODES
from connector_envs.env import AssemblyEnv

DOWN = np.array([0, 0, -0.6, 0, 0, 0], dtype=np.float32)


def test_every_mode_has_the_space_it_says_and_its_observations_are_in_it():
    for mode in OBS_MODES:
        env = AssemblyEnv("lego_figure", operation=0, obs_mode=mode, image_width=48, image_height=32)
        obs, _ = env.reset(seed=0)
        space = env.observation_space
        assert space.contains(obs), mode
        obs, *_ = env.step(DOWN)
        assert space.contains(obs), mode
        if mode == "state":
            assert isinstance(space, gym.spaces.Box) and space.shape == (23,)
            continue
        keys = {f"{c}_{kind}" for c in ("wrist", "scene") for kind in ("rgb", "depth")}
        keys = {k for k in keys if "rgbd" in mode or k.endswith("_rgb")}
        assert set(space.spaces) == keys | ({"state"} if mode.startswith("state") else set()), mode
        assert obs["wrist_rgb"].shape == (32, 48, 3) and obs["wrist_rgb"].dtype == np.uint8
        assert obs["wrist_rgb"].std() > 5, "a blank image"  # something is in view
        env.close()


def test_images_change_neither_the_state_nor_the_physics():
    """The same seed and actions: the state vector and the true errors are identical with and without
    images (cameras are in every model; rendering reads the state and writes none of it)."""
    runs = []
    for mode in ("state", "state+rgbd"):
        env = AssemblyEnv("chair", operation=0, obs_mode=mode)
        obs, _ = env.reset(seed=3)
        states, errors = [obs if mode == "state" else obs["state"]], []
        for _ in range(15):
            obs, _, _, _, info = env.step(DOWN)
            states.append(obs if mode == "state" else obs["state"])
            errors.append(info["held_attachment_error"])
        runs.append((np.array(states), np.array(errors)))
        env.close()
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    assert np.ptp(runs[0][1][:, 2]) > 1e-3  # positive control: the part did move in these steps


def test_the_cameras_are_aimed_by_the_believed_target_not_the_hidden_offset():
    """Two seeds, two hidden offsets of one operation: the cameras stand exactly where they stood (their
    aim reads nothing hidden), and the scene image differs because the part really is elsewhere."""
    env = AssemblyEnv("plane", operation=0, obs_mode="rgb", cameras=["scene"], perturbation=0.003)
    aims, images, offsets = [], [], []
    for seed in (0, 1):
        obs, info = env.reset(seed=seed)
        aims.append(np.concatenate([env.data.cam_xpos.ravel(), env.data.cam_xmat.ravel()]))
        images.append(obs["scene_rgb"].astype(int))
        offsets.append(info["hidden_offset"])
    assert np.linalg.norm(offsets[0] - offsets[1]) > 1e-3
    np.testing.assert_array_equal(aims[0], aims[1])
    assert np.abs(images[0] - images[1]).sum() > 0  # positive control: the image does show the offset


def test_the_wrist_camera_rides_the_gripper_and_the_scene_camera_stays():
    env = AssemblyEnv("lego_figure", operation=0, obs_mode="rgb")
    env.reset(seed=0)
    wrist, scene = env.model.camera("gripper/wrist").id, env.model.camera("scene").id
    before = env.data.cam_xpos.copy()
    flange = env.gripper.flange_pose(env.data).t.copy()
    for _ in range(5):
        env.step(np.array([1, 0, 0, 0, 0, 0], dtype=np.float32))  # sideways, in the air
    moved = env.gripper.flange_pose(env.data).t - flange
    assert moved[0] > 0.005
    np.testing.assert_allclose(env.data.cam_xpos[wrist] - before[wrist], moved, atol=1e-4)
    np.testing.assert_array_equal(env.data.cam_xpos[scene], before[scene])


def test_depth_is_metres_from_the_camera():
    """The scene camera looks at a point a known distance away, and the table lies behind it: the centre
    pixel's depth is farther than that point and nearer than the far plane; the sky reads DEPTH_FAR."""
    env = AssemblyEnv("plane", operation=0, obs_mode="rgbd", cameras=["scene"], image_width=65)
    obs, _ = env.reset(seed=0)
    scene = env.model.camera("scene").id
    eye = env.data.cam_xpos[scene]
    axis = -env.data.cam_xmat[scene].reshape(3, 3)[:, 2]
    depth = obs["scene_depth"][..., 0]
    centre = float(depth[depth.shape[0] // 2, depth.shape[1] // 2])
    # where the optical axis meets the first surface below the target: at least the look point, at most
    # where it meets the table plane (z = 0)
    to_table = float(-eye[2] / axis[2])
    assert 0.05 < centre <= to_table + 1e-3
    assert depth.max() == pytest.approx(DEPTH_FAR)  # the sky above the horizon
    assert 0.0 < depth.min()


def test_bad_image_arguments_name_the_valid_values():
    with pytest.raises(ValueError, match="state, rgb, rgbd"):
        AssemblyEnv("plane", operation=0, obs_mode="pixels")
    with pytest.raises(ValueError, match="wrist, scene"):
        AssemblyEnv("plane", operation=0, obs_mode="rgb", cameras=["top"])
    with pytest.raises(ValueError, match="wrist, scene"):
        AssemblyEnv("plane", operation=0, obs_mode="rgb", cameras=[])
    with pytest.raises(ValueError, match="wrist, scene"):
        AssemblyEnv("plane", operation=0, obs_mode="rgb", cameras=None)
    with pytest.raises(ValueError, match="image_width"):
        AssemblyEnv("plane", operation=0, obs_mode="rgb", image_width=0)
    one = AssemblyEnv("plane", operation=0, obs_mode="rgb", cameras="wrist")  # one name, not its letters
    assert list(one.observation_space.spaces) == ["wrist_rgb"]


def test_image_modes_pass_the_checker_and_vectorise():
    env = gym.make("Connector/LegoFigure-v0", operation=0, obs_mode="state+rgbd", image_width=32)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()
    vec = gym.make_vec(
        "Connector/LegoFigure-v0",
        num_envs=2,
        vectorization_mode="sync",
        operation=0,
        obs_mode="rgb",
        cameras=["wrist"],
    )
    obs, _ = vec.reset(seed=0)
    assert obs["wrist_rgb"].shape == (2, 64, 64, 3)
    obs, *_ = vec.step(np.stack([DOWN, DOWN]))
    assert obs["wrist_rgb"].shape == (2, 64, 64, 3)
    vec.close()


def test_a_faulted_step_observes_blank_images():
    env = AssemblyEnv("plane", operation=0, obs_mode="state+rgb")
    env.reset(seed=0)
    obs, *_ = env.step(np.zeros(6))
    assert obs["wrist_rgb"].any()  # positive control: an ordinary step sees something
    env.data.qvel[env.index.dadr["spinner"]] = np.nan
    obs, _, _, truncated, info = env.step(np.zeros(6))
    assert truncated and info["sim_unstable"]
    assert env.observation_space.contains(obs)
    assert not obs["wrist_rgb"].any() and not obs["state"].any()
    assert list(obs) == list(env.observation_space.spaces)  # a faulted step's keys in the space's order
    obs, _ = env.reset(seed=1)
    assert list(obs) == list(env.observation_space.spaces)  # and an ordinary one's


def test_an_image_policy_is_not_a_leaderboard_strategy(tmp_path):
    """A policy trained on obs_mode images is refused by name (the leaderboard's strategies see the state
    vector); positive control: the same kind of file trained on the state loads."""
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    from connector_envs.strategies.learned import TrainedPolicy
    from connector_envs.strategies.policy_files import UnsafePolicyFile

    kwargs = {"operation": 1, "image_width": 36, "image_height": 36, "cameras": ["wrist"]}
    for mode, policy in (("state+rgb", "MultiInputPolicy"), ("state", "MlpPolicy")):
        (tmp_path / mode).mkdir()
        env = gym.make("Connector/Plane-v0", obs_mode=mode, **kwargs)
        PPO(policy, env, n_steps=64, batch_size=32, seed=0).save(tmp_path / mode / "model.zip")
        env.close()
    with pytest.raises(UnsafePolicyFile, match="obs_mode='state'"):
        TrainedPolicy(tmp_path / "state+rgb" / "model.zip")
    TrainedPolicy(tmp_path / "state" / "model.zip")


def test_record_video_writes_the_whole_episode(tmp_path):
    """Gymnasium's RecordVideo (the video extra) records an episode to MP4, a frame for the reset and one
    per step."""
    pytest.importorskip("moviepy")
    import imageio.v3 as iio

    env = AssemblyEnv("lego_figure", operation=0, render_mode="rgb_array", width=128, height=96)
    folder = tmp_path / "videos"
    env = gym.wrappers.RecordVideo(env, str(folder), episode_trigger=lambda k: True, disable_logger=True)
    env.reset(seed=0)
    steps, done = 0, False
    while not done and steps < 12:
        *_, terminated, truncated, _ = env.step(DOWN)
        steps, done = steps + 1, terminated or truncated
    env.close()
    (video,) = folder.glob("*.mp4")
    frames = iio.imread(video)
    assert frames.shape[0] == steps + 1 and frames.shape[1:3] == (96, 128)
    assert frames.std() > 5  # a scene, not a blank frame
