"""The Adroit hand as a composer entity: 30 position actuators, 21 touch sensors, hand points, a forearm camera."""

from __future__ import annotations

import dataclasses

import numpy as np
from dm_control import composer, mjcf

from dexvip.sim import adroit_model

# Ten points on the palmar surface of the hand (Supp. F: "regular points on the surface of the palm and
# fingers"): the palm centre, the five distal phalanges and four middle phalanges. Body-local positions (m)
# sit on the palmar side (-y in every phalanx frame), next to the touch sites of the model.
HAND_POINTS = (
    ("palm", (0.011, -0.012, 0.045)),
    ("ffdistal", (0.0, -0.006, 0.014)),
    ("mfdistal", (0.0, -0.006, 0.014)),
    ("rfdistal", (0.0, -0.006, 0.014)),
    ("lfdistal", (0.0, -0.006, 0.014)),
    ("thdistal", (-0.006, 0.0, 0.016)),
    ("ffmiddle", (0.0, -0.007, 0.012)),
    ("mfmiddle", (0.0, -0.007, 0.012)),
    ("rfmiddle", (0.0, -0.007, 0.012)),
    ("thmiddle", (-0.007, 0.0, 0.012)),
)

WRIST_JOINTS = ("WRJ1", "WRJ0")


@dataclasses.dataclass(frozen=True)
class HandPhysics:
    """Physical parameters of Supp. Table E (friction coefficients are MuJoCo's: sliding, torsional, rolling)."""

    friction: tuple[float, float, float]
    wrist_damping: float
    finger_damping: float


@dataclasses.dataclass(frozen=True)
class EgocentricCameraSpec:
    """A camera fixed to the forearm looking down at the palm's workspace (GRAFF's hand-tracking camera).

    ``pos`` is in the forearm frame (m): x to the hand's left, y up (world z at rest), z along the forearm
    towards the fingers; ``pitch_deg`` is the downward tilt from the forearm axis.
    """

    pos: tuple[float, float, float]
    pitch_deg: float
    fovy_deg: float


class AdroitHand(composer.Entity):
    """The 30-DoF Adroit (24-DoF hand on a 6-DoF arm) of the DAPG relocate model."""

    def _build(self, physics: HandPhysics, camera: EgocentricCameraSpec, name: str = "adroit"):
        self._mjcf_root = mjcf.from_xml_string(adroit_model.adroit_hand_xml())
        self._mjcf_root.model = name
        # Rendering settings belong to the arena; the relocate model's would conflict when attached.
        getattr(self._mjcf_root.visual, "global").offwidth = None
        getattr(self._mjcf_root.visual, "global").offheight = None
        self._mjcf_root.visual.quality.offsamples = None
        # Memory sizes are the arena's too (MuJoCo 3 sizes memory with one attribute, not njmax/nstack).
        for attribute in ("njmax", "nconmax", "nstack"):
            setattr(self._mjcf_root.size, attribute, None)
        self._apply_physics(physics)
        forearm = self._mjcf_root.find("body", "forearm")
        pitch = np.deg2rad(camera.pitch_deg)
        # Camera axes in the forearm frame: right = -x (world +x at rest), up tilted by the pitch.
        self._camera = forearm.add(
            "camera",
            name="egocentric",
            pos=camera.pos,
            xyaxes=(-1.0, 0.0, 0.0, 0.0, np.cos(pitch), np.sin(pitch)),
            fovy=camera.fovy_deg,
        )
        self._hand_point_sites = tuple(
            self._mjcf_root.find("body", body).add("site", name=f"hand_point_{i}", pos=pos, size=(0.004,), group=5)
            for i, (body, pos) in enumerate(HAND_POINTS)
        )
        self._joints = tuple(self._mjcf_root.find("joint", j) for j in adroit_model.JOINTS)
        actuators = {a.joint.name if a.joint is not None else a.name: a for a in self._mjcf_root.find_all("actuator")}
        self._actuators = tuple(actuators[j] for j in adroit_model.JOINTS)
        self._touch_sensors = tuple(
            s for s in self._mjcf_root.find_all("sensor") if s.tag == "touch"
        )
        self._touch_sites = tuple(self._mjcf_root.find("site", s) for s in adroit_model.TOUCH_SITES)

    def _apply_physics(self, physics: HandPhysics) -> None:
        self._mjcf_root.default.geom.friction = physics.friction
        self._mjcf_root.default.joint.damping = physics.finger_damping
        for joint in self._mjcf_root.find_all("joint"):
            if joint.name in WRIST_JOINTS:
                joint.damping = physics.wrist_damping
            elif joint.name in adroit_model.HAND_JOINTS:
                # Joints that set their own damping in the model keep the table's value instead.
                joint.damping = physics.finger_damping
        for geom in self._mjcf_root.find_all("geom"):
            if geom.friction is not None:
                geom.friction = physics.friction

    @property
    def mjcf_model(self):
        return self._mjcf_root

    @property
    def root_body(self) -> mjcf.Element:
        """The forearm, which carries the arm's joints: its subtree is the whole hand."""
        return self._mjcf_root.find("body", "forearm")

    @property
    def joints(self):
        """The 30 joints, in ``adroit_model.JOINTS`` order."""
        return self._joints

    @property
    def actuators(self):
        """The 30 position actuators, in joint order."""
        return self._actuators

    @property
    def touch_sensors(self):
        return self._touch_sensors

    @property
    def touch_sites(self):
        """The 21 touch sites, in ``adroit_model.TOUCH_SITES`` order."""
        return self._touch_sites

    @property
    def hand_point_sites(self):
        return self._hand_point_sites

    @property
    def egocentric_camera(self):
        return self._camera
