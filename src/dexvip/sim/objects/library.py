"""The objects of the paper (Sec. 3.2): the 16 real ContactDB objects, shipped in ``assets/objects/contactdb``,
and 27 objects this project builds from convex primitives at real-world size: the 11 others of the paper and a
stand-in for each ContactDB object (``<name>_standin``), shipped in ``assets/objects/generated``.

Sizes are metres. Each builder works in a convenient frame; ``build`` then moves the object so its bounding
box is centred on the origin in x/y and it rests on z = 0 (the OBJECT frame), rounds vertices to float32 (what
the STL files hold) and farthest-point samples 20 affordance points from the labelled region's outer surface.

Conventions shared by all builders:
- canonical upright pose; handles along +x (ContactDB: pan, mug), except the teapot's, which is along -x as in
  the ContactDB teapot; tools lying on the table point along x.
- every object fits a 0.40 m x 0.40 m footprint and is under 0.30 m tall.
- grips are at least 1.5 cm thick, and handles lying on the table are raised a little by the object's shape
  (supports at both ends, a sloped or arched handle) so that fingers can get under or around them.
- objects are statically stable at uniform density (the simulator gives every object 1 kg): the centre of mass
  lies over the support.
- hollow vessels (cup, mug, bowl, jug, pan, saucepan, ladle, wine glass) have walls of 9-14 convex sectors per band.
- an object rests on the table through as few convex pieces as its shape allows (one base piece for anything
  standing, the two ends for most tools lying down): every other piece clears the table by at least
  ``TABLE_CLEARANCE``. MuJoCo makes up to 4 contacts per convex piece touching the table, and those contacts
  dominate the cost of a simulation step.
"""

from __future__ import annotations

import dataclasses
import math
import zlib
from collections.abc import Callable

import numpy as np

from dexvip.sim.objects import shapes
from dexvip.sim.objects.asset import ObjectAsset, ObjectError, affordance_from, convex_piece, exposed_surface_samples

CONTACTDB_OBJECTS = (
    "apple", "cell_phone", "cup", "door_knob", "flashlight", "hammer", "knife", "light_bulb",
    "mouse", "mug", "pan", "scissors", "stapler", "teapot", "toothbrush", "toothpaste",
)
OTHER_OBJECTS = (
    "bottle", "bowl", "jug", "kettle", "ladle", "saucepan", "screwdriver", "spatula", "spoon", "wine_glass", "wrench",
)
# A generated stand-in is named after the ContactDB object it stands for, with this suffix.
STANDIN_SUFFIX = "_standin"
STANDINS = tuple(name + STANDIN_SUFFIX for name in CONTACTDB_OBJECTS)
GENERATED = OTHER_OBJECTS + STANDINS
LIBRARY = CONTACTDB_OBJECTS + GENERATED

SURFACE_SAMPLES = 4000  # candidate points on the region's surface before farthest-point sampling
AFFORDANCE_DECIMALS = 6  # affordance points are stored to the micrometre
# Pieces that do not carry the object at rest start this far above the table (m), so they touch it only when
# the object tips over.
TABLE_CLEARANCE = 0.0025

Y = (0.0, 1.0, 0.0)  # width direction of bars whose path lies in the x-z plane
Z = (0.0, 0.0, 1.0)  # width direction of round bars lying along x: "width" is vertical, "height" along -y

# keep(points, normals) -> bool mask, on surface samples in the builder's frame
SampleFilter = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclasses.dataclass
class Design:
    """An object as built: pieces (vertex sets) tagged with the part they belong to, and its affordance region."""

    region: str
    keep: SampleFilter | None = None
    parts: list[tuple[str, np.ndarray]] = dataclasses.field(default_factory=list)

    def add(self, tag: str, *pieces: np.ndarray) -> None:
        self.parts.extend((tag, np.asarray(piece, float)) for piece in pieces)


def _outer_wall(center_xy=(0.0, 0.0)) -> SampleFilter:
    """Keep samples whose normal points away from the vertical axis through ``center_xy`` (a vessel's outside)."""

    def keep(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
        radial = points[:, :2] - np.asarray(center_xy)
        return np.einsum("ij,ij->i", radial, normals[:, :2]) > 0.3 * np.linalg.norm(radial, axis=1)

    return keep


def _vessel(
    design: Design, tag: str, profile, thickness: float, n_segments: int, base_height: float, n_base: int = 24,
    base_tag: str = "base",
) -> None:
    """Add a vessel of revolution about the z axis: a wall of convex sectors and a solid base carrying it.

    profile: rows (z, outer radius), bottom (z = 0) to top, metres. The wall starts ``TABLE_CLEARANCE`` above
    the table; the base, a frustum from z = 0 to ``base_height`` following the outer profile, is the one piece
    the vessel stands on.
    """
    profile = np.asarray(profile, float)
    heights, radii = profile[:, 0], profile[:, 1]
    bottom = (TABLE_CLEARANCE, np.interp(TABLE_CLEARANCE, heights, radii))
    wall = np.vstack([bottom, profile[heights > TABLE_CLEARANCE]])
    design.add(tag, *shapes.wall_sectors(wall, thickness, n_segments))
    design.add(base_tag, shapes.frustum(radii[0], np.interp(base_height, heights, radii), 0.0, base_height, n=n_base))


_BAR_SIDES, _BAR_EXPONENT = 12, 3.0
# Flat-to-flat thickness of a bar's cross-section over its nominal superellipse height.
_BAR_FLAT = math.pow(math.cos(math.pi / _BAR_SIDES), 2.0 / _BAR_EXPONENT)


def _lying_bar(xs, widths, thicknesses, bottoms) -> list[np.ndarray]:
    """A bar along x with rounded-rectangle cross-sections and a flat underside, one piece per pair of joints.

    Per joint (scalars broadcast): x position, width along y, thickness along z between the flat faces, and the
    height of the flat underside above z = 0.
    """
    xs = np.asarray(xs, float)
    widths, thicknesses, bottoms = (
        np.broadcast_to(np.asarray(v, float), xs.shape) for v in (widths, thicknesses, bottoms)
    )
    path = np.column_stack([xs, np.zeros_like(xs), bottoms + thicknesses / 2.0])
    return shapes.tube(path, Y, widths, thicknesses / _BAR_FLAT, n=_BAR_SIDES, exponent=_BAR_EXPONENT)


# ---------------------------------------------------------------------------------------------- ContactDB classes


def apple() -> Design:
    """Apple, 9 cm wide, 7.8 cm tall (8.8 cm with the stem); the bottom is flattened (r 2.3 cm) so it does not roll."""
    design = Design(region="body")
    design.add("body", shapes.ellipsoid((0.045, 0.045, 0.042), (0.0, 0.0, 0.042), z_min=0.006))
    design.add("stem", shapes.frustum(0.003, 0.0025, 0.078, 0.094, n=8))
    return design


def cell_phone() -> Design:
    """Phone in a case lying screen up: 14.5 x 7.1 cm, 1.6 cm thick (the 1.5 cm minimum for a pinch from above)."""
    design = Design(region="body")
    corners = [(sx * 0.065, sy * 0.028) for sx in (-1, 1) for sy in (-1, 1)]
    design.add("body", np.vstack([shapes.frustum(0.008, 0.008, 0.0, 0.016, n=8, center=c) for c in corners]))
    return design


def cup() -> Design:
    """Tapered drinking cup, open at the top: outer radius 3.4 cm at the base, 4.5 cm at the rim, 12 cm tall."""
    design = Design(region="body", keep=_outer_wall())
    _vessel(design, "body", [(0.0, 0.034), (0.12, 0.045)], 0.005, n_segments=12, base_height=0.006)
    return design


def door_knob() -> Design:
    """Door knob resting on its rosette (r 3.1 cm, 1.2 cm), a neck, and a knob 5.8 cm wide; 8.8 cm tall in all."""
    design = Design(region="knob")
    design.add("base", shapes.frustum(0.031, 0.029, 0.0, 0.012))
    design.add("neck", shapes.frustum(0.011, 0.009, 0.011, 0.048, n=16))
    design.add("knob", shapes.ellipsoid((0.029, 0.029, 0.022), (0.0, 0.0, 0.066), z_min=0.046))
    return design


def flashlight() -> Design:
    """Flashlight lying on its side along x (as GRAFF places it), 20 cm long: barrel 3.8 cm thick, head 5 cm at +x.

    The 16-sided cross-sections have a flat face down, and the whole light is tilted 2 degrees about y so that
    it rests on both the tail of the barrel and the rim of the head, as a real one does.
    """
    design = Design(region="body")
    path = [(-0.10, 0.0, 0.0), (0.045, 0.0, 0.0), (0.07, 0.0, 0.0), (0.10, 0.0, 0.0)]
    diameters = [0.038, 0.038, 0.05, 0.05]
    barrel, flare, head = shapes.tube(path, Z, diameters, diameters, n=16)
    head = np.vstack([flare, head])  # one convex piece (the radius grows, then stays): one support at the head
    button = shapes.box((-0.01, -0.006, 0.017), (0.01, 0.006, 0.0215))
    bottom_drop = 0.5 * (diameters[-1] - diameters[0]) * math.cos(math.pi / 16)
    tilt = -math.atan2(bottom_drop, path[2][0] - path[0][0])  # level the tail and the head's inner rim
    design.add("body", *(shapes.rotate_y(part, tilt) for part in (barrel, button)))
    design.add("head", shapes.rotate_y(head, tilt))
    return design


def hammer() -> Design:
    """Claw hammer lying on its side (as in ContactDB), 26.6 cm long: head across y (12.5 cm) at -x, handle along +x.

    The handle (2.6 cm wide, 2.4 cm thick) is held 7 mm above the table by the 3.4 cm tall head and a flared butt.
    """
    design = Design(region="handle")
    design.add("head", shapes.box((-0.128, -0.055, 0.0), (-0.098, 0.02, 0.034)))
    design.add("claw", np.vstack([shapes.box((-0.128, 0.02, 0.004), (-0.098, 0.021, 0.030)),
                                  shapes.box((-0.119, 0.068, 0.010), (-0.107, 0.07, 0.024))]))
    design.add("handle", *_lying_bar([-0.105, 0.118], 0.026, 0.024, 0.007))
    design.add("handle", *_lying_bar([0.118, 0.138], [0.026, 0.032], [0.024, 0.038], [0.007, 0.0]))
    return design


def knife() -> Design:
    """Kitchen knife lying flat along x: 17 cm blade at -x, 11.5 cm grip at +x, 30.5 cm long.

    The grip is 2.4 cm wide and 1.8 cm thick; a 2.6 cm bolster and butt cap hold it 4 mm above the table and the
    4 mm blade sits at the grip's mid-height.
    """
    design = Design(region="grip")
    blade_outline = [(0.0, 0.012), (0.0, -0.018), (-0.10, -0.015), (-0.15, -0.005), (-0.17, 0.010)]
    design.add("blade", shapes.extrude(blade_outline, 0.011, 0.015))
    design.add("bolster", *_lying_bar([-0.002, 0.018], 0.026, 0.026, 0.0))
    design.add("grip", *_lying_bar([0.018, 0.125], 0.024, 0.018, 0.004))
    design.add("butt", *_lying_bar([0.125, 0.135], 0.026, 0.026, 0.0))
    return design


def light_bulb() -> Design:
    """A19-style bulb standing on its screw base (r 1.35 cm): glass 6 cm wide, 10.1 cm tall."""
    design = Design(region="body")
    design.add("base", shapes.frustum(0.0135, 0.0135, 0.0, 0.025, n=20))
    design.add("neck", shapes.frustum(0.0135, 0.021, 0.024, 0.042, n=20))
    design.add("body", shapes.ellipsoid((0.03, 0.03, 0.033), (0.0, 0.0, 0.068), z_min=0.038))
    return design


def mouse() -> Design:
    """Computer mouse, a flat-bottomed dome 11.6 cm long (x), 6.2 cm wide, 3.6 cm tall, higher at the back (-x)."""
    design = Design(region="body")
    dome = shapes.ellipsoid((0.058, 0.031, 0.036), (0.0, 0.0, 0.0), z_min=0.0)
    dome[:, 2] *= 1.0 - 0.12 * dome[:, 0] / 0.058
    design.add("body", dome)
    return design


def mug() -> Design:
    """Mug: outer radius 4.2 cm, 10 cm tall, 5 mm wall; a D-shaped handle along +x (1.5 x 1.1 cm bar, 3 cm gap)."""
    design = Design(region="handle")
    _vessel(design, "body", [(0.0, 0.042), (0.10, 0.042)], 0.005, n_segments=12, base_height=0.007)
    handle_path = [(0.037, 0.0, 0.083), (0.062, 0.0, 0.085), (0.078, 0.0, 0.067),
                   (0.078, 0.0, 0.037), (0.062, 0.0, 0.019), (0.037, 0.0, 0.021)]
    design.add("handle", *shapes.tube(handle_path, Y, 0.015, 0.011, n=12, exponent=2.5))
    return design


def pan() -> Design:
    """Frying pan: 21 cm across, 4.2 cm deep, flared 5 mm wall; a 17 cm handle along +x rising at 11 degrees.

    The handle (2.6 x 1.6 cm grip) leaves the rim at 3.4 cm and ends 7 cm above the table.
    """
    design = Design(region="handle")
    _vessel(design, "body", [(0.0, 0.088), (0.042, 0.105)], 0.005, n_segments=14, base_height=0.006, n_base=28)
    design.add("neck", *shapes.tube([(0.094, 0.0, 0.034), (0.125, 0.0, 0.040)], Y, [0.018, 0.022], [0.012, 0.014],
                                    n=12, exponent=3.0))
    design.add("handle", *shapes.tube([(0.125, 0.0, 0.040), (0.265, 0.0, 0.067)], Y, [0.022, 0.026], [0.014, 0.016],
                                      n=12, exponent=3.0))
    return design


def scissors() -> Design:
    """Scissors lying flat, closed, along x: blades at -x (11 cm), two finger loops at +x; 20 cm long, 10 cm wide.

    Loops are 1.5 cm thick rings (outer r 2.4 cm, finger hole r 1.5 cm) held 2.5 mm up by a foot (the sector at
    their far end, +x, reaching the table); blades 8 mm thick lie on the table. The scissors rest on the blades
    and the two feet.
    """
    design = Design(region="handle")
    design.add("blade", shapes.extrude([(0.0, 0.011), (-0.11, 0.002), (-0.11, -0.002), (0.0, -0.011)], 0.0, 0.008))
    design.add("pivot", shapes.frustum(0.009, 0.009, TABLE_CLEARANCE, 0.012, n=16))
    for sign in (1.0, -1.0):
        design.add("shank", *shapes.tube([(0.0, 0.006 * sign, 0.008), (0.047, 0.022 * sign, 0.008)], Z, 0.012, 0.009,
                                         n=8, exponent=3.0))
    top = TABLE_CLEARANCE + 0.015
    for sign in (1.0, -1.0):
        center, sectors = (0.065, 0.026 * sign), 6
        offset = -np.pi / sectors  # sector 0 is centred on +x
        foot = shapes.ring_sectors(center, 0.024, 0.015, 0.0, top, sectors, angle_offset=offset)[0]
        raised = shapes.ring_sectors(center, 0.024, 0.015, TABLE_CLEARANCE, top, sectors, angle_offset=offset)[1:]
        design.add("handle", foot, *raised)
    return design


def stapler() -> Design:
    """Desk stapler: 16 x 4 cm base, a top arm sloping from 4.6 cm (back, hinge) to 4 cm (front); the top is held."""
    design = Design(region="top", keep=lambda points, normals: normals[:, 2] > -0.5)
    design.add("base", shapes.box((-0.08, -0.02, 0.0), (0.08, 0.02, 0.012)))
    design.add("hinge", shapes.box((-0.08, -0.017, 0.011), (-0.06, 0.017, 0.043)))
    arm = np.vstack([shapes.box((-0.078, -0.018, 0.012), (-0.077, 0.018, 0.046)),
                     shapes.box((0.070, -0.018, 0.014), (0.072, 0.018, 0.040)),
                     shapes.box((0.078, -0.015, 0.018), (0.079, 0.015, 0.036))])
    design.add("top", arm)
    return design


def teapot() -> Design:
    """Teapot: body 15 cm wide, 11 cm tall with a flat base (r 3.7 cm); spout along +x, handle along -x (ContactDB).

    The handle is a loop of 1.6 x 1.2 cm bar leaving a 3 cm gap to the body; the lid knob tops out at 13 cm.
    """
    design = Design(region="handle")
    design.add("body", shapes.ellipsoid((0.075, 0.075, 0.06), (0.0, 0.0, 0.06), z_min=0.008))
    design.add("lid", shapes.capsule((0.0, 0.0, 0.118), (0.0, 0.0, 0.13), 0.01))
    spout = [(0.05, 0.0, 0.045), (0.095, 0.0, 0.065), (0.128, 0.0, 0.102)]
    design.add("spout", *shapes.tube(spout, Y, [0.032, 0.022, 0.014], [0.032, 0.022, 0.014], n=12))
    handle_path = [(-0.058, 0.0, 0.098), (-0.094, 0.0, 0.104), (-0.116, 0.0, 0.080),
                   (-0.112, 0.0, 0.048), (-0.088, 0.0, 0.030), (-0.062, 0.0, 0.034)]
    design.add("handle", *shapes.tube(handle_path, Y, 0.016, 0.012, n=12, exponent=2.5))
    return design


def toothbrush() -> Design:
    """Toothbrush lying along x, bristles up at -x, 26 cm long: 1.8 x 1.6 cm handle raised 4 mm by head and butt."""
    design = Design(region="handle")
    design.add("head", shapes.box((-0.13, -0.007, 0.0), (-0.10, 0.007, 0.01)))
    design.add("bristles", shapes.box((-0.128, -0.006, 0.0095), (-0.102, 0.006, 0.022)))
    design.add("neck", *shapes.tube([(-0.105, 0.0, 0.0065), (-0.05, 0.0, 0.012)], Y, [0.011, 0.016], [0.008, 0.014],
                                    n=12, exponent=3.0))
    design.add("handle", *_lying_bar([-0.05, 0.12], 0.018, 0.016, 0.004))
    design.add("handle", *_lying_bar([0.12, 0.13], 0.02, 0.024, 0.0))
    return design


def toothpaste() -> Design:
    """Toothpaste tube lying flat along x: round (3.8 x 3.4 cm) at the cap end (+x), crimped flat (5 cm) at -x."""
    design = Design(region="body")
    axis_z = 0.017 * math.cos(math.pi / 16)  # puts the round end's flat underside (16-gon) on the table
    round_end = shapes.section((0.06, 0.0, axis_z), Y, Z, 0.038, 0.034, n=16)
    flat_end = shapes.box((-0.1, -0.025, 0.0), (-0.1, 0.025, 0.004))[[0, 1, 4, 5]]
    design.add("body", np.vstack([round_end, flat_end]))
    design.add("crimp", shapes.box((-0.115, -0.025, 0.0), (-0.099, 0.025, 0.004)))
    design.add("cap", *shapes.tube([(0.059, 0.0, axis_z), (0.08, 0.0, axis_z)], Z, 0.022, 0.022, n=16))
    return design


# ---------------------------------------------------------------------------------------------- other classes


def bottle() -> Design:
    """Water bottle: 6.7 cm wide, 22.5 cm tall; body, shoulder and neck are one convex piece, the cap another."""
    design = Design(region="body", keep=lambda points, normals: points[:, 2] < 0.15)
    profile = [shapes.frustum(0.034, 0.034, 0.0, 0.15), shapes.frustum(0.013, 0.013, 0.19, 0.205)]
    design.add("body", np.vstack(profile))
    design.add("cap", shapes.frustum(0.015, 0.015, 0.2, 0.225, n=16))
    return design


def bowl() -> Design:
    """Bowl: 16 cm across the rim, 6.5 cm deep, curved 5 mm wall (two bands of 10 sectors) on a 4.2 cm base."""
    design = Design(region="body", keep=_outer_wall())
    _vessel(design, "body", [(0.0, 0.042), (0.03, 0.068), (0.065, 0.08)], 0.005, n_segments=10, base_height=0.006)
    return design


def jug() -> Design:
    """Pitcher: 12 cm wide, 17 cm tall, 5 mm wall; spout lip at -x, a tall handle along +x (2 x 1.4 cm bar)."""
    design = Design(region="handle")
    _vessel(design, "body", [(0.0, 0.06), (0.17, 0.052)], 0.005, n_segments=12, base_height=0.006)
    lip = np.vstack([shapes.box((-0.052, -0.022, 0.15), (-0.047, 0.022, 0.17)),
                     shapes.box((-0.075, -0.008, 0.174), (-0.073, 0.008, 0.176))])
    design.add("spout", lip)
    handle_path = [(0.048, 0.0, 0.152), (0.086, 0.0, 0.152), (0.102, 0.0, 0.13),
                   (0.102, 0.0, 0.062), (0.084, 0.0, 0.038), (0.054, 0.0, 0.038)]
    design.add("handle", *shapes.tube(handle_path, Y, 0.02, 0.014, n=12, exponent=2.5))
    return design


def kettle() -> Design:
    """Electric kettle: closed body 17 cm wide at the base, 15 cm tall plus lid; spout at -x, handle along +x."""
    design = Design(region="handle")
    design.add("body", shapes.frustum(0.085, 0.062, 0.0, 0.15, n=28))
    design.add("lid", shapes.ellipsoid((0.062, 0.062, 0.018), (0.0, 0.0, 0.149), z_min=0.149))
    design.add("lid", shapes.capsule((0.0, 0.0, 0.168), (0.0, 0.0, 0.172), 0.01))
    spout = [(-0.065, 0.0, 0.05), (-0.1, 0.0, 0.095), (-0.122, 0.0, 0.128)]
    design.add("spout", *shapes.tube(spout, Y, [0.036, 0.024, 0.016], [0.036, 0.024, 0.016], n=12))
    handle_path = [(0.05, 0.0, 0.162), (0.094, 0.0, 0.168), (0.122, 0.0, 0.142),
                   (0.122, 0.0, 0.072), (0.098, 0.0, 0.048), (0.072, 0.0, 0.046)]
    design.add("handle", *shapes.tube(handle_path, Y, 0.024, 0.018, n=12, exponent=2.5))
    return design


def ladle() -> Design:
    """Ladle, bowl up (9 cm across, 4 cm deep, 4 mm wall) with a 25 cm handle along +x, 34 cm long in all.

    The handle (2 x 1 cm) climbs to 6 cm and ends in a hook that reaches the table, so the grip is raised.
    """
    design = Design(region="handle")
    _vessel(design, "bowl", [(0.0, 0.028), (0.04, 0.045)], 0.004, n_segments=10, base_height=0.005, base_tag="bowl")
    design.add("neck", *shapes.tube([(0.039, 0.0, 0.036), (0.09, 0.0, 0.056)], Y, [0.014, 0.018], [0.008, 0.01],
                                    n=12, exponent=3.0))
    design.add("handle", *shapes.tube([(0.09, 0.0, 0.056), (0.26, 0.0, 0.064)], Y, [0.018, 0.02], 0.01,
                                      n=12, exponent=3.0))
    design.add("hook", *shapes.tube([(0.26, 0.0, 0.064), (0.283, 0.0, 0.05), (0.29, 0.0, 0.00075)], Y, 0.02, 0.01,
                                    n=12, exponent=3.0))
    return design


def saucepan() -> Design:
    """Saucepan: 17 cm wide, 9.5 cm deep, 5 mm wall; a 17 cm handle (2.6 x 2 cm) along +x, rising a little."""
    design = Design(region="handle")
    _vessel(design, "body", [(0.0, 0.085), (0.095, 0.085)], 0.005, n_segments=14, base_height=0.006, n_base=28)
    design.add("neck", *shapes.tube([(0.08, 0.0, 0.082), (0.11, 0.0, 0.086)], Y, [0.02, 0.024], [0.014, 0.018],
                                    n=12, exponent=3.0))
    design.add("handle", *shapes.tube([(0.11, 0.0, 0.086), (0.255, 0.0, 0.102)], Y, [0.024, 0.026], [0.018, 0.02],
                                      n=12, exponent=3.0))
    return design


def screwdriver() -> Design:
    """Screwdriver lying along x: 11 cm handle 3 cm thick at +x (16-sided, flat face down), 11 cm shaft at -x.

    The shaft floats above the table, cantilevered from the handle; the handle's sides leave room for fingers.
    """
    design = Design(region="handle")
    axis_z = 0.015
    design.add("tip", shapes.box((-0.111, -0.0035, axis_z - 0.001), (-0.104, 0.0035, axis_z + 0.001)))
    shaft = shapes.tube([(-0.105, 0.0, axis_z), (0.005, 0.0, axis_z)], Z, 0.007, 0.007, n=8)
    design.add("shaft", *shaft)
    path = [(0.0, 0.0, axis_z), (0.015, 0.0, axis_z), (0.1, 0.0, axis_z), (0.11, 0.0, axis_z)]
    diameters = [0.018, 0.03, 0.03, 0.022]
    # The handle's radius grows, stays, then shrinks along x, so its segments' union is one convex piece.
    design.add("handle", np.vstack(shapes.tube(path, Z, diameters, diameters, n=16, exponent=2.4)))
    return design


def spatula() -> Design:
    """Turner lying blade-down: 9.5 x 8 cm blade (5 mm) at -x, an offset neck, 15 cm handle; 29.5 cm long.

    The 2.4 x 1.6 cm grip is held 1 cm above the table by the neck and a 2.8 cm butt at the end.
    """
    design = Design(region="handle")
    design.add("blade", shapes.extrude([(-0.085, 0.028), (-0.085, -0.028), (-0.17, -0.04), (-0.18, -0.03),
                                        (-0.18, 0.03), (-0.17, 0.04)], 0.0, 0.005))
    design.add("neck", *shapes.tube([(-0.095, 0.0, 0.005), (-0.05, 0.0, 0.018)], Y, [0.02, 0.022], [0.005, 0.014],
                                    n=12, exponent=3.0))
    design.add("handle", *_lying_bar([-0.05, 0.10], 0.024, 0.016, 0.010))
    design.add("handle", *_lying_bar([0.10, 0.115], 0.026, 0.028, 0.0))
    return design


def spoon() -> Design:
    """Serving spoon, bowl up (7 x 4.8 cm, filled flat to the rim), 20 cm arched handle along +x; 23.3 cm long.

    The handle (2 x 0.9 cm) arches to 2.6 cm and its end rests on the table, so the grip is raised 2 cm.
    """
    design = Design(region="handle")
    design.add("bowl", shapes.ellipsoid((0.035, 0.024, 0.012), (0.0, 0.0, 0.012), z_min=0.003, z_max=0.012))
    design.add("neck", *shapes.tube([(0.03, 0.0, 0.009), (0.075, 0.0, 0.026)], Y, [0.011, 0.016], [0.006, 0.008],
                                    n=12, exponent=3.0))
    design.add("handle", *shapes.tube([(0.075, 0.0, 0.026), (0.165, 0.0, 0.026), (0.196, 0.0, 0.0066)], Y,
                                      [0.016, 0.021, 0.02], [0.008, 0.009, 0.009], n=12, exponent=3.0))
    return design


def wine_glass() -> Design:
    """Wine glass: 6.8 cm foot, 8 cm stem (9 mm), tulip bowl 8 cm wide with a 3.5 mm wall; 17.5 cm tall."""
    design = Design(region="bowl", keep=_outer_wall())
    design.add("foot", shapes.frustum(0.034, 0.03, 0.0, 0.005))
    design.add("stem", shapes.frustum(0.0045, 0.0045, 0.004, 0.088, n=12))
    design.add("bowl", shapes.frustum(0.01, 0.033, 0.085, 0.106))
    design.add("bowl", *shapes.wall_sectors([(0.105, 0.033), (0.135, 0.04), (0.175, 0.035)], 0.0035, n_segments=9))
    return design


def wrench() -> Design:
    """Combination wrench lying flat along x, 22 cm: open jaw (1.3 cm gap) at -x, box ring at +x, heads 2 cm thick.

    The 2.2 x 1.3 cm shaft sits at the heads' mid-height, 3.5 mm above the table. The wrench rests on the back of
    the jaw and on the ring's far end (+x); the jaw's prongs and the rest of the ring clear the table by 2.5 mm.
    """
    design = Design(region="handle")
    center_x, radius, gap, throat_x = -0.09, 0.022, 0.0065, -0.088
    angles = np.linspace(0.0, 2.0 * np.pi, 48, endpoint=False)
    rim = np.column_stack([center_x + radius * shapes.cos(angles), radius * shapes.sin(angles)])
    half_chord = np.sqrt(radius**2 - gap**2)  # where the jaw faces y = +-gap meet the head's outline
    for sign in (1.0, -1.0):
        corners = [(center_x - half_chord, sign * gap), (center_x + half_chord, sign * gap)]
        design.add("jaw", shapes.extrude(np.vstack([rim[sign * rim[:, 1] > gap], corners]), TABLE_CLEARANCE, 0.02))
    back_corners = [(throat_x, gap), (throat_x, -gap), (center_x + half_chord, gap), (center_x + half_chord, -gap)]
    back = rim[(rim[:, 0] > throat_x) & (np.abs(rim[:, 1]) <= gap)]
    design.add("jaw", shapes.extrude(np.vstack([back, back_corners]), 0.0, 0.02))
    design.add("handle", *_lying_bar([-0.072, 0.074], 0.022, 0.013, 0.0035))
    sectors = 8
    offset = -np.pi / sectors  # sector 0 is centred on +x
    foot = shapes.ring_sectors((0.09, 0.0), 0.021, 0.012, 0.0, 0.02, sectors, angle_offset=offset)[0]
    raised = shapes.ring_sectors((0.09, 0.0), 0.021, 0.012, TABLE_CLEARANCE, 0.02, sectors, angle_offset=offset)[1:]
    design.add("ring", foot, *raised)
    return design


_BUILDERS: dict[str, Callable[[], Design]] = {name: globals()[name] for name in CONTACTDB_OBJECTS + OTHER_OBJECTS}


def stands_for(name: str) -> str:
    """The object a library name stands for: ``cup`` for the stand-in ``cup_standin``, else the name itself
    (a stand-in shares its object's hand-pose prior)."""
    base = name.removesuffix(STANDIN_SUFFIX)
    return base if name in STANDINS else name


def build(name: str) -> ObjectAsset:
    """Build generated library object ``name`` in its object frame (centred in x/y, resting on z = 0)."""
    if name not in GENERATED:
        raise ObjectError(f"'{name}' is not a generated library object (generated: {', '.join(GENERATED)})")
    builder = stands_for(name)
    design = _BUILDERS[builder]()
    stacked = np.concatenate([points for _, points in design.parts])
    low, high = stacked.min(axis=0), stacked.max(axis=0)
    offset = np.array([-(low[0] + high[0]) / 2.0, -(low[1] + high[1]) / 2.0, -low[2]])
    pieces = tuple(
        convex_piece((points + offset).astype(np.float32).astype(np.float64), f"object '{name}' piece {i} ({tag})")
        for i, (tag, points) in enumerate(design.parts)
    )
    region = tuple(i for i, (tag, _) in enumerate(design.parts) if tag == design.region)
    samples, normals = exposed_surface_samples(pieces, region, SURFACE_SAMPLES, seed=zlib.crc32(builder.encode()))
    if design.keep is not None:
        keep = design.keep(samples - offset, normals)
        samples = samples[keep]
    points = np.round(affordance_from(samples, f"object '{name}'"), AFFORDANCE_DECIMALS)
    return ObjectAsset(
        name=name, pieces=pieces, affordance_points=points, affordance_region=design.region,
        source="generated", region_pieces=region,
    )


# The three real objects the oracle's rules alone lifted most reliably (results/oracle/README.md); the
# quickstart has not learned on them within its budget (results/quickstart_learning.md).
QUICK_CONTACTDB = ("door_knob", "apple", "cup")

OBJECT_SETS: dict[str, tuple[str, ...]] = {
    "all": CONTACTDB_OBJECTS + OTHER_OBJECTS,
    "contactdb": CONTACTDB_OBJECTS,
    "others": OTHER_OBJECTS,
    "standins": STANDINS,
    "generated": GENERATED,
    # The quickstart's objects: three stand-ins on which it learns within its budget (results/quickstart_learning.md).
    "quick": ("cup_standin", "door_knob_standin", "light_bulb_standin"),
    "quick_contactdb": QUICK_CONTACTDB,
    # The ContactDB objects outside quick_contactdb: objects a policy trained on either quick set never saw.
    "heldout_contactdb": tuple(name for name in CONTACTDB_OBJECTS if name not in QUICK_CONTACTDB),
    "smoke": ("mug_standin",),
}


def object_set(name: str) -> tuple[str, ...]:
    """Library object names of a named set: all (27: contactdb + others), contactdb (16 real), others (11),
    standins (16), generated (27: others + standins), quick (3 stand-ins), quick_contactdb (3 real),
    heldout_contactdb (the other 13 real), smoke (1)."""
    if name not in OBJECT_SETS:
        raise ObjectError(f"unknown object set '{name}' (known: {', '.join(OBJECT_SETS)})")
    return OBJECT_SETS[name]
