"""The tabletop arena: a floor, a table whose top is the z = 0 plane, lights and a third-person camera."""

from __future__ import annotations

import dataclasses

from dm_control import composer, mjcf

TABLE_HALF_WIDTH = 0.45  # m: the table top spans [-0.45, 0.45] in x and y, its top at z = 0
RIM_HEIGHT = 0.04  # m
RIM_THICKNESS = 0.01  # m: half-thickness of the rim boxes centred on the table's edges


@dataclasses.dataclass(frozen=True)
class ContactSolver:
    """MuJoCo's friction model and solver for the whole world: ``cone`` ("pyramidal" or "elliptic"),
    ``impratio`` (frictional to normal constraint impedance; > 1 makes friction stiffer, less slip) and
    ``noslip_iterations`` (the post-solver that removes slip; 0 = off)."""

    cone: str
    impratio: float
    noslip_iterations: int


class TableArena(composer.Arena):
    """A 0.9 m x 0.9 m table (the DAPG relocate table) with its top at z = 0, centred at the world origin, and
    a 4 cm rim along its edges.

    Rendering is set up for speed on CPU: no shadows, no reflections, a small offscreen buffer.
    """

    def _build(self, table_friction: tuple[float, float, float], name: str = "arena"):
        super()._build(name=name)
        # MuJoCo's default; composer's base arena sets 0, which forces every noslip iteration to run.
        self._mjcf_root.option.noslip_tolerance = 1e-6
        # Room for the constraints of a hand wrapped around an object of many convex pieces.
        self._mjcf_root.size.memory = "64M"
        self._mjcf_root.visual.quality.shadowsize = 0
        self._mjcf_root.visual.quality.offsamples = 0
        # Coarser spheres and capsules (MuJoCo: 28 slices x 16 stacks): the hand's collision capsules are most of
        # the triangles the CPU rasteriser draws, and at 64x64 pixels the facets do not show.
        self._mjcf_root.visual.quality.numslices = 12
        self._mjcf_root.visual.quality.numstacks = 6
        getattr(self._mjcf_root.visual, "global").offwidth = 640
        getattr(self._mjcf_root.visual, "global").offheight = 480
        self._mjcf_root.visual.headlight.ambient = (0.4, 0.4, 0.4)
        self._mjcf_root.visual.headlight.diffuse = (0.5, 0.5, 0.5)
        self._mjcf_root.asset.add(
            "texture", name="floor_checker", type="2d", builtin="checker",
            rgb1=(0.2, 0.3, 0.4), rgb2=(0.1, 0.2, 0.3), width=64, height=64,
        )
        floor_material = self._mjcf_root.asset.add(
            "material", name="floor", texture="floor_checker", texrepeat=(8, 8), reflectance=0.0
        )
        table_material = self._mjcf_root.asset.add("material", name="table", rgba=(0.75, 0.7, 0.62, 1.0), reflectance=0.0)
        self._mjcf_root.worldbody.add(
            "geom", name="floor", type="plane", size=(2.0, 2.0, 0.1), pos=(0, 0, -0.75),
            # Only the object can reach the floor (the hand's geoms have conaffinity 0 and the floor contype 0):
            # an object thrown off the table lands there instead of falling forever.
            material=floor_material, contype=0, conaffinity=1,
        )
        self._table = self._mjcf_root.worldbody.add("body", name="table")
        # 20 cm thick: an object pressed into a box past its mid-plane is pushed out of the far side. A light
        # bulb fell through the former 5 cm top once in a training run (at ~1M frames, the hand pressing down).
        self._table_top = self._table.add(
            "geom", name="table_top", type="box", size=(TABLE_HALF_WIDTH, TABLE_HALF_WIDTH, 0.1), pos=(0, 0, -0.1),
            friction=table_friction, material=table_material,
        )
        # A low rim along the table's edges keeps a pushed object on the table: an object that falls to the
        # floor makes the affordance distance (and so R_aff) grow without bound and derails learning.
        half, rim_height, rim_thickness = TABLE_HALF_WIDTH, RIM_HEIGHT, RIM_THICKNESS
        for i, (x, y, sx, sy) in enumerate(
            ((half, 0, rim_thickness, half), (-half, 0, rim_thickness, half), (0, half, half, rim_thickness), (0, -half, half, rim_thickness))
        ):
            self._table.add(
                "geom", name=f"table_rim_{i}", type="box", size=(sx, sy, rim_height / 2), pos=(x, y, rim_height / 2),
                friction=table_friction, material=table_material,
            )
        self._mjcf_root.worldbody.add(
            "light", name="top_light", pos=(0, -0.5, 2.0), dir=(0, 0.25, -1), directional=True, castshadow=False,
            diffuse=(0.6, 0.6, 0.6),
        )
        self._mjcf_root.worldbody.add(
            "camera", name="third_person", pos=(0.75, -0.75, 0.6), xyaxes=(0.707, 0.707, 0, -0.3, 0.3, 0.9), fovy=45
        )

    def set_contact_solver(self, solver: ContactSolver) -> None:
        """Set the world's solver options. Call after attaching the hand: an attached model's ``<option>``
        (the Adroit's, DAPG's ``noslip_iterations`` 20) is merged over the arena's at attach time."""
        self._mjcf_root.option.cone = solver.cone
        self._mjcf_root.option.impratio = solver.impratio
        self._mjcf_root.option.noslip_iterations = solver.noslip_iterations

    @property
    def table_top(self) -> mjcf.Element:
        return self._table_top

    @property
    def table_body(self) -> mjcf.Element:
        return self._table

    @property
    def table_geoms(self) -> list[mjcf.Element]:
        """The table top and its rim: contact with any of them is contact with the table."""
        return [g for g in self._table.find_all("geom") if g.name == "table_top" or g.name.startswith("table_rim")]
