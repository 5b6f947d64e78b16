"""Loading real objects: ContactDB-format folders, mesh files with CoACD (cached), and bad input."""

from __future__ import annotations

import dataclasses
import json
import logging
import shutil
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull

from dexvip import paths
from dexvip.sim.objects import CoacdSettings, ObjectError, library, load_object, meshes
from dexvip.sim.objects.asset import MAX_PIECE_VERTICES, MAX_PIECES
from dexvip.sim.objects.folder import write_folder
from dexvip.sim.objects.library import CONTACTDB_OBJECTS

# Cheap CoACD settings for small test meshes.
FAST_COACD = CoacdSettings(threshold=0.1, resolution=500, preprocess_resolution=20, mcts_nodes=10,
                           mcts_iterations=30, mcts_max_depth=2)


def _contact_points(folder: Path) -> tuple[np.ndarray, float]:
    """ContactDB contacts mapped independently of the loader (STL facet-vertex list in file order, times scale),
    and the height (m) that rests the folder's object on z = 0."""
    document = json.loads((folder / "object.json").read_text())
    scale = np.asarray(document["scale"])
    vertices = [trimesh.load(folder / p, process=False).vertices * scale for p in document["pieces"]]
    affordance = document["affordance"]
    points = [vertices[p][v] for p, v in zip(affordance["piece"], affordance["vertex"])]
    return np.asarray(points), -min(v[:, 2].min() for v in vertices)


@pytest.mark.parametrize("name", CONTACTDB_OBJECTS)
def test_contactdb_folder_loads_on_the_table_with_contacts_on_surface(
    name, contactdb_dir, union_distance, depth_inside
):
    folder = contactdb_dir / name
    asset = load_object(str(folder))
    assert asset.name == name and asset.source == str(folder) and asset.affordance_region == "human_contact"
    assert 1 <= len(asset.pieces) <= MAX_PIECES
    assert all(4 <= len(p) <= MAX_PIECE_VERTICES and ConvexHull(p).volume > 0 for p in asset.pieces)
    contacts, lift = _contact_points(folder)
    assert asset.bounds[0, 2] == pytest.approx(0.0, abs=1e-9)  # moved to rest on the table
    # Moved straight up, by about the raw mesh's depth below z = 0 (exactly: by its collision hulls' depth).
    same_xy = (asset.affordance_points[:, None, :2] == contacts[None, :, :2]).all(axis=-1)
    shifts = np.unique((asset.affordance_points[:, None, 2] - contacts[None, :, 2])[same_xy])

    def matches(shift: float) -> bool:
        moved = contacts + [0.0, 0.0, shift]
        return np.linalg.norm(asset.affordance_points[:, None] - moved[None], axis=-1).min(axis=1).max() < 1e-9

    shift = next(c for c in shifts if matches(c))
    assert abs(shift - lift) < 0.001
    contacts = contacts + [0.0, 0.0, shift]
    sample = contacts[np.random.default_rng(0).choice(len(contacts), min(300, len(contacts)), replace=False)]
    for points in (asset.affordance_points, sample):
        assert union_distance(points, asset.pieces).max() < 0.003
        assert depth_inside(points, asset.pieces).max() < 0.003
    assert asset.affordance_points.shape == (20, 3)  # and each is one of the human contacts (matches above)
    assert asset.region_pieces


def test_keep_frame_keeps_a_folder_frame_and_refuses_one_below_the_table(contactdb_dir):
    kept = load_object(str(contactdb_dir / "cup"), keep_frame=True)  # lowest point 1.1 mm below z = 0
    placed = load_object(str(contactdb_dir / "cup"))
    lift = placed.bounds[0, 2] - kept.bounds[0, 2]
    assert 0.0005 < lift < 0.002
    np.testing.assert_allclose(kept.affordance_points + [0.0, 0.0, lift], placed.affordance_points, atol=1e-12)
    with pytest.raises(ObjectError, match=r"object 'light_bulb' \(.*light_bulb/object.json\).*47\.4 mm below the table"):
        load_object(str(contactdb_dir / "light_bulb"), keep_frame=True)


def _l_shape(path: Path) -> Path:
    """A non-convex L of two 3 x 3 cm bars (10 cm each), as a mesh file."""
    foot = trimesh.creation.box((0.10, 0.03, 0.03))
    post = trimesh.creation.box((0.03, 0.03, 0.10)).apply_translation((0.035, 0.0, 0.035))
    trimesh.boolean.union([foot, post]).apply_translation((0.3, -0.2, 0.5)).export(path)
    return path


def test_mesh_file_is_decomposed_placed_and_cached(tmp_path, monkeypatch, caplog, union_distance):
    path = _l_shape(tmp_path / "ell.obj")
    cache = tmp_path / "cache"
    with caplog.at_level(logging.WARNING, logger="dexvip.sim.objects.meshes"):
        asset = load_object(str(path), coacd_settings=FAST_COACD, cache=cache)
    assert [r.levelno for r in caplog.records] == [logging.WARNING]  # no affordance given: whole surface
    assert "ell.obj" in caplog.records[0].getMessage()
    assert asset.name == "ell" and asset.source == str(path) and asset.affordance_region == "surface"
    assert 2 <= len(asset.pieces) <= MAX_PIECES
    low, high = asset.bounds
    np.testing.assert_allclose(low[2], 0.0, atol=1e-4)
    np.testing.assert_allclose((low[:2] + high[:2]) / 2.0, 0.0, atol=1e-3)
    np.testing.assert_allclose(asset.size, (0.10, 0.03, 0.10), atol=2e-3)
    # the L's inner corner stays empty: the pieces did not fill the concavity
    assert union_distance(np.array([[0.0, 0.0, 0.07]]), asset.pieces)[0] > 0.01
    assert union_distance(asset.affordance_points, asset.pieces).max() < 0.005
    assert len(list(cache.glob("*.npz"))) == 1

    def no_coacd(*args, **kwargs):
        raise AssertionError("CoACD ran although the decomposition is cached")

    monkeypatch.setattr(meshes, "_decompose", no_coacd)
    again = load_object(str(path), coacd_settings=FAST_COACD, cache=cache)
    assert len(again.pieces) == len(asset.pieces)
    for a, b in zip(again.pieces, asset.pieces):
        np.testing.assert_array_equal(a, b)
    # keep_frame: the same pieces where the file has them (the L was drawn around (0.3, -0.2, 0.5))
    kept = load_object(str(path), coacd_settings=FAST_COACD, cache=cache, keep_frame=True)
    file_low = np.asarray(trimesh.load(path, force="mesh").vertices).min(axis=0)
    np.testing.assert_allclose(kept.bounds[0], file_low, atol=1e-3)
    np.testing.assert_allclose(kept.bounds, asset.bounds + (kept.bounds[0] - asset.bounds[0]), atol=1e-9)


def test_unreadable_cache_is_reported_and_recomputed(tmp_path, caplog):
    path = _l_shape(tmp_path / "ell.stl")
    first = load_object(str(path), coacd_settings=FAST_COACD, cache=tmp_path / "c", affordance_vertices=[0, 1, 2])
    (cache_file,) = (tmp_path / "c").glob("*.npz")
    cache_file.write_bytes(b"not a zip file")
    with caplog.at_level(logging.WARNING, logger="dexvip.sim.objects.meshes"):
        again = load_object(str(path), coacd_settings=FAST_COACD, cache=tmp_path / "c", affordance_vertices=[0, 1, 2])
    assert any("unreadable CoACD cache" in r.getMessage() for r in caplog.records)
    assert len(again.pieces) == len(first.pieces)


def test_mesh_cache_defaults_to_dexvip_cache(tmp_path, monkeypatch):
    path = _l_shape(tmp_path / "ell.stl")
    monkeypatch.setenv("DEXVIP_CACHE", str(tmp_path / "home_cache"))
    load_object(str(path), coacd_settings=FAST_COACD, affordance_vertices=[0, 1, 2])
    assert len(list((tmp_path / "home_cache" / "coacd").glob("*.npz"))) == 1


def test_mesh_affordance_from_vertices_and_points_file(tmp_path):
    path = _l_shape(tmp_path / "ell.obj")
    stored = trimesh.load(path, process=False).vertices
    offset = -np.array([(stored[:, 0].min() + stored[:, 0].max()) / 2, (stored[:, 1].min() + stored[:, 1].max()) / 2,
                        stored[:, 2].min()])
    top = np.flatnonzero(stored[:, 2] == stored[:, 2].max())
    by_index = load_object(str(path), coacd_settings=FAST_COACD, cache=tmp_path, affordance_vertices=top)
    assert by_index.affordance_region == "annotated"
    expected = stored[top] + offset
    assert {tuple(p) for p in np.round(by_index.affordance_points, 9)} == {tuple(p) for p in np.round(expected, 9)}
    points_file = tmp_path / "handle.txt"
    np.savetxt(points_file, stored[top])
    by_file = load_object(str(path), coacd_settings=FAST_COACD, cache=tmp_path, affordance_points=str(points_file),
                          scale=2.0)
    np.testing.assert_allclose(by_file.affordance_points[:, 2], 2.0 * 0.10, atol=1e-9)  # scaled, on the top face
    np.testing.assert_allclose(by_file.size, 2.0 * by_index.size, rtol=1e-6)


# ---------------------------------------------------------------------------------------------- bad input


@pytest.fixture
def phone_folder(tmp_path) -> Path:
    """A small valid ContactDB-format folder (the generated phone) with ContactDB-style contact indices."""
    folder = tmp_path / "phone"
    write_folder(dataclasses.replace(library.build("cell_phone_standin"), name="cell_phone"), folder)
    document = json.loads((folder / "object.json").read_text())
    document["affordance"] = {"piece": [0, 0, 0, 0], "vertex": [0, 1, 2, 3]}
    (folder / "object.json").write_text(json.dumps(document))
    return folder


def test_hand_made_contact_folder_loads(phone_folder):
    asset = load_object(str(phone_folder))
    assert asset.affordance_points.shape == (20, 3) and asset.affordance_region == "human_contact"


def _edit(folder: Path, change) -> None:
    document = json.loads((folder / "object.json").read_text())
    change(document)
    (folder / "object.json").write_text(json.dumps(document))


def test_unknown_object_name():
    with pytest.raises(ObjectError, match="unknown object 'spork'"):
        load_object("spork")


def test_missing_path(tmp_path):
    with pytest.raises(ObjectError, match="no such object folder or mesh file .*nothing"):
        load_object(str(tmp_path / "nothing"))
    with pytest.raises(ObjectError, match=r"nothing\.obj not found"):
        load_object(str(tmp_path / "nothing.obj"))


@pytest.mark.parametrize("content", [b"", b"\x00garbage" * 50, b"solid x\nfacet normal 0 0 1\nendsolid\n"])
def test_corrupt_mesh_file(tmp_path, content):
    path = tmp_path / "broken.stl"
    path.write_bytes(content)
    with pytest.raises(ObjectError, match=r"'broken'.*broken\.stl"):
        load_object(str(path))


def test_unsupported_file(tmp_path):
    path = tmp_path / "notes.txt"
    path.write_text("hello")
    with pytest.raises(ObjectError, match=r"notes\.txt"):
        load_object(str(path))


def test_folder_without_object_json(tmp_path):
    (tmp_path / "empty_object").mkdir()
    with pytest.raises(ObjectError, match="empty_object has no object.json"):
        load_object(str(tmp_path / "empty_object"))


def test_object_json_not_json(phone_folder):
    (phone_folder / "object.json").write_text("{ not json")
    with pytest.raises(ObjectError, match=r"phone/object\.json: not valid JSON"):
        load_object(str(phone_folder))


def test_affordance_vertex_out_of_range(phone_folder):
    _edit(phone_folder, lambda d: d["affordance"].update(vertex=[0, 1, 2, 99999]))
    with pytest.raises(ObjectError, match=r"'cell_phone'.*vertex 99999 of piece 0 .*pieces/0\.stl has \d+"):
        load_object(str(phone_folder))


def test_affordance_piece_out_of_range(phone_folder):
    _edit(phone_folder, lambda d: d["affordance"].update(piece=[0, 0, 0, 7]))
    with pytest.raises(ObjectError, match=r"'cell_phone'.*object\.json.*piece 7"):
        load_object(str(phone_folder))


def test_missing_piece_file(phone_folder):
    (phone_folder / "pieces" / "0.stl").unlink()
    with pytest.raises(ObjectError, match=r"'cell_phone'.*pieces/0\.stl not found"):
        load_object(str(phone_folder))


def test_missing_affordance_field(phone_folder):
    _edit(phone_folder, lambda d: d.pop("affordance"))
    with pytest.raises(ObjectError, match=r"'cell_phone'.*affordance"):
        load_object(str(phone_folder))


def test_corrupt_library_asset_is_an_error_not_a_silent_rebuild(tmp_path, monkeypatch):
    for name in ("mug_standin", "mug"):
        kind = "contactdb" if name == "mug" else "generated"
        shutil.copytree(paths.assets_dir() / "objects" / kind / name, tmp_path / "objects" / kind / name)
        (tmp_path / "objects" / kind / name / "pieces" / "3.stl").write_bytes(b"\x00" * 10)
    monkeypatch.setenv("DEXVIP_ASSETS", str(tmp_path))
    for name in ("mug_standin", "mug"):
        with pytest.raises(ObjectError, match=rf"'{name}'.*{name}/pieces/3\.stl"):
            load_object(name)


def test_mesh_vertex_index_out_of_range(tmp_path):
    path = _l_shape(tmp_path / "ell.obj")
    with pytest.raises(ObjectError, match=r"'ell'.*vertex 100000 out of range.*ell\.obj"):
        load_object(str(path), coacd_settings=FAST_COACD, cache=tmp_path, affordance_vertices=[0, 100000])


def test_mesh_points_file_bad_shape(tmp_path):
    path = _l_shape(tmp_path / "ell.obj")
    points_file = tmp_path / "flat.txt"
    np.savetxt(points_file, np.zeros((4, 2)))
    with pytest.raises(ObjectError, match=r"'ell'.*\(N, 3\)"):
        load_object(str(path), coacd_settings=FAST_COACD, cache=tmp_path, affordance_points=str(points_file))


def test_mesh_options_rejected_for_library_names():
    with pytest.raises(ObjectError, match="'mug'.*mesh files only"):
        load_object("mug", scale=2.0)


# ---------------------------------------------------------------------------------------------- paths


def test_paths_honour_environment(tmp_path, monkeypatch):
    assert (paths.repo_root() / "pyproject.toml").is_file()
    monkeypatch.delenv("DEXVIP_ASSETS", raising=False)
    assert paths.assets_dir() == paths.repo_root() / "assets"
    assert paths.conf_dir() == paths.repo_root() / "conf"
    monkeypatch.setenv("DEXVIP_ASSETS", str(tmp_path))
    assert paths.assets_dir() == tmp_path
    monkeypatch.setenv("DEXVIP_CACHE", str(tmp_path / "c"))
    assert paths.cache_dir() == tmp_path / "c"
