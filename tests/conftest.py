"""Shared fixtures: meshes and object folders written to real files in a temp directory."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml

from studio.config import load_planner_config


def said(result) -> str:
    """A CLI result's output with its whitespace folded (rich wraps long lines at the terminal's width)."""
    return " ".join(result.output.split())


def write_object(folder: Path, mesh: trimesh.Trimesh, *, name="thing", fmt="ply", **ann) -> Path:
    """Write ``mesh`` and an object.yaml into ``folder``; returns the yaml path."""
    folder.mkdir(parents=True, exist_ok=True)
    mesh.export(folder / f"{name}.{fmt}")
    doc = {"name": name, "mesh": f"{name}.{fmt}", **ann}
    path = folder / "object.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.fixture
def box_mesh():
    def make(x=0.04, y=0.06, z=0.2):
        return trimesh.creation.box([x, y, z])
    return make


@pytest.fixture
def exact_config():
    """Facet sites only (no ray-cast sites on paired facets): analytic site counts hold exactly."""
    base = load_planner_config()
    return load_planner_config(grasps={**base.grasps.model_dump(), "rays_on_paired_facets": False})


@pytest.fixture(scope="session")
def rng():
    return np.random.default_rng(0)


@pytest.fixture(scope="session")
def knife_plan():
    """The kitchen knife handed over by the humanoid in forced H2G2 (it lies against the hammer)."""
    from studio.planner import plan_handover

    return plan_handover("kitchen_knife", mode="h2g2")


@pytest.fixture(scope="session")
def mug_plan():
    """The mug handed over by the humanoid in forced direct mode."""
    from studio.planner import plan_handover

    return plan_handover("mug", mode="direct")
