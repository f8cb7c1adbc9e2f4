"""The simulation model of a task: every part and connector a free body, every weld the task may ever need
declared inactive, a helical slot per screw, a table, lights, a tracking camera and the gripper.

Ids are looked up once into a :class:`SceneIndex`; nothing else in the package looks a name up at run time.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import mujoco
import numpy as np

from .cameras import add_scene_camera
from .geometry import Pose, chamfer, feature_frame, quat
from .gripper import FloatingGripper
from .spec import COLLISION_GROUP, add_connector, add_environment, add_part, new_spec
from .task import Task

#: Weld softness: time constant in timesteps (2, the least MuJoCo's safety clamp allows: at 0.005 s a weld
#: between a 1.8 kg panel and the gripper chattered by 10-20 mrad) and damping ratio; solimp near-hard.
WELD_TIMECONST_STEPS = 2.0
WELD_DAMPRATIO = 1.0
WELD_SOLIMP = (0.999, 0.9999, 0.0001, 0.5, 2.0)  # near-hard whatever the masses (a 4 g screw pushed at 15 N)
#: Screw slot: tiny gravity-compensated body whose hinge and slide are coupled by the pitch.
SLOT_MASS = 1e-3
SLOT_ARMATURE = 1e-4
#: Thread friction (N m) on the slot hinge: pushing alone cannot back-drive the thread.
THREAD_FRICTION = 0.02
TABLE_HALF = (0.6, 0.6, 0.02)
#: The table's top (world z, m): the parts stand on it, the arm's base never stands below it.
TABLE_TOP = 0.0
#: Contact classes (contype, conaffinity) while an operation runs: fixed bodies collide only with held ones,
#: held ones (and the arm's links) with fixed ones and the table; parked bodies with nothing.
FIXED_BITS, HELD_BITS, PARKED_BITS, TABLE_BITS = (1, 2), (2, 1), (0, 0), (0, 2)
#: A wood screw's root (core) diameter as a fraction of its nominal (thread) diameter: US wood-screw tables
#: give 0.77-0.83 (#6 0.106/0.138 in, #8 0.131/0.164, #10 0.158/0.190); a pilot hole in hardwood is drilled
#: to the root diameter, so that the thread, not the core, cuts the wood.
THREAD_ROOT = 0.78
#: The thread's lip: how far into the pilot hole, from its mouth, the hole is the root diameter for the screw.
LIP_DEPTH = 1.5e-3
#: Convex pieces of a lip (as many as the sides of the polygon a round hole's collision geometry has).
LIP_PIECES = 16
#: Contact bit of the lips: only a screw being fastened carries it (see :func:`add_thread_lip`).
LIP_BIT = 4
#: Collision group of the lips (not the parts' COLLISION_GROUP: the env's per-operation contact bits leave them alone).
LIP_GROUP = 4
#: Where bodies wait while they take no part in the current operation.
PARKING = np.array([3.0, 3.0, 0.5])


@dataclass
class Slot:
    """Ids of one screw's helical slot."""

    body: int
    hinge_qadr: int
    hinge_dadr: int
    slide_qadr: int
    slide_dadr: int
    weld: int
    coupling: float  # rad per m (2 pi / pitch)
    shank: int  # the screw's shank geom
    lip: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))  # its pilot hole's lip geoms


@dataclass
class SceneIndex:
    """Every id the environment needs, looked up once after compiling."""

    bodies: dict[str, int]
    qadr: dict[str, int]  # free joint qpos address per body (static bodies have none)
    dadr: dict[str, int]  # free joint dof address per body
    geoms: dict[str, np.ndarray]  # collision geoms per body
    sites: dict[str, int]  # "<body>/<attachment>"
    pair_weld: dict[frozenset[str], int]  # connection weld per body pair
    fixture: dict[str, int]  # body <-> world weld per free body
    grasp: dict[str, int]  # flange <-> body weld per free body
    slots: dict[str, Slot]  # per screw instance
    table: int
    camera: int
    all_welds: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    static: frozenset[str] = frozenset()  # bodies without a joint (a single operation's fixed component)

    @property
    def free_bodies(self) -> tuple[str, ...]:
        """The parts and connectors with a free joint, in a fixed order."""
        return tuple(self.dadr)

    @cached_property
    def free_dofs(self) -> np.ndarray:
        """(n, 3) translational dof addresses of :attr:`free_bodies`."""
        return np.array([[a, a + 1, a + 2] for a in self.dadr.values()], dtype=int).reshape(-1, 3)


def _weld(spec: mujoco.MjSpec, name: str, body1: str, body2: str) -> None:
    """An inactive weld; :func:`~connector_envs.welds.set_weld` writes its pose and anchor."""
    eq = spec.add_equality(
        name=name, type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY, name1=body1, name2=body2
    )
    eq.active = False
    data = np.zeros(mujoco.mjNEQDATA)
    data[6] = 1.0  # identity quaternion
    data[10] = 1.0  # torquescale
    eq.data = data
    eq.solref = _weld_solref(spec)
    eq.solimp = WELD_SOLIMP


def _weld_solref(spec: mujoco.MjSpec) -> tuple[float, float]:
    return (WELD_TIMECONST_STEPS * spec.option.timestep, WELD_DAMPRATIO)


def connection_pairs(task: Task) -> list[tuple[str, str]]:
    """Body pairs a connection can weld: the two parts, and for dowels and screws the connector to each
    part. Parts joined by a connector are also welded to each other directly: a chain of welds through a
    1.5 g dowel would be as soft as the dowel is light."""
    pairs: list[tuple[str, str]] = []
    for edge in task.graph.connections:
        for inst in edge.instances:
            a, b = inst.attachment_1.part, inst.attachment_2.part
            # body2 is what the weld holds (its anchor): the connector on each part
            new = [(a, b)] if inst.type == "mortise_tenon" else [(a, b), (a, inst.id), (b, inst.id)]
            pairs += [p for p in new if frozenset(p) not in {frozenset(q) for q in pairs}]
    return pairs


def set_multiple_contact_points(option: Any, on: bool) -> None:
    """MuJoCo's multiccd in a model's or a spec's ``option``: up to 4 contact points per pair of convex
    pieces (on) or one (off).

    Off for insertions: every body in a scene is welded (fixture, connection) or held by the gripper, so
    no contact has to keep a body from rocking, and a face-to-face seat is still carried by one point per
    pair of the many pieces its faces are made of (the chair backrest: ~120 points instead of ~460, 2.4x
    faster through that operation). On for fastenings: a screw's head and shank bear on rings and lines of
    contact, and with one point per pair a fastened shoe-shelf screw turned 13 mrad under 1 N m instead of
    2 (benchmarks/connection_hold.py); screwing gained nothing from it anyway.
    """
    flag = int(mujoco.mjtDisableBit.mjDSBL_MULTICCD)
    option.disableflags = option.disableflags & ~flag if on else option.disableflags | flag


def build_model(
    task: Task,
    gripper: FloatingGripper,
    timestep: float = 0.002,
    bodies: Collection[str] | None = None,
    static: Collection[str] = (),
    threads: Collection[str] = (),
) -> tuple[mujoco.MjModel, SceneIndex]:
    """Compile the task's simulation model (:func:`build_spec`) and index it."""
    spec, body_names, fixed = build_spec(task, gripper, timestep, bodies, static, threads)
    model = spec.compile()
    return model, _index(model, task, body_names, gripper, frozenset(fixed))


def build_spec(
    task: Task,
    gripper: FloatingGripper,
    timestep: float = 0.002,
    bodies: Collection[str] | None = None,
    static: Collection[str] = (),
    threads: Collection[str] = (),
) -> tuple[mujoco.MjSpec, list[str], set[str]]:
    """The task's simulation model as an uncompiled spec, with the names of its bodies and the static ones.

    ``bodies`` (part and connector instance ids) limits the scene to the bodies one operation involves
    (default: all). A single-operation episode needs only its fixed and held components: every other body
    would wait in the parking lot touching nothing, and still cost its dofs, weld rows and geoms in every
    substep (the chair's op 2 ran 1.4x slower with its 30 parked bodies than without them).

    ``static`` bodies get no joint (their pose is the model's ``body_pos`` / ``body_quat``), no fixture or
    grasp weld and no weld to another static body: a fixed component that never moves during its
    operation. On fixture welds the last chair operations (a screw into the assembled chair: 22 fixed
    bodies, 122 dofs, 318 weld rows) ran at a third of the speed of the first ones.

    ``threads``: the screws fastened in this scene (by an operation it runs), whose pilot holes get a thread
    lip (:func:`add_thread_lip`); a scene that fastens none is the same model with or without the lips' code.
    """
    connectors = [
        inst for e in task.graph.connections for inst in e.instances if inst.type != "mortise_tenon"
    ]
    everything = [*task.graph.part_by_id, *(i.id for i in connectors)]
    unknown = sorted(set(bodies or ()) - set(everything))
    if unknown:
        raise KeyError(f"unknown bodies {unknown}; valid: {', '.join(everything)}")
    keep = set(everything if bodies is None else bodies)
    fixed = set(static)
    if fixed - keep:
        raise KeyError(f"static bodies {sorted(fixed - keep)} are not in the scene")
    spec = new_spec(task.name, timestep)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST  # stiff servos and welds
    # Sparse constraint Jacobian whatever the dof count: MuJoCo's "auto" picks dense below 60 dofs, and a
    # single-operation scene (chair op 2: 4 bodies and the gripper, 31 dofs) ran 2.5x slower dense through
    # a face-to-face seat of hundreds of contacts.
    spec.option.jacobian = mujoco.mjtJacobian.mjJAC_SPARSE
    set_multiple_contact_points(spec.option, False)
    spec.visual.global_.offwidth, spec.visual.global_.offheight = 640, 480
    world = spec.worldbody
    add_environment(spec)
    collision = spec.find_default("collision")
    world.add_geom(
        default=collision,
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[0, 0, TABLE_TOP - TABLE_HALF[2]],
        size=list(TABLE_HALF),
        rgba=(0.55, 0.45, 0.35, 1.0),
        group=1,
    )
    extent = max(float(np.ptp(np.array([p.pose.t for p in task.parts.values()]), axis=0).max()), 0.05)
    world.add_camera(
        name="track",
        pos=[1.2 * extent + 0.1, -1.2 * extent - 0.1, 0.9 * extent + 0.1],
        mode=mujoco.mjtCamLight.mjCAMLIGHT_TARGETBODY,
        targetbody=gripper.flange_name,
    )
    add_scene_camera(spec)

    parked = {}
    for i, pid in enumerate(task.graph.part_by_id):
        if pid not in keep:
            continue
        pose = task.parts[pid].pose
        parked[pid] = add_part(
            spec,
            world,
            task.graph,
            task.parts[pid],
            pose.__class__(pose.R, PARKING + np.array([i, 0.0, 0.0])),
            free=pid not in fixed,
        )
    for j, inst in enumerate(connectors):
        if inst.id not in keep:
            continue
        add_connector(
            spec,
            world,
            task,
            inst.id,
            Pose(np.eye(3), PARKING + np.array([j * 0.05, 1.0, 0.0])),
            free=inst.id not in fixed,
        )
    gripper.build(spec)

    connectors = [i for i in connectors if i.id in keep]
    body_names = [*(p for p in task.graph.part_by_id if p in keep), *(i.id for i in connectors)]
    for a, b in connection_pairs(task):
        if a not in keep or b not in keep or {a, b} <= fixed:
            continue
        _weld(spec, f"weld/{a}/{b}", a, b)
    for name in body_names:
        if name not in fixed:
            _weld(spec, f"fixture/{name}", "world", name)
            _weld(spec, f"grasp/{name}", gripper.flange_name, name)

    # Helical slots: a child of the threaded part at the pilot hole's mouth, z out of the hole.
    # (a static screw is fastened already: it needs no slot)
    for inst in (
        i for i in connectors if i.type == "screw" and i.attachment_1.part in keep and i.id not in fixed
    ):
        a1 = task.graph.part_by_id[inst.attachment_1.part].attachment_by_id[inst.attachment_1.point]
        pitch = task.graph.connector_of(inst.id).pitch or 1.0
        slot = parked[inst.attachment_1.part].add_body(
            name=f"{inst.id}/slot", pos=list(a1.position), quat=quat(feature_frame(a1.normal))
        )
        slot.mass, slot.inertia, slot.explicitinertial, slot.gravcomp = SLOT_MASS, [1e-7] * 3, True, 1.0
        hinge = slot.add_joint(
            name=f"{inst.id}/slot_hinge",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0, 0, -1],
            armature=SLOT_ARMATURE,
            frictionloss=THREAD_FRICTION,
        )
        hinge.limited = True
        hinge.range = [-1e4, 0.0]  # the depth limit sits on the hinge: 0 = fully driven in
        slot.add_joint(
            name=f"{inst.id}/slot_slide",
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[0, 0, -1],
            armature=SLOT_ARMATURE,
        )
        coupling = spec.add_equality(
            name=f"{inst.id}/thread",
            type=mujoco.mjtEq.mjEQ_JOINT,
            name1=f"{inst.id}/slot_hinge",
            name2=f"{inst.id}/slot_slide",
        )
        data = np.zeros(mujoco.mjNEQDATA)
        data[1] = 2 * np.pi / pitch  # hinge = (2 pi / pitch) * slide
        coupling.data = data
        coupling.solref, coupling.solimp = _weld_solref(spec), WELD_SOLIMP
        _weld(spec, f"slot/{inst.id}", f"{inst.id}/slot", inst.id)
        if inst.id in threads:
            add_thread_lip(
                spec,
                parked[inst.attachment_1.part],
                inst.id,
                a1,
                task.graph.connector_of(inst.id),
            )

    return spec, body_names, fixed


def thread_capture(diameter: float) -> float:
    """How far off the pilot hole's axis (m) a screw of this nominal diameter can be and still have its
    chamfered tip inside the lip (the root circle): the root radius less the radius of the tip's end face.
    The thread can catch only within it: any centring is this chamfer's."""
    return THREAD_ROOT * diameter / 2 - (diameter / 2 - chamfer(diameter))


def add_thread_lip(spec: mujoco.MjSpec, body: Any, instance: str, pilot: Any, connector: Any) -> None:
    """The pilot hole's first :data:`LIP_DEPTH` at the screw's root diameter, for the screw alone.

    The part's own collision geometry keeps the pilot hole at the screw's diameter plus clearance (what
    every other operation touches is unchanged); inside its mouth a ring of :data:`LIP_PIECES` convex pieces narrows it to
    the root circle (polygon circumscribing it). The lips carry only :data:`LIP_BIT`, which the screw's
    shank carries only while it is being fastened and its thread has not caught: the screw's chamfered tip
    meets the lip and can be pressed into it (the thread's catch needs that contact:
    :mod:`~connector_envs.mechanics`); once caught, the shank collides with nothing and the helical slot
    drives it (the thread cuts its way)."""
    if thread_capture(connector.diameter) <= 0:
        raise ValueError(f"screw {connector.id}: its tip's end face is wider than its root circle")
    inner = THREAD_ROOT * connector.diameter / 2 / math.cos(math.pi / LIP_PIECES)
    outer = float(pilot.diameter) / 2  # the part's hole polygon circumscribes this circle: the lip fits
    frame = feature_frame(pilot.normal)  # z out of the threaded part
    origin = np.asarray(pilot.position, dtype=float)
    for k in range(LIP_PIECES):
        a0, a1 = 2 * math.pi * k / LIP_PIECES, 2 * math.pi * (k + 1) / LIP_PIECES
        ring = [(r * math.cos(a), r * math.sin(a)) for r in (inner, outer) for a in (a0, a1)]
        local = np.array([(x, y, z) for x, y in ring for z in (0.0, -LIP_DEPTH)])
        verts = origin + local @ frame.T
        name = f"{instance}/lip{k}"
        spec.add_mesh(name=name, uservert=verts.ravel().tolist())
        body.add_geom(
            default=spec.find_default("collision"),
            name=name,
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=name,
            group=LIP_GROUP,
            contype=LIP_BIT,
            conaffinity=LIP_BIT,
        )


def _index(
    model: mujoco.MjModel,
    task: Task,
    body_names: list[str],
    gripper: FloatingGripper,
    static: frozenset[str],
) -> SceneIndex:
    bodies = {n: model.body(n).id for n in body_names}
    free = [n for n in body_names if n not in static]
    qadr = {n: int(model.jnt_qposadr[model.body_jntadr[bodies[n]]]) for n in free}
    dadr = {n: int(model.jnt_dofadr[model.body_jntadr[bodies[n]]]) for n in free}
    geoms = {}
    for n, b in bodies.items():
        ids = np.nonzero((model.geom_bodyid == b) & (model.geom_group == COLLISION_GROUP))[0]
        geoms[n] = ids
    sites = {model.site(i).name: i for i in range(model.nsite)}
    eq_names = {model.eq(i).name for i in range(model.neq)}
    pair_weld, fixture, grasp = {}, {}, {}
    for i in range(model.neq):
        name = model.eq(i).name
        kind, _, rest = name.partition("/")
        if kind == "weld":
            a, b = rest.split("/")
            pair_weld[frozenset((a, b))] = i
        elif kind == "fixture":
            fixture[rest] = i
        elif kind == "grasp":
            grasp[rest] = i
    slots = {}
    for e in task.graph.connections:
        for inst in e.instances:
            if inst.type != "screw" or f"slot/{inst.id}" not in eq_names:
                continue
            hinge, slide = model.joint(f"{inst.id}/slot_hinge"), model.joint(f"{inst.id}/slot_slide")
            pitch = task.graph.connector_of(inst.id).pitch or 1.0
            lips = [  # only a screw this scene fastens has a lip (add_thread_lip)
                g
                for k in range(LIP_PIECES)
                if (g := mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{inst.id}/lip{k}")) >= 0
            ]
            slots[inst.id] = Slot(
                model.body(f"{inst.id}/slot").id,
                int(hinge.qposadr[0]),
                int(hinge.dofadr[0]),
                int(slide.qposadr[0]),
                int(slide.dofadr[0]),
                model.eq(f"slot/{inst.id}").id,
                2 * np.pi / pitch,
                model.geom(f"{inst.id}/shank").id,
                np.array(lips, dtype=int),
            )
    welds = np.array(
        sorted([*pair_weld.values(), *fixture.values(), *grasp.values(), *(s.weld for s in slots.values())]),
        dtype=int,
    )
    gripper.bind(model)
    return SceneIndex(
        bodies,
        qadr,
        dadr,
        geoms,
        sites,
        pair_weld,
        fixture,
        grasp,
        slots,
        model.geom("table").id,
        model.camera("track").id,
        welds,
        static,
    )
