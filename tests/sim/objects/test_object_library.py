"""The 27 generated objects (11 others, 16 stand-ins): geometry, affordance, physics, and the committed assets."""

from __future__ import annotations

import logging
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from dexvip.sim.objects import LIBRARY, ObjectError, library, library_dir, load_object, loader, object_set
from dexvip.sim.objects import __main__ as cli
from dexvip.sim.objects.asset import MAX_PIECE_VERTICES, MAX_PIECES
from dexvip.sim.objects.library import CONTACTDB_OBJECTS, GENERATED, STANDINS

BUILT = {name: library.build(name) for name in GENERATED}


def generated(name: str) -> str:
    """The generated library name of an object: its stand-in for a ContactDB object."""
    return name + library.STANDIN_SUFFIX if name in CONTACTDB_OBJECTS else name


# Which side of the object its handle is on (x of the affordance points' centre): ContactDB's conventions.
HANDLE_SIDE = {
    "mug": +1, "pan": +1, "jug": +1, "kettle": +1, "saucepan": +1, "ladle": +1, "spoon": +1, "spatula": +1,
    "hammer": +1, "knife": +1, "screwdriver": +1, "toothbrush": +1, "scissors": +1, "teapot": -1,
}
# Thin flat objects: the grip must be at least 1.5 cm thick.
FLAT_GRIPS = ("knife", "spatula", "cell_phone", "scissors")
# Handles that lie over the table: some part of the held region is raised by at least this much (m).
RAISED_HANDLES = {
    "hammer": 0.005, "knife": 0.003, "toothbrush": 0.003, "spatula": 0.008, "wrench": 0.003,
    "pan": 0.02, "saucepan": 0.05, "ladle": 0.04, "spoon": 0.015,
}


@pytest.mark.parametrize("name", GENERATED)
def test_pieces_are_convex_solid_and_small(name):
    asset = BUILT[name]
    assert 1 <= len(asset.pieces) <= MAX_PIECES
    for vertices in asset.pieces:
        hull = ConvexHull(vertices)
        assert len(hull.vertices) == len(vertices)  # every vertex is a hull vertex: the piece is its own hull
        assert hull.volume > 1e-8  # > 10 mm^3
        assert 4 <= len(vertices) <= MAX_PIECE_VERTICES


@pytest.mark.parametrize("name", GENERATED)
def test_rests_on_table_centred_within_bounds(name):
    asset = BUILT[name]
    low, high = asset.bounds
    assert abs(low[2]) < 1e-6
    np.testing.assert_allclose((low[:2] + high[:2]) / 2.0, 0.0, atol=1e-6)
    assert (asset.size[:2] <= 0.40).all() and asset.size[2] <= 0.30
    assert (asset.size >= 0.0149).all()  # nothing thinner than a finger can pinch


@pytest.mark.parametrize("name", GENERATED)
def test_affordance_points_on_outer_surface_of_region(name, union_distance, depth_inside):
    asset = BUILT[name]
    points = asset.affordance_points
    assert points.shape == (20, 3) and np.isfinite(points).all()
    assert len(np.unique(points, axis=0)) == 20
    assert asset.affordance_region and asset.region_pieces
    assert union_distance(points, asset.pieces).max() < 0.005
    assert depth_inside(points, asset.pieces).max() < 0.001  # on the surface, not buried inside another piece
    region = [asset.pieces[i] for i in asset.region_pieces]
    assert union_distance(points, region).max() < 1e-4
    spread = np.linalg.norm(points[:, None] - points[None], axis=-1).max()
    assert spread > 0.3 * np.linalg.norm(np.ptp(np.concatenate(region), axis=0))  # spread over the region


@pytest.mark.parametrize("name", sorted(HANDLE_SIDE))
def test_handle_side_follows_contactdb(name):
    asset = BUILT[generated(name)]
    assert np.sign(asset.affordance_points[:, 0].mean()) == HANDLE_SIDE[name]


@pytest.mark.parametrize("name", FLAT_GRIPS)
def test_flat_objects_are_thick_enough_at_the_grip(name):
    asset = BUILT[generated(name)]
    for i in asset.region_pieces:
        assert np.ptp(asset.pieces[i][:, 2]) >= 0.0145


@pytest.mark.parametrize("name", sorted(RAISED_HANDLES))
def test_lying_handles_are_raised(name):
    asset = BUILT[generated(name)]
    assert max(asset.pieces[i][:, 2].min() for i in asset.region_pieces) >= RAISED_HANDLES[name]


@pytest.mark.parametrize("name", GENERATED)
def test_settles_on_a_plane_as_a_free_body(name, settled_free_body):
    model, data, lowest = settled_free_body(BUILT[name].pieces)
    assert model.body_mass[1] == pytest.approx(1.0)
    assert lowest > -0.002  # did not sink into or fall through the plane
    assert abs(data.qpos[2]) < 0.002  # came to rest at its canonical height: nothing tipped over
    tilt = np.degrees(2.0 * np.arccos(min(1.0, abs(data.qpos[3]))))
    assert tilt < 1.0
    assert np.abs(data.qvel).max() < 0.05


def test_object_sets():
    assert len(object_set("all")) == 27 and set(object_set("all")) == set(CONTACTDB_OBJECTS + library.OTHER_OBJECTS)
    assert object_set("contactdb") == CONTACTDB_OBJECTS and len(object_set("others")) == 11
    assert not set(object_set("contactdb")) & set(object_set("others"))
    assert object_set("standins") == STANDINS and set(object_set("generated")) == set(GENERATED)
    assert [library.stands_for(name) for name in STANDINS] == list(CONTACTDB_OBJECTS)
    assert library.stands_for("bottle") == "bottle" and library.stands_for("bottle_standin") == "bottle_standin"
    assert set(object_set("quick")) <= set(LIBRARY) and 1 <= len(object_set("quick")) <= 5
    assert len(object_set("smoke")) == 1 and object_set("smoke")[0] in LIBRARY
    assert len(LIBRARY) == len(set(LIBRARY)) == 43
    with pytest.raises(ObjectError, match="'tools'"):
        object_set("tools")
    with pytest.raises(ObjectError, match="'cup' is not a generated"):
        library.build("cup")


def _tree(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_generate_is_deterministic(tmp_path):
    for run in ("a", "b"):
        assert cli.main(["generate", "--out", str(tmp_path / run), "mug_standin", "scissors_standin"]) == 0
    first, second = _tree(tmp_path / "a"), _tree(tmp_path / "b")
    assert sorted(first) == sorted(second) and len(first) == 2 + 18 + 16
    assert first == second


def _avx512_features() -> list[str]:
    """numpy's AVX-512 kernel sets this CPU has (empty on CPUs without AVX-512)."""
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    return [name for name in __cpu_dispatch__ if __cpu_features__.get(name) and (name.startswith("AVX512") or name == "X86_V4")]


def _assert_matches_committed(out) -> None:
    committed = library_dir() / loader.GENERATED_SUBDIR
    assert committed.is_dir(), f"run: python -m dexvip.sim.objects generate (missing {committed})"
    generated, stored = _tree(out), _tree(committed)
    assert sorted(stored) == sorted(generated)
    differing = sorted(path for path in generated if generated[path] != stored[path])
    assert not differing, f"assets/objects/generated is stale; regenerate it: {differing[:5]}"
    assert sum(len(data) for data in stored.values()) < 5_000_000


def test_committed_assets_match_generator(tmp_path):
    assert cli.main(["generate", "--out", str(tmp_path)]) == 0
    _assert_matches_committed(tmp_path)


@pytest.mark.skipif(not _avx512_features(), reason="this CPU has no AVX-512 kernels to switch off")
@pytest.mark.slow
def test_generator_is_the_same_without_avx512_kernels(tmp_path):
    """numpy's AVX-512 float64 cos/sin/pow differ from the C library's in the last bit, enough to change a hull's
    triangulation (5 of the 27 objects, before the shapes used the C library's): the output must not depend on it."""
    generate = [sys.executable, "-m", "dexvip.sim.objects", "generate", "--out", str(tmp_path)]
    without = {**os.environ, "NPY_DISABLE_CPU_FEATURES": " ".join(_avx512_features())}
    result = subprocess.run(generate, env=without, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    _assert_matches_committed(tmp_path)


def test_library_object_loads_from_assets_as_built():
    asset = load_object("mug_standin")
    built = BUILT["mug_standin"]
    assert asset.source == "generated" and asset.name == "mug_standin" and asset.affordance_region == "handle"
    assert len(asset.pieces) == len(built.pieces)
    for loaded, expected in zip(asset.pieces, built.pieces):
        np.testing.assert_array_equal(loaded, expected)
    np.testing.assert_array_equal(asset.affordance_points, built.affordance_points)
    assert asset.region_pieces == built.region_pieces


def test_missing_asset_folder_builds_in_memory_and_says_so_once(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("DEXVIP_ASSETS", str(tmp_path))
    monkeypatch.setattr(loader, "_reported_missing", set())
    with caplog.at_level(logging.WARNING, logger="dexvip.sim.objects.loader"):
        first = load_object("apple_standin")
        load_object("apple_standin")
    messages = [record.getMessage() for record in caplog.records]
    assert len(messages) == 1 and "'apple_standin'" in messages[0] and "in memory" in messages[0]
    np.testing.assert_array_equal(first.affordance_points, BUILT["apple_standin"].affordance_points)
    # The real objects cannot be built: a missing folder is a one-line error naming it.
    with pytest.raises(ObjectError, match=r"ContactDB object 'apple'.*contactdb/apple.*DEXVIP_ASSETS"):
        load_object("apple")


def test_assets_are_read_only():
    asset = BUILT["apple_standin"]
    with pytest.raises(ValueError):
        asset.pieces[0][0, 0] = 1.0
