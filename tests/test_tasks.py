"""The four benchmark tasks: Table 2 counts, mating geometry, open holes, reproducible assets."""

from __future__ import annotations

import json
from collections import Counter

import mujoco
import numpy as np
import pytest

from connector_envs.alignment import align_graph
from connector_envs.build_assets import check, file_hashes
from connector_envs.geometry import Pose
from connector_envs.resources import assets_dir
from connector_envs.scene import aligned_poses, assembled_poses, assembled_scene
from connector_envs.task import TASKS, UnknownTaskError, load_task

TABLE2 = {  # parts, steps, connector types present
    "shoe_shelf": (4, 11, {"mortise_tenon", "screw"}),
    "chair": (6, 22, {"mortise_tenon", "dowel", "screw"}),
    "lego_figure": (9, 8, {"mortise_tenon"}),
    "plane": (11, 12, {"mortise_tenon", "dowel"}),
}


@pytest.fixture(scope="module", params=TASKS)
def task(request):
    return load_task(request.param)


def test_table2_counts(task):
    parts, steps, types = TABLE2[task.name]
    ops = task.graph.operations()
    assert len(task.graph.parts) == parts
    assert len(ops) == steps
    assert {o.type for o in ops} == types
    assert {i.type for e in task.graph.connections for i in e.instances} == types


def test_unknown_task_lists_valid_names():
    with pytest.raises(UnknownTaskError) as err:
        load_task("table")
    for name in TASKS:
        assert name in str(err.value)


def test_aligned_configuration_mates_every_pair(task):
    g = task.graph
    poses = align_graph(g)
    for edge in g.connections:
        for inst in edge.instances:
            (x1, n1), (x2, n2) = g.attachment(inst.attachment_1), g.attachment(inst.attachment_2)
            p1, p2 = poses[inst.attachment_1.part], poses[inst.attachment_2.part]
            assert np.linalg.norm(p1.apply(x1) - p2.apply(x2)) < 1e-6
            np.testing.assert_allclose(p1.rotate(n1), -p2.rotate(n2), atol=1e-9)


def test_pose_alignment_reproduces_the_design(task):
    design = {pid: p.pose for pid, p in task.parts.items()}
    for pid, pose in aligned_poses(task).items():
        np.testing.assert_allclose(pose.R, design[pid].R, atol=1e-9)
        np.testing.assert_allclose(pose.t, design[pid].t, atol=1e-9)


def test_each_insertion_has_one_axis(task):
    """All pairs an operation mates share one insertion direction (it can be done top-down)."""
    g = task.graph
    poses, connectors = assembled_poses(task)
    frames = {**poses, **connectors}
    for op in g.operations():
        axes = [frames[a.part].rotate(g.attachment(a)[1]) for a, _ in op.pairs]
        for axis in axes[1:]:
            np.testing.assert_allclose(axis, axes[0], atol=1e-9)


def _contacts(model, data):
    name = lambda g: mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g)  # noqa: E731
    return [(name(c.geom1), name(c.geom2), c.dist) for c in data.contact[: data.ncon]]


def _forward(task, parts, connectors=None, **kw):
    model = assembled_scene(task, parts, connectors, **kw).compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def test_assembled_configuration_does_not_interpenetrate(task):
    parts, connectors = assembled_poses(task)
    model, data = _forward(task, parts, connectors)
    assert data.ncon > 0  # faces that touch do report contacts: the check is live
    deepest = min(d for _, _, d in _contacts(model, data))
    assert deepest > -1e-4, f"penetration of {-deepest * 1000:.3f} mm"


def _wall_contacts(model, data):
    """Contacts of a connector's shank whose normal is not along the connector's axis: side walls (a
    dowel resting on its hole's bottom, the stop, is not a wall)."""
    out = []
    for c in data.contact[: data.ncon]:
        for g in (c.geom1, c.geom2):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g)
            if name.endswith("/shank"):
                axis = data.xmat[model.geom_bodyid[g]].reshape(3, 3)[:, 2]
                if abs(float(np.dot(c.frame[:3], axis))) < 0.9:
                    out.append((name, c.dist))
    return out


def test_connectors_sit_in_their_holes_without_touching_a_wall(task):
    parts, connectors = assembled_poses(task)
    if not connectors:
        pytest.skip("no dowels or screws in this task")
    model, data = _forward(task, parts, connectors)
    assert _wall_contacts(model, data) == []
    # Control: 1.1x too thick, the same connectors do hit the walls.
    model, data = _forward(task, parts, connectors, connector_scale=1.1)
    assert _wall_contacts(model, data)


def _offset(pose: Pose, delta: np.ndarray) -> Pose:
    return Pose(pose.R, pose.t + delta)


def test_tenons_pegs_and_studs_are_really_open(task):
    """Backing the pin part off its hole by 0.5 mm leaves no contact at all (the hole is open around the
    pin); pushing it sideways by 0.4 mm (more than the clearance) makes the pin hit the hole wall."""
    g = task.graph
    design, _ = assembled_poses(task)
    for edge in g.connections:
        for inst in edge.instances:
            if inst.type != "mortise_tenon":
                continue
            refs = (inst.attachment_1, inst.attachment_2)
            kinds = [g.part_by_id[r.part].attachment_by_id[r.point].kind for r in refs]
            hole, pin = refs if kinds[1] in ("tenon", "peg", "stud") else refs[::-1]
            normal = design[hole.part].rotate(g.attachment(hole)[1])  # out of the hole part, towards the pin
            side = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
            side /= np.linalg.norm(side)
            two = {hole.part: design[hole.part]}
            model, data = _forward(
                task, {**two, pin.part: _offset(design[pin.part], 0.5e-3 * normal)}, floor=False
            )
            assert _contacts(model, data) == [], f"{inst.id}: {hole} is not open"
            model, data = _forward(
                task,
                {**two, pin.part: _offset(design[pin.part], 0.5e-3 * normal + 0.4e-3 * side)},
                floor=False,
            )
            assert _contacts(model, data), f"{inst.id}: no wall around {hole}"


def test_equivalent_parts_are_truly_identical(task):
    hashes = file_hashes(task.folder)
    for a, b in task.graph.equivalence:
        assert hashes[f"meshes/{a}.obj"] == hashes[f"meshes/{b}.obj"]
        assert hashes[f"collision/{a}.json"] == hashes[f"collision/{b}.json"]


def test_committed_files_match_their_manifest(task):
    manifest = json.loads((task.folder / "manifest.json").read_text())["sha256"]
    actual = file_hashes(task.folder)
    assert {k: v for k, v in manifest.items() if not k.startswith("graph:")} == actual


def test_regenerating_assets_reproduces_the_manifests():
    assert check() == {name: [] for name in ("chair", "shoe_shelf", "plane", "lego_figure")}


def test_assets_folder_has_one_folder_per_task():
    assert sorted(
        p.name for p in assets_dir().iterdir() if p.is_dir() and not p.name.startswith("_")
    ) == sorted(TASKS)


def test_clearances_are_below_perturbation_and_success_threshold(task):
    from connector_envs.tasks.builder import CLEARANCE

    assert max(CLEARANCE.values()) < 0.003  # insertion needs search at 3 mm perturbation
    for c in ("dowel", "tenon", "peg", "stud", "screw_pilot"):
        assert CLEARANCE[c] < 0.2e-3  # a seated part can meet the 0.2 mm success threshold
    counts = Counter(a.kind for p in task.graph.parts for a in p.attachments)
    assert sum(counts.values()) > 0


# ---- files a task folder names stay inside it ------------------------------------------------------------


@pytest.fixture
def plane_folder(tmp_path):
    import shutil

    from connector_envs.build_assets import write_manifest
    from connector_envs.resources import graphs_dir

    folder = tmp_path / "tasks" / "plane"
    shutil.copytree(assets_dir() / "plane", folder)
    shutil.copy(graphs_dir() / "plane.json", folder / "graph.json")
    write_manifest(folder, folder / "graph.json")  # a bring-your-own folder's own manifest
    return folder


def _edit_first_part(folder, key, value):
    meta = json.loads((folder / "task.json").read_text())
    first = next(iter(meta["parts"]))
    meta["parts"][first][key] = value
    (folder / "task.json").write_text(json.dumps(meta))
    return first


@pytest.mark.parametrize(
    ("key", "value"),
    [("visual", "../outside.obj"), ("collision", "../../outside.json"), ("visual", "/etc/hostname")],
)
def test_a_task_folder_cannot_name_files_outside_itself(plane_folder, key, value):
    from connector_envs.task import TaskFolderError, load_task

    assert load_task(plane_folder).name == "plane"  # positive control: the copy loads as it is
    part = _edit_first_part(plane_folder, key, value)
    with pytest.raises(TaskFolderError, match=f"parts.{part}.{key}"):
        load_task(plane_folder, verify=False)  # (edited, it no longer matches its manifest either)


def test_a_symlink_out_of_the_task_folder_is_refused(plane_folder, tmp_path):
    from connector_envs.task import TaskFolderError, load_task

    outside = tmp_path / "elsewhere.obj"
    outside.write_text((plane_folder / "meshes" / "fuselage.obj").read_text())
    link = plane_folder / "meshes" / "fuselage.obj"
    link.unlink()
    link.symlink_to(outside)
    with pytest.raises(TaskFolderError, match="outside the task folder"):
        load_task(plane_folder, verify=False)


def test_build_custom_task_refuses_ids_that_would_write_outside_out(tmp_path):
    from connector_envs.custom import build_custom_task
    from connector_envs.graph import GraphError
    from connector_envs.resources import graphs_dir

    graph = json.loads((graphs_dir() / "plane.json").read_text())
    graph["parts"][0]["id"] = "../../escaped"
    out = tmp_path / "deep" / "out"
    with pytest.raises(GraphError, match="letters, digits"):
        build_custom_task(graph, {}, out)
    assert not out.exists() and not (tmp_path / "escaped.obj").exists()


# ---- tampering is detected ---------------------------------------------------------------------------


def test_an_edited_asset_is_refused_naming_the_file_unless_verification_is_off(plane_folder, monkeypatch):
    from connector_envs.task import UNVERIFIED_ENV, TaskIntegrityError, load_task

    assert load_task(plane_folder).name == "plane"  # positive control: untouched, it loads
    piece = plane_folder / "collision" / "fin.json"
    piece.write_text(piece.read_text().replace("0.", "0.1", 1))
    with pytest.raises(TaskIntegrityError, match=r"collision/fin\.json"):
        load_task(plane_folder)
    assert load_task(plane_folder, verify=False).name == "plane"
    monkeypatch.setenv(UNVERIFIED_ENV, "1")
    assert load_task(plane_folder).name == "plane"


def test_build_assets_check_compares_the_files_on_disk(tmp_path, monkeypatch):
    """`build-assets --check` used to compare only a fresh rebuild with the manifest: an edited file on disk
    was "reproduced". Now the committed files are checked against their manifest too."""
    import shutil

    import connector_envs.build_assets as build_assets

    assets = tmp_path / "assets"
    shutil.copytree(assets_dir(), assets)
    monkeypatch.setattr(build_assets, "assets_dir", lambda: assets)
    assert build_assets.check(["plane"]) == {"plane": []}  # positive control
    piece = assets / "plane" / "collision" / "fin.json"
    piece.write_text(piece.read_text() + " ")
    assert build_assets.check(["plane"]) == {"plane": ["on disk: collision/fin.json"]}


def _task_copy(tmp_path):
    import shutil

    from connector_envs.build_assets import write_manifest
    from connector_envs.resources import assets_dir, graphs_dir

    folder = tmp_path / "plane"
    shutil.copytree(assets_dir() / "plane", folder)
    shutil.copy(graphs_dir() / "plane.json", folder / "graph.json")
    write_manifest(folder, folder / "graph.json")
    return folder, write_manifest


def test_a_task_folder_without_its_manifest_is_refused_unless_you_opt_out(tmp_path, monkeypatch):
    from connector_envs.task import UNVERIFIED_ENV, TaskIntegrityError

    folder, _ = _task_copy(tmp_path)
    assert load_task(folder).name == "plane"  # positive control: with its manifest it loads
    (folder / "manifest.json").unlink()
    with pytest.raises(TaskIntegrityError, match=r"has no manifest\.json"):
        load_task(folder)
    assert load_task(folder, verify=False).name == "plane"
    monkeypatch.setenv(UNVERIFIED_ENV, "1")
    assert load_task(folder).name == "plane"


@pytest.mark.parametrize("bad", ["negative_mass", "huge_box", "nan_inertia"])
def test_a_part_that_is_not_physical_is_refused_when_loaded(tmp_path, bad):
    from connector_envs.task import TaskFolderError

    folder, write_manifest = _task_copy(tmp_path)
    meta = json.loads((folder / "task.json").read_text())
    pid, part = next(iter(meta["parts"].items()))
    if bad == "negative_mass":
        part["inertial"]["mass"] = -1.0
    elif bad == "nan_inertia":
        part["inertial"]["inertia"][0] = float("nan")
    else:
        collision = folder / part["collision"]
        pieces = json.loads(collision.read_text())
        pieces["boxes"] = [[0, 0, 0, 1e300, 1e300, 1e300]]
        collision.write_text(json.dumps(pieces))
    (folder / "task.json").write_text(json.dumps(meta))
    write_manifest(folder, folder / "graph.json")  # a consistent folder: only the physics is wrong
    with pytest.raises(TaskFolderError, match=f"part {pid!r}"):
        load_task(folder)
