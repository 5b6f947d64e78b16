"""Shared fixtures of the hand-pose prior tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
SHARED_DATA = REPO.parent / "shared" / "data"
HUMAN_HAND_DIR = SHARED_DATA / "human_hand"
ASSETS = REPO / "assets" / "priors"


@pytest.fixture(scope="session")
def adroit_hand():
    from dexvip.priors.kinematics import AdroitHand

    return AdroitHand()


@pytest.fixture(scope="session")
def human_hand():
    from dexvip.priors.bank import load_human_hand

    return load_human_hand(ASSETS / "human_hand.json")


@pytest.fixture(scope="session")
def sample_hand(human_hand) -> np.ndarray:
    """A right hand in a medium wrap, from the bundled parametric hand (palm frame, metres)."""
    from dexvip.priors.bank import GRASP_TEMPLATES, hand_keypoints

    return hand_keypoints(human_hand, GRASP_TEMPLATES["medium_wrap"])


@pytest.fixture(scope="session")
def real_keypoints() -> np.ndarray:
    path = HUMAN_HAND_DIR / "keypoints_right.npy"
    if not path.is_file():
        pytest.skip(f"real hand keypoints absent ({path})")
    return np.load(path).astype(np.float64)
