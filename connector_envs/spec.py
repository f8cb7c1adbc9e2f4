"""MjSpec building blocks: graph + part assets -> bodies with visual and exact collision geoms, attachment
sites, lights; used by the simulation model (:mod:`.model`) and the static scenes (:mod:`.scene`).

Two default classes, as in MuJoCo Menagerie: ``visual`` (group 2, no contacts) and ``collision``
(group 3, hidden in renders by default). Every part and connector is its own body; attachment points are
named sites ``<part>/<attachment>``.
"""

from __future__ import annotations

import mujoco

from .config import SLIDING_FRICTION
from .geometry import Pose, feature_frame, quat, rod_vertices
from .graph import AssemblyGraph
from .task import PartAsset, Task

#: Geom groups of the two default classes: drawn meshes, and the collision geometry (hidden in renders).
VISUAL_GROUP, COLLISION_GROUP = 2, 3
#: Contact parameters of the collision class (wood on wood, stiff contacts for mm-scale clearances).
FRICTION = (SLIDING_FRICTION, 0.005, 0.0001)
SOLREF = (0.002, 1.0)
SOLIMP = (0.999, 0.9999, 0.0001, 0.5, 2.0)  # near-rigid: a 1.5 g dowel pushed at 15 N sinks < 0.05 mm
MATERIAL_RGBA = {"wood": (0.82, 0.67, 0.47, 1.0), "abs": (0.95, 0.78, 0.1, 1.0)}
CONNECTOR_RGBA = {"dowel": (0.93, 0.84, 0.65, 1.0), "screw": (0.6, 0.6, 0.65, 1.0)}
SITE_RGBA = {
    "hole": (0.1, 0.4, 1.0, 1),
    "screw_hole": (0.9, 0.1, 0.1, 1),
    "mortise": (0.1, 0.7, 0.2, 1),
    "tenon": (0.1, 0.7, 0.2, 1),
    "peg": (0.6, 0.2, 0.8, 1),
    "stud": (1.0, 0.5, 0.0, 1),
    "socket": (1.0, 0.5, 0.0, 1),
}


def new_spec(name: str, timestep: float = 0.002) -> mujoco.MjSpec:
    """An empty spec with the ``visual`` / ``collision`` classes and sensible global options."""
    spec = mujoco.MjSpec()
    spec.modelname = name
    spec.option.timestep = timestep
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    spec.compiler.degree = False
    spec.visual.quality.shadowsize = 0
    visual = spec.add_default("visual", spec.default)
    visual.geom.contype = 0
    visual.geom.conaffinity = 0
    visual.geom.group = VISUAL_GROUP
    visual.geom.density = 0.0
    collision = spec.add_default("collision", spec.default)
    collision.geom.group = COLLISION_GROUP
    collision.geom.density = 0.0
    collision.geom.friction = FRICTION
    collision.geom.solref = SOLREF
    collision.geom.solimp = SOLIMP
    collision.geom.margin = 0.0
    collision.geom.rgba = (0.5, 0.5, 0.8, 0.4)
    return spec


def add_environment(spec: mujoco.MjSpec) -> None:
    """Two directional lights and a gradient sky."""
    world = spec.worldbody
    world.add_light(
        name="key", pos=[0.5, -0.8, 1.5], dir=[-0.3, 0.5, -1.0], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    )
    world.add_light(
        name="fill",
        pos=[-0.8, 0.5, 1.0],
        dir=[0.5, -0.3, -0.6],
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        diffuse=[0.3, 0.3, 0.3],
    )
    spec.add_texture(
        name="sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.85, 0.9, 0.97],
        rgb2=[0.55, 0.62, 0.72],
        width=64,
        height=64,
    )


def add_part(
    spec: mujoco.MjSpec,
    parent: mujoco.MjsBody,
    graph: AssemblyGraph,
    part: PartAsset,
    pose: Pose | None = None,
    free: bool = True,
) -> mujoco.MjsBody:
    """Add one part as a body named after it: visual mesh, collision pieces, inertia, attachment sites."""
    pose = part.pose if pose is None else pose
    body = parent.add_body(name=part.id, pos=pose.t.tolist(), quat=quat(pose.R))
    if free:
        body.add_freejoint(name=f"{part.id}/free")
    body.explicitinertial = True
    body.mass = part.inertial.mass
    body.ipos = part.inertial.com.tolist()
    body.fullinertia = part.inertial.inertia.tolist()
    visual, collision = spec.find_default("visual"), spec.find_default("collision")
    spec.add_mesh(name=f"{part.id}/visual", file=str(part.visual))
    body.add_geom(
        default=visual,
        name=f"{part.id}/visual",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname=f"{part.id}/visual",
        rgba=MATERIAL_RGBA.get(part.material, (0.8, 0.8, 0.8, 1)),
    )
    pieces = part.collision
    for i, row in enumerate(pieces.boxes):
        body.add_geom(
            default=collision,
            name=f"{part.id}/box{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=row[:3].tolist(),
            size=row[3:].tolist(),
        )
    for i, row in enumerate(pieces.cylinders):
        body.add_geom(
            default=collision,
            name=f"{part.id}/cyl{i}",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            pos=row[:3].tolist(),
            quat=quat(feature_frame(row[3:6])),
            size=[row[6], row[7], 0],
        )
    for i, verts in enumerate(pieces.convex):
        spec.add_mesh(name=f"{part.id}/convex{i}", uservert=verts.ravel().tolist())
        body.add_geom(
            default=collision,
            name=f"{part.id}/convex{i}",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=f"{part.id}/convex{i}",
        )
    for a in graph.part_by_id[part.id].attachments:
        body.add_site(
            name=f"{part.id}/{a.id}",
            pos=list(a.position),
            quat=quat(feature_frame(a.normal)),
            size=[0.0025, 0, 0],
            rgba=SITE_RGBA[a.kind],
            group=4,
        )
    return body


def add_connector(
    spec: mujoco.MjSpec,
    parent: mujoco.MjsBody,
    task: Task,
    instance: str,
    pose: Pose,
    free: bool = True,
    scale: float = 1.0,
) -> mujoco.MjsBody:
    """Add the connector of a connection instance as a body named after the instance.

    The body frame follows the graph's convention (dowel: its middle; screw: on its axis at the joint
    interface once fastened, +z to the head). ``scale`` enlarges the collision diameter (for tests).
    """
    graph = task.graph
    inst = graph.instance_by_id[instance]
    assert inst.connector is not None
    cspec = graph.connector_by_id[inst.connector]
    asset = task.connectors[cspec.id]
    body = parent.add_body(name=instance, pos=pose.t.tolist(), quat=quat(pose.R))
    if free:
        body.add_freejoint(name=f"{instance}/free")
    visual, collision = spec.find_default("visual"), spec.find_default("collision")
    mesh = f"{cspec.id}/visual"
    if spec.mesh(mesh) is None:
        spec.add_mesh(name=mesh, file=str(asset.visual))
    if cspec.type == "dowel":
        offset = 0.0
        shank = rod_vertices(scale * cspec.diameter, -cspec.length / 2, cspec.length / 2, True, True)
    else:
        # the head sits on the clamped part's outer face: the through hole's length above the interface
        offset = float(
            graph.part_by_id[inst.attachment_2.part].attachment_by_id[inst.attachment_2.point].depth or 0.0
        )
        shank = rod_vertices(scale * cspec.diameter, offset - cspec.length, offset, True, False)
    spec.add_mesh(name=f"{instance}/shank", uservert=shank.ravel().tolist())
    body.add_geom(
        default=collision,
        name=f"{instance}/shank",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname=f"{instance}/shank",
    )
    if cspec.type == "screw":
        assert asset.head_diameter is not None and asset.head_height is not None
        body.add_geom(
            default=collision,
            name=f"{instance}/head",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            pos=[0, 0, offset + asset.head_height / 2],
            size=[asset.head_diameter / 2, asset.head_height / 2, 0],
        )
    body.add_geom(
        default=visual,
        name=f"{instance}/visual",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname=mesh,
        pos=[0, 0, offset],
        rgba=CONNECTOR_RGBA[cspec.type],
    )
    body.explicitinertial = True
    body.mass = asset.mass
    radius, length = cspec.diameter / 2, cspec.length
    body.ipos = [0, 0, offset - length / 2] if cspec.type == "screw" else [0, 0, 0]
    ixx = asset.mass * (3 * radius**2 + length**2) / 12
    body.inertia = [ixx, ixx, asset.mass * radius**2 / 2]
    for name, (pos, normal) in cspec.points().items():
        body.add_site(
            name=f"{instance}/{name}",
            pos=list(pos),
            quat=quat(feature_frame(normal)),
            size=[0.0015, 0, 0],
            rgba=(1, 1, 1, 1),
            group=4,
        )
    return body
