"""Generated objects at rest touch the table through their support pieces only (contacts dominate step cost)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dexvip.sim.objects import library

# MuJoCo makes at most 4 contacts per convex piece lying flat on the table.
CONTACTS_PER_PIECE = 4
# Objects lying down rest on their two ends, the scissors on the blades and both finger loops; the rest on one base.
SUPPORT_PIECES = {
    "flashlight": 2, "hammer": 2, "knife": 2, "ladle": 2, "spatula": 2, "spoon": 2, "toothbrush": 2,
    "toothpaste": 2, "wrench": 2, "scissors": 3,
}
# Every piece that does not carry the object clears the table by at least this much in its rest pose (m).
CLEARANCE = 0.002


@pytest.mark.parametrize("name", library.GENERATED)
def test_rests_on_its_support_pieces_only(name, mujoco_free_body):
    asset = library.build(name)
    model = mujoco_free_body(asset.pieces, drop_height=0.002)
    data = mujoco.MjData(model)
    for _ in range(int(0.5 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    assert np.abs(data.qvel).max() < 0.05  # at rest
    contacts = data.contact[: data.ncon]
    assert all(0 in pair for pair in contacts.geom)  # every contact is with the table (geom 0)
    touching = {int(max(pair)) - 1 for pair in contacts.geom}  # piece i is geom i + 1
    supports = SUPPORT_PIECES.get(library.stands_for(name), 1)
    assert len(touching) <= supports
    assert data.ncon <= CONTACTS_PER_PIECE * supports
    assert data.ncon <= (12 if library.stands_for(name) == "scissors" else 8)
    near_table = {i for i, vertices in enumerate(asset.pieces) if vertices[:, 2].min() < CLEARANCE}
    assert near_table == touching  # no other piece grazes the table
