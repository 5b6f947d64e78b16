"""The Adroit hand model as shipped by gymnasium-robotics, flattened for dm_control's ``mjcf``.

The DAPG relocate model (``adroit_relocate.xml``) carries the 30-DoF Adroit: a 24-DoF hand on a 6-DoF arm
(slides ARTx/ARTy/ARTz and hinges ARRx/ARRy/ARRz), 30 position actuators and 21 touch sensors. It is read
from the installed package at run time (Apache-2.0, not copied here). ``mjcf.from_path`` cannot parse its
``<include>`` inside a body, so MuJoCo's own ``MjSpec`` reads it, the relocate scene (table, ball, target,
mocap tracker, ground, lights, cameras) is removed, and the remaining hand is written back as one XML
string with absolute asset directories.
"""

from __future__ import annotations

import functools
import importlib.util
import os

import mujoco

# Bodies, geoms and sites of the relocate scene that are not part of the robot.
_SCENE_BODIES = ("table", "vive_tracker", "Object")
_SCENE_GEOMS = ("ground",)
_SCENE_SITES = ("target",)

ARM_JOINTS = ("ARTx", "ARTy", "ARTz", "ARRx", "ARRy", "ARRz")
HAND_JOINTS = (
    "WRJ1", "WRJ0",
    "FFJ3", "FFJ2", "FFJ1", "FFJ0",
    "MFJ3", "MFJ2", "MFJ1", "MFJ0",
    "RFJ3", "RFJ2", "RFJ1", "RFJ0",
    "LFJ4", "LFJ3", "LFJ2", "LFJ1", "LFJ0",
    "THJ4", "THJ3", "THJ2", "THJ1", "THJ0",
)
JOINTS = ARM_JOINTS + HAND_JOINTS
TOUCH_SITES = tuple(
    f"Tch_{part}"
    for part in (
        "fftip", "mftip", "rftip", "lftip", "thtip",
        "ffmiddle", "mfmiddle", "rfmiddle", "lfmiddle", "thmiddle",
        "ffproximal", "mfproximal", "rfproximal", "lfproximal", "thproximal",
        "ffmetacarpal", "mfmetacarpal", "rfmetacarpal", "lfmetacarpal", "thmetacarpal",
        "palm",
    )
)


def adroit_asset_dir() -> str:
    """Folder of gymnasium-robotics' Adroit assets (``envs/assets/adroit_hand``)."""
    # Located without importing: importing gymnasium_robotics registers every env and prints warnings.
    found = importlib.util.find_spec("gymnasium_robotics")
    if found is None or not found.submodule_search_locations:
        raise RuntimeError("the Adroit model needs the 'gymnasium-robotics' package: pip install gymnasium-robotics")
    return os.path.join(found.submodule_search_locations[0], "envs", "assets", "adroit_hand")


def relocate_xml_path() -> str:
    """Path of the DAPG relocate model inside gymnasium-robotics."""
    return os.path.join(adroit_asset_dir(), "adroit_relocate.xml")


@functools.lru_cache(maxsize=1)
def adroit_hand_xml() -> str:
    """The Adroit arm and hand alone, as one MJCF string with absolute mesh and texture folders.

    The forearm stays where the relocate model puts it (world frame, metres): at (0, -0.7, 0.2), pointing +y
    over a table whose top is the z = 0 plane, palm facing down. All joint angles zero is the open hand.
    """
    spec = mujoco.MjSpec.from_file(relocate_xml_path())
    for name in _SCENE_BODIES:
        spec.delete(spec.body(name))
    for name in _SCENE_GEOMS:
        spec.delete(spec.geom(name))
    for name in _SCENE_SITES:
        spec.delete(spec.site(name))
    for camera in list(spec.cameras):
        spec.delete(camera)
    for light in list(spec.lights):
        spec.delete(light)
    resources = os.path.join(adroit_asset_dir(), "resources")
    spec.meshdir = os.path.join(resources, "meshes")
    spec.texturedir = os.path.join(resources, "textures")
    spec.modelname = "adroit"
    return spec.to_xml()


def adroit_hand_model() -> mujoco.MjModel:
    """The compiled Adroit arm and hand alone (for kinematics: retargeting, forward kinematics)."""
    return mujoco.MjModel.from_xml_string(adroit_hand_xml())
