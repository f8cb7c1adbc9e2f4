"""Bring your own assembly: the stool example end to end, and its error messages."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest
import trimesh

from connector_envs.custom import build_custom_task

EXAMPLE = Path(__file__).parent.parent / "examples" / "byo_stool.py"


def _example():
    spec = importlib.util.spec_from_file_location("byo_stool", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    sys.modules["byo_stool"] = module
    spec.loader.exec_module(module)
    return module


def test_stool_example_builds_a_task_with_open_holes(tmp_path, monkeypatch):
    monkeypatch.setenv("CONNECTOR_ENVS_CACHE", str(tmp_path / "cache"))
    result = _example().main(["--out", str(tmp_path / "stool"), "--no-render"])
    assert result["operations"] == 6  # 2 x (2 dowel insertions + 1 leg insertion)
    assert result["deepest"] > -1e-4  # no interpenetration when assembled
    assert result["dowel_contacts"] == 0  # every dowel sits in open holes
    assert (tmp_path / "stool" / "task" / "manifest.json").is_file()


def test_missing_mesh_and_open_mesh_are_clear_errors(tmp_path):
    graph_path, meshes = _example().make_inputs(tmp_path / "inputs")
    with pytest.raises(ValueError, match=r"missing \['leg_b'\]"):
        build_custom_task(graph_path, {k: v for k, v in meshes.items() if k != "leg_b"}, tmp_path / "t")
    broken = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    broken.faces = broken.faces[:-2]
    with pytest.raises(ValueError, match="not watertight"):
        build_custom_task(graph_path, {**meshes, "seat": broken}, tmp_path / "t")
