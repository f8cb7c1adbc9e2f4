"""Image observations (``obs_mode``): a wrist camera on the gripper and a scene camera framed by the task.

Both cameras are in every model (:func:`add_scene_camera`, and the gripper's ``wrist`` camera), so
``render_mode`` can use them too (``camera_name="scene"``). Each operation aims them again
(:meth:`ObservationCameras.aim`): the wrist camera from beside the gripper at the held attachment and the
hole below it, the scene camera from the front at the operation's *believed* target, at a distance that
grows with the task's size. Nothing here reads the hidden offset: an image shows the hole where it really
is, as a real camera would, which is why an image observation is a different benchmark from the state one
(the leaderboard's strategies and policy files see the state vector only).

An image is the current frame (the state vector's ``latency`` delays the wrench and proprioception only);
depth is metres from the camera, clipped to :data:`DEPTH_FAR`.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from gymnasium import spaces

#: ``obs_mode`` values: the state vector (a Box, the default and the leaderboard's), images of the cameras
#: (a Dict of ``"<camera>_rgb"`` / ``"<camera>_depth"``), or both (a Dict with ``"state"`` too).
OBS_MODES = ("state", "rgb", "rgbd", "state+rgb", "state+rgbd")
#: The observation cameras, by the names ``cameras=`` takes.
CAMERAS = ("wrist", "scene")
#: The scene camera's name in the model (the wrist camera is the gripper's ``<prefix>/wrist``).
SCENE_CAMERA = "scene"
#: Depth beyond this (m) reads as this: the far background, not a measurement.
DEPTH_FAR = 5.0
#: The cameras' near plane (m): nearer than this is not drawn.
NEAR_PLANE = 0.002
#: Largest image side (pixels): beyond it a per-step render is not an observation anyone trains on.
MAX_IMAGE_SIDE = 1024


@dataclass(frozen=True)
class ImageSettings:
    """What ``obs_mode`` observes: which cameras, at what size (checked once).

    Raises:
        ValueError: on an unknown mode or camera, or a size out of 1..:data:`MAX_IMAGE_SIDE`; the message
            lists the valid values.
    """

    obs_mode: str = "state"
    cameras: tuple[str, ...] = CAMERAS
    width: int = 64
    height: int = 64

    def __post_init__(self) -> None:
        if self.obs_mode not in OBS_MODES:
            raise ValueError(f"obs_mode must be one of {', '.join(OBS_MODES)}; got {self.obs_mode!r}")
        try:
            cams = (self.cameras,) if isinstance(self.cameras, str) else tuple(self.cameras)
        except TypeError:
            cams = ()  # not a name nor a sequence of them: refused below
        unknown = [c for c in cams if c not in CAMERAS]
        if unknown or not cams or len(set(cams)) != len(cams):
            raise ValueError(
                f"cameras must be distinct names of {', '.join(CAMERAS)} (at least one); got {self.cameras!r}"
            )
        object.__setattr__(self, "cameras", cams)
        for name in ("width", "height"):
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, numbers.Integral)
                or not 0 < value <= MAX_IMAGE_SIDE
            ):
                raise ValueError(
                    f"image_{name} must be a whole number of pixels in 1..{MAX_IMAGE_SIDE}, got {value!r}"
                )
            object.__setattr__(self, name, int(value))

    @property
    def images(self) -> bool:
        return self.obs_mode != "state"

    @property
    def with_state(self) -> bool:
        return self.obs_mode.startswith("state")

    @property
    def depth(self) -> bool:
        return self.obs_mode.endswith("rgbd")

    def space(self, state: spaces.Box) -> spaces.Space:
        """The observation space: ``state`` itself, or a Dict of it (if kept) and the images."""
        if not self.images:
            return state
        shape = (self.height, self.width)
        entries: dict[str, spaces.Space] = {"state": state} if self.with_state else {}
        for cam in self.cameras:
            entries[f"{cam}_rgb"] = spaces.Box(0, 255, (*shape, 3), dtype=np.uint8)
            if self.depth:
                entries[f"{cam}_depth"] = spaces.Box(0.0, DEPTH_FAR, (*shape, 1), dtype=np.float32)
        return spaces.Dict(entries)


def add_scene_camera(spec: mujoco.MjSpec) -> None:
    """The world's scene camera (aimed per operation by :meth:`ObservationCameras.aim`)."""
    spec.worldbody.add_camera(name=SCENE_CAMERA, pos=[0.0, -1.0, 0.5], fovy=45.0)


def look_at(eye: np.ndarray, target: np.ndarray, up: Sequence[float] = (0.0, 0.0, 1.0)) -> np.ndarray:
    """The quaternion (w, x, y, z) of a MuJoCo camera at ``eye`` looking at ``target`` (it looks along its
    -z with y up), ``up`` kept upright in the image."""
    forward = np.asarray(target, float) - np.asarray(eye, float)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, up)
    if np.linalg.norm(right) < 1e-9:  # looking straight along up: any right will do
        right = np.cross(forward, (1.0, 0.0, 0.0))
    right /= np.linalg.norm(right)
    image_up = np.cross(right, forward)
    R = np.column_stack([right, image_up, -forward])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, R.flatten())
    return quat


class ObservationCameras:
    """Renders the cameras of :class:`ImageSettings` into an observation dict (one renderer, made on first
    use). ``wrist`` is the id of the gripper's camera, ``extent`` the task's size (m)."""

    def __init__(
        self, model: mujoco.MjModel, settings: ImageSettings, wrist: int, extent: float, near: bool = True
    ):
        self.model, self.settings = model, settings
        self.ids = {"wrist": wrist, "scene": model.camera(SCENE_CAMERA).id}
        self.extent = extent
        # MuJoCo's near plane is a fraction of the model's extent, which the parking lot makes metres: the
        # wrist camera, centimetres from the part, would see through it. 2 mm from the lens instead (only
        # where these cameras draw: ``near``; a far view keeps the depth precision of the default).
        if near:
            model.vis.map.znear = min(model.vis.map.znear, NEAR_PLANE / max(model.stat.extent, 1e-6))
        self._renderer: mujoco.Renderer | None = None

    def aim(
        self,
        flange_position: np.ndarray,
        believed_target: np.ndarray,
        diameter: float,
        held_points: np.ndarray,
        tip: np.ndarray | None = None,
    ) -> None:
        """Aim both cameras at an operation that starts with the flange (the held attachment, world-aligned)
        at ``flange_position`` above ``believed_target``; ``diameter``: the held attachment's (m, 0 unknown);
        ``held_points``: points bounding the held component, in the flange's frame; ``tip``: where that
        frame's origin (the held attachment) lies in the wrist camera's body (an arm's spindle), default 0.

        The wrist camera rides on the flange beside the held attachment, on the side where the held
        component reaches out least (a board held by its edge would hide everything from the other side),
        looking at the point between the attachment and the hole; the scene camera stands in front of the
        believed target at a distance that grows with the task."""
        m, gap = self.model, float(flange_position[2] - believed_target[2])
        reach = float(np.clip(6.0 * max(diameter, 0.004), 0.03, 0.12))
        near_tip = held_points[(held_points[:, 2] > -0.01) & (held_points[:, 2] < reach)]
        sides = [np.array(v, float) for v in ((0, -1, 0), (1, 0, 0), (-1, 0, 0), (0, 1, 0))]
        out = [float((near_tip @ u).max()) if len(near_tip) else 0.0 for u in sides]
        side = int(np.argmin(out))
        distance = max(reach, out[side] + 0.5 * reach)
        eye = sides[side] * distance + np.array([0.0, 0.0, 0.5 * reach])
        look = np.array([0.0, 0.0, -0.5 * gap])
        wrist = self.ids["wrist"]
        origin = np.zeros(3) if tip is None else np.asarray(tip, float)
        m.cam_pos[wrist], m.cam_quat[wrist] = eye + origin, look_at(eye, look)
        distance = float(np.clip(0.9 * self.extent, 0.08, 0.25))
        look = believed_target + np.array([0.0, 0.0, 0.5 * gap])
        direction = np.array([0.5, -1.0, 0.55])
        eye = look + distance * direction / np.linalg.norm(direction)
        scene = self.ids["scene"]
        m.cam_pos[scene], m.cam_quat[scene] = eye, look_at(eye, look)

    def observe(self, data: mujoco.MjData) -> dict[str, np.ndarray]:
        """The images of every camera now (``"<camera>_rgb"``, and ``"<camera>_depth"`` for rgbd)."""
        s = self.settings
        if self._renderer is None:
            vis = self.model.vis.global_
            vis.offwidth, vis.offheight = max(vis.offwidth, s.width), max(vis.offheight, s.height)
            try:
                self._renderer = mujoco.Renderer(self.model, s.height, s.width)
            except Exception as exc:  # no OpenGL backend: say which setting picks one
                raise RuntimeError(
                    f"obs_mode={s.obs_mode!r} renders images and MuJoCo could not make an OpenGL context "
                    f"({exc}); on a machine without a display set MUJOCO_GL=egl (or osmesa) before "
                    "importing mujoco"
                ) from exc
        r, out = self._renderer, {}
        for cam in s.cameras:
            r.update_scene(data, camera=self.ids[cam])
            out[f"{cam}_rgb"] = r.render().copy()
            if s.depth:
                r.enable_depth_rendering()
                depth = r.render()
                r.disable_depth_rendering()
                out[f"{cam}_depth"] = np.clip(depth, 0.0, DEPTH_FAR).astype(np.float32)[..., None]
        return out

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
