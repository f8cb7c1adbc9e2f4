"""A task's scene as a self-contained MJCF folder: ``scene.xml`` and its meshes, in the state the env's
``reset`` puts it (the fixed component at its hidden offset, the held one in the gripper, the welds that
hold them), for MuJoCo's own tools: ``python -m mujoco.viewer --mjcf=OUT/scene.xml``.

The file is MuJoCo's XML writer's: numbers to 6 significant digits (a tenth of a micrometre on these
parts), so the exported scene is for looking at and experimenting with; the benchmark compiles its
models in memory at full precision.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import mujoco
import numpy as np

from .env import AssemblyEnv
from .model import build_spec

#: The keyframe that holds the reset state (the viewer's "Load key").
KEYFRAME = "reset"


def export_scene(env: AssemblyEnv, out: Path) -> Path:
    """Write ``env``'s scene, in its current state, to ``out/scene.xml`` with its meshes in
    ``out/meshes/``; returns the path of ``scene.xml``.

    What the env sets at reset on the compiled model (the static fixed component's pose, gravity
    compensation, contact bits, weld anchors and which welds are on, the contact-point option) is written
    into the scene, and the joint positions are folded into the bodies' poses so that the scene opens in
    the env's state; the keyframe :data:`KEYFRAME` holds that state with the gripper's servo targets.

    Raises:
        ValueError: a joint that cannot be folded (not free, nor a slide or hinge at its body's origin), or
            an arm's scene (``robot="panda"``: its attached model keeps the mesh folder of the package it
            comes from, which the copied scene cannot follow yet).
    """
    if env.robot != "floating":
        raise ValueError(
            f"export writes the floating gripper's scenes only (this env's robot is {env.robot!r}); "
            "export the scene without robot=, or render the arm's with render_mode"
        )
    model, data = env.model, env.data
    spec, _, _ = build_spec(env.task, env.gripper, env.config.timestep, *env._scene)
    out = Path(out)
    meshes = out / "meshes"
    meshes.mkdir(parents=True, exist_ok=True)
    for mesh in spec.meshes:
        if mesh.file:
            source = Path(mesh.file)
            relative = f"meshes/{re.sub(r'[^A-Za-z0-9_.-]', '_', mesh.name)}{source.suffix}"
            shutil.copyfile(source, out / relative)
            mesh.file = relative
    spec.meshdir = ""
    spec.modelfiledir = str(out.resolve()) + "/"
    for body in spec.bodies:
        if body.explicitinertial and np.isnan(body.ipos[0]):
            body.ipos = np.zeros(3)  # undefined reads as the origin; the XML writer would drop the inertial
    for i in range(1, model.nbody):
        body = spec.body(model.body(i).name)
        body.pos, body.quat, body.gravcomp = model.body_pos[i], model.body_quat[i], model.body_gravcomp[i]
    for i in range(model.ngeom):
        name = model.geom(i).name
        if name:
            geom = spec.geom(name)
            geom.contype, geom.conaffinity = int(model.geom_contype[i]), int(model.geom_conaffinity[i])
    for i in range(model.neq):
        eq = spec.equality(model.equality(i).name)
        eq.data, eq.active = model.eq_data[i], bool(data.eq_active[i])
    spec.option.disableflags = model.opt.disableflags
    qpos, ctrl = _fold_joints_into_bodies(spec, model, data)
    spec.add_key(name=KEYFRAME, qpos=qpos, ctrl=ctrl)
    path = out / "scene.xml"
    path.write_text(spec.to_xml())
    return path


def _fold_joints_into_bodies(
    spec: mujoco.MjSpec, model: mujoco.MjModel, data: mujoco.MjData
) -> tuple[np.ndarray, np.ndarray]:
    """Make the current state the scene's rest state: each body's pose takes in its joints' positions
    (free joints: the body's pose; hinges and slides: a turn or shift of its frame, their ranges shifted
    alike), so the scene opens as the env left it. Returns the new rest state (qpos0: the free joints'
    poses, the others at their reference) and the controls in the new joint coordinates (a position
    servo's target less its joint's folded position)."""
    shift = np.zeros(model.njnt)
    qpos = data.qpos.copy()
    for j in range(model.njnt):
        body = spec.body(model.body(model.jnt_bodyid[j]).name)
        joint = spec.joint(model.joint(j).name)
        a = model.jnt_qposadr[j]
        kind = model.jnt_type[j]
        if kind == mujoco.mjtJoint.mjJNT_FREE:
            body.pos, body.quat = data.qpos[a : a + 3], data.qpos[a + 3 : a + 7]
            continue
        hinge = kind == mujoco.mjtJoint.mjJNT_HINGE
        if not (hinge or kind == mujoco.mjtJoint.mjJNT_SLIDE) or (hinge and np.any(model.jnt_pos[j])):
            raise ValueError(
                f"cannot fold joint {model.joint(j).name!r}: only free joints, slides, and hinges at "
                "their body's origin"
            )
        q = float(data.qpos[a] - model.qpos0[a])
        axis = model.jnt_axis[j]
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, np.asarray(body.quat, dtype=float))
        if not hinge:
            body.pos = np.asarray(body.pos) + rot.reshape(3, 3) @ axis * q
        else:
            turn, new = np.zeros(4), np.zeros(4)
            mujoco.mju_axisAngle2Quat(turn, axis, q)
            mujoco.mju_mulQuat(new, np.asarray(body.quat, dtype=float), turn)
            body.quat = new
        if model.jnt_limited[j]:
            joint.range = model.jnt_range[j] - q
        shift[j], qpos[a] = q, model.qpos0[a]
    ctrl = data.ctrl.copy()
    for u in range(model.nu):
        if model.actuator_trntype[u] == mujoco.mjtTrn.mjTRN_JOINT:
            ctrl[u] -= shift[model.actuator_trnid[u, 0]]
    return qpos, ctrl
