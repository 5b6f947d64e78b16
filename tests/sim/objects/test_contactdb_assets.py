"""The 16 real ContactDB objects shipped in assets/objects/contactdb: what they are, where they come from,
and that they behave as objects of the world."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from dexvip.sim.objects import __main__ as cli
from dexvip.sim.objects import library_dir, load_object, object_set
from dexvip.sim.objects.asset import MAX_PIECE_VERTICES, MAX_PIECES, plane_distance
from dexvip.sim.objects.library import CONTACTDB_OBJECTS
from dexvip.sim.objects.loader import CONTACTDB_SUBDIR

SHIPPED = library_dir() / CONTACTDB_SUBDIR
LOADED = {name: load_object(name) for name in CONTACTDB_OBJECTS}
# The handle's side (x of the affordance points' centre) in ContactDB's canonical poses (shared data README).
HANDLE_SIDE = {"mug": +1, "pan": +1, "teapot": -1}


def test_the_contactdb_set_is_the_shipped_real_objects_with_source_and_license():
    assert object_set("contactdb") == CONTACTDB_OBJECTS
    assert set(CONTACTDB_OBJECTS) <= set(object_set("all"))
    assert sorted(p.name for p in SHIPPED.iterdir() if p.is_dir()) == sorted(CONTACTDB_OBJECTS)
    note = (SHIPPED / "SOURCE.md").read_text()
    assert "ContactDB" in note and "github.com/priyankamandikal/graff" in note and "MIT" in note
    for name, asset in LOADED.items():
        assert asset.name == name and asset.affordance_region == "human_contact"
        assert asset.source == str(SHIPPED / name)
    total = sum(p.stat().st_size for p in SHIPPED.rglob("*") if p.is_file())
    assert total < 3_000_000


@pytest.mark.parametrize("name", CONTACTDB_OBJECTS)
def test_rests_on_the_table_in_convex_pieces_with_contacts_on_them(name, union_distance):
    asset = LOADED[name]
    assert asset.bounds[0, 2] == pytest.approx(0.0, abs=1e-6)
    assert (asset.size[:2] <= 0.45).all() and asset.size[2] <= 0.30
    assert 1 <= len(asset.pieces) <= MAX_PIECES
    for vertices in asset.pieces:
        assert 4 <= len(vertices) <= MAX_PIECE_VERTICES
        assert len(ConvexHull(vertices).vertices) == len(vertices)
    points = asset.affordance_points
    assert points.shape == (20, 3) and len(np.unique(points, axis=0)) == 20
    assert union_distance(points, asset.pieces).max() < 0.003
    assert union_distance(points, [asset.pieces[i] for i in asset.region_pieces]).max() < 0.003


@pytest.mark.parametrize("name", sorted(HANDLE_SIDE))
def test_handles_are_where_contactdb_puts_them(name):
    assert np.sign(LOADED[name].affordance_points[:, 0].mean()) == HANDLE_SIDE[name]


@pytest.mark.parametrize("name", CONTACTDB_OBJECTS)
def test_shipped_object_is_the_conversion_of_the_source_folder(name, contactdb_dir):
    """The shipped folder equals GRAFF's port read directly: the same convex pieces up to the STL's float32 (a
    vertex that rounding leaves on a face is no longer a hull vertex, so hulls are compared, not vertex lists),
    the affordance points exactly."""
    source = load_object(str(contactdb_dir / name))
    shipped = LOADED[name]
    np.testing.assert_array_equal(shipped.affordance_points, source.affordance_points)
    assert shipped.region_pieces == source.region_pieces and len(shipped.pieces) == len(source.pieces)
    for ours, theirs in zip(shipped.pieces, source.pieces):
        assert plane_distance(ours, theirs).max() < 1e-6 and plane_distance(theirs, ours).max() < 1e-6
        assert ConvexHull(ours).volume == pytest.approx(ConvexHull(theirs).volume, rel=1e-5)


def test_conversion_command_reproduces_the_shipped_files(contactdb_dir, tmp_path):
    names = ("door_knob", "light_bulb")  # one resting on z = 0, one centred on the origin in the port
    assert cli.main(["import-contactdb", *(str(contactdb_dir / n) for n in names), "--out", str(tmp_path)]) == 0
    for name in names:
        written = sorted(p.relative_to(tmp_path / name) for p in (tmp_path / name).rglob("*") if p.is_file())
        assert written == sorted(p.relative_to(SHIPPED / name) for p in (SHIPPED / name).rglob("*") if p.is_file())
        for relative in written:
            assert (tmp_path / name / relative).read_bytes() == (SHIPPED / name / relative).read_bytes()


@pytest.mark.parametrize("name", CONTACTDB_OBJECTS)
def test_stands_on_a_plane_as_a_free_body(name, settled_free_body):
    """Dropped from 5 mm at the world's 1 kg, the object settles without sinking or spinning away."""
    _, data, lowest = settled_free_body(LOADED[name].pieces)
    assert lowest > -0.002
    assert np.abs(data.qvel).max() < 0.05
