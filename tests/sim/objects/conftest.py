"""Shared checks for the object library tests: distances to convex pieces, a bare MuJoCo scene."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull

from dexvip.paths import repo_root

CONTACTDB_DIR = repo_root().parent / "shared" / "data" / "contactdb"


def distance_to_union(points: np.ndarray, pieces) -> np.ndarray:
    """(N,) exact distance from each point to the solid union of the convex pieces (0 inside)."""
    best = np.full(len(points), np.inf)
    for vertices in pieces:
        hull = ConvexHull(vertices)
        inside = (points @ hull.equations[:, :3].T + hull.equations[:, 3]).max(axis=1) <= 0.0
        mesh = trimesh.Trimesh(hull.points, hull.simplices, process=False)
        with np.errstate(divide="ignore", invalid="ignore"):  # qhull's sliver triangles on flat faces
            _, distance, _ = trimesh.proximity.closest_point(mesh, points)
        best = np.minimum(best, np.where(inside, 0.0, distance))
    return best


def burial_depth(points: np.ndarray, pieces) -> np.ndarray:
    """(N,) how deep each point lies inside the deepest piece containing it (0 outside all): a lower bound of
    its depth below the union's surface."""
    depth = np.zeros(len(points))
    for vertices in pieces:
        equations = ConvexHull(vertices).equations
        depth = np.maximum(depth, -(points @ equations[:, :3].T + equations[:, 3]).max(axis=1))
    return depth


def free_body_model(pieces, drop_height: float) -> mujoco.MjModel:
    """A plane at z = 0 and one free 1 kg body made of the pieces (mesh geoms from vertices), dropped from above."""
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1.0, 1.0, 0.1])
    body = spec.worldbody.add_body(name="object", pos=[0.0, 0.0, drop_height])
    body.add_freejoint()
    density = 1.0 / sum(ConvexHull(p).volume for p in pieces)  # 1 kg in all (Supp. Table E)
    for i, vertices in enumerate(pieces):
        spec.add_mesh(name=f"piece_{i}", uservert=np.asarray(vertices).ravel().tolist())
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"piece_{i}", density=density)
    return spec.compile()


def settle_free_body(pieces, drop_height: float = 0.005, seconds: float = 1.5):
    """Drop the pieces' free body (``free_body_model``) and simulate ``seconds``; returns the model, the data
    and the lowest vertex height (m) at the end, after checking that MuJoCo raised no warning."""
    model = free_body_model(pieces, drop_height)
    data = mujoco.MjData(model)
    for _ in range(int(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
    assert all(data.warning[i].number == 0 for i in range(len(data.warning)))
    rotation = data.xmat[1].reshape(3, 3)
    lowest = min((vertices @ rotation.T + data.xpos[1])[:, 2].min() for vertices in pieces)
    return model, data, lowest


@pytest.fixture
def contactdb_dir() -> Path:
    if not CONTACTDB_DIR.is_dir():
        pytest.skip(f"ContactDB development data not found at {CONTACTDB_DIR}")
    return CONTACTDB_DIR


@pytest.fixture(scope="session")
def union_distance():
    return distance_to_union


@pytest.fixture(scope="session")
def depth_inside():
    return burial_depth


@pytest.fixture(scope="session")
def mujoco_free_body():
    return free_body_model


@pytest.fixture(scope="session")
def settled_free_body():
    return settle_free_body
