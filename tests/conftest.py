"""Shared fixtures: composing the Hydra config, locating the development data, checking for EGL."""

from __future__ import annotations

import copy
import functools
import os

os.environ.setdefault("MUJOCO_GL", "egl")

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from dexvip import paths
from dexvip.config import register_configs

SHARED_DATA = paths.repo_root().parent / "shared" / "data"


def compose_config(*overrides: str):
    """The training config with ``overrides``, as ``python -m dexvip.train`` would compose it: a copy of the
    session's one composition of these overrides (a composition takes a second; a test may change its copy)."""
    return copy.deepcopy(_composed(overrides))


@functools.cache
def _composed(overrides: tuple[str, ...]):
    register_configs()
    with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
        return compose("config", overrides=list(overrides))


@pytest.fixture
def shared_data() -> Path:
    if not SHARED_DATA.is_dir():
        pytest.skip(f"development data not found at {SHARED_DATA}")
    return SHARED_DATA


def egl_available() -> bool:
    try:
        from dm_control import _render

        context = _render.Renderer(max_width=8, max_height=8)
        context.free()
        return True
    except Exception:  # any failure to set up OpenGL means no rendering here
        return False


requires_render = pytest.mark.skipif(not egl_available(), reason="no OpenGL (EGL/OSMesa) context available here")
