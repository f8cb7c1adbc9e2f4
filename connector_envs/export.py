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

    An arm's scene (``robot="panda"``) comes with the arm's meshes, and its task-space controller as the
    env left it at the last control step (the tendons' Jacobian rows, the damping, the setpoints): it holds
    the arm where it stands; moving it needs the env, which refreshes them every control step.

    Raises:
        ValueError: a joint that cannot be folded (not free, nor a slide or hinge at its body's origin).
    """
    model, data = env.model, env.data
    spec, _, _ = build_spec(env.task, env.gripper, env.config.timestep, *env._scene)
    out = Path(out)
    meshes = out / "meshes"
    meshes.mkdir(parents=True, exist_ok=True)
    # each mesh copied into out/meshes and named by its absolute path there while the spec compiles (an
    # attached arm's meshes resolve against their own spec's folder, not the scene's); the XML then names
    # them relative to scene.xml
    folder = str(out.resolve()) + "/"
    for mesh in spec.meshes:
        if mesh.file:
            source = Path(mesh.file)
            relative = f"meshes/{re.sub(r'[^A-Za-z0-9_.-]', '_', mesh.name)}{source.suffix}"
            shutil.copyfile(source, out / relative)
            mesh.file = folder + relative
    spec.meshdir = ""
    for body in spec.bodies:
        if body.explicitinertial and np.isnan(body.ipos[0]):
            body.ipos = np.zeros(3)  # undefined reads as the origin; the XML writer would drop the inertial
    for i in range(1, model.nbody):
        body = spec.body(model.body(i).name)
        body.pos, body.quat, body.gravcomp = model.body_pos[i], model.body_quat[i], model.body_gravcomp[i]
        body.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT  # the quat, not a source's euler (the arm's)
    for i in range(model.ngeom):
        name = model.geom(i).name
        if name:
            geom = spec.geom(name)
            geom.contype, geom.conaffinity = int(model.geom_contype[i]), int(model.geom_conaffinity[i])
    for i in range(model.neq):
        eq = spec.equality(model.equality(i).name)
        eq.data, eq.active = model.eq_data[i], bool(data.eq_active[i])
    for t in range(model.ntendon):  # an arm's task-space rows, as the last control step set them
        _set_fixed_tendon(spec, model, t)
    for u in range(model.nu):  # gains and damping as the env set them (the arm's change per control step)
        act = spec.actuator(model.actuator(u).name)
        act.gainprm, act.biasprm = model.actuator_gainprm[u], model.actuator_biasprm[u]
    spec.option.disableflags = model.opt.disableflags
    qpos, ctrl = _fold_joints_into_bodies(spec, model, data)
    spec.add_key(name=KEYFRAME, qpos=qpos, ctrl=ctrl)
    path = out / "scene.xml"
    path.write_text(spec.to_xml().replace(f'file="{folder}', 'file="'))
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
        elif model.actuator_trntype[u] == mujoco.mjtTrn.mjTRN_TENDON:  # a fixed tendon: sum of coef * joint
            wraps = _wraps(model, model.actuator_trnid[u, 0])
            ctrl[u] -= sum(model.wrap_prm[w] * shift[model.wrap_objid[w]] for w in wraps)
    return qpos, ctrl


def _set_fixed_tendon(spec: mujoco.MjSpec, model: mujoco.MjModel, t: int) -> None:
    """Give the spec's fixed tendon ``t`` the joint coefficients the compiled model has now (a wrap's
    coefficient cannot be changed in a spec: the tendon is made again under its name, which its actuator
    names)."""
    name = model.tendon(t).name
    spec.delete(spec.tendon(name))
    tendon = spec.add_tendon(name=name)
    for w in _wraps(model, t):
        if model.wrap_type[w] != mujoco.mjtWrap.mjWRAP_JOINT:
            raise ValueError(f"tendon {name!r} is not a fixed tendon: it cannot be exported as it stands")
        tendon.wrap_joint(model.joint(model.wrap_objid[w]).name, float(model.wrap_prm[w]))


def _wraps(model: mujoco.MjModel, t: int) -> range:
    """Tendon ``t``'s wrap entries (indices into the model's ``wrap_*`` arrays)."""
    return range(model.tendon_adr[t], model.tendon_adr[t] + model.tendon_num[t])
