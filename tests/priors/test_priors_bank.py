import numpy as np
import pytest
from conftest import ASSETS

from dexvip.priors.bank import (
    GRASP_TEMPLATES,
    OBJECT_GRASPS,
    OBJECTS,
    BankOptions,
    generate_bank,
    hand_keypoints,
    load_human_hand,
    measure_hand,
)
from dexvip.priors.keypoints import BONES, FINGER_CHAINS, bone_lengths
from dexvip.priors.records import load_records

OPTIONS = BankOptions(samples_per_object=26, outlier_fraction=0.2, angle_noise_deg=5.0, size_spread=0.08,
                      keypoint_noise_m=0.0005, seed=0)


def test_bank_is_deterministic_and_labelled(human_hand):
    records, metadata = generate_bank(human_hand, OPTIONS, ("mug", "apple"))
    again, _ = generate_bank(human_hand, OPTIONS, ("apple", "mug"))
    other, _ = generate_bank(human_hand, BankOptions(**{**OPTIONS.__dict__, "seed": 1}), ("mug", "apple"))
    by_source = {r.source: r.keypoints for r in again}
    for record in records:  # an object's samples do not depend on which other objects are generated
        np.testing.assert_array_equal(record.keypoints, by_source[record.source])
    assert not np.allclose(records[0].keypoints, other[0].keypoints)
    assert metadata["synthetic"] is True and metadata["grasp_types"] == {"mug": "small_wrap", "apple": "spherical"}
    assert all(len(indices) == 5 for indices in metadata["outliers"].values())  # ~20% of 26


def test_bundled_bank_matches_the_generator(human_hand):
    bank = load_records(ASSETS / "pose_bank.npz")
    assert bank.metadata["synthetic"] is True and bank.metadata["generator"] == OPTIONS.__dict__
    grouped = bank.by_object()
    assert list(grouped) == list(OBJECTS) and all(len(group) == 26 for group in grouped.values())
    regenerated, _ = generate_bank(human_hand, OPTIONS, ("teapot",))
    np.testing.assert_allclose(grouped["teapot"][3].keypoints, regenerated[3].keypoints, atol=1e-6)


def test_parametric_hand_keeps_the_measured_bone_lengths(human_hand):
    for grasp in GRASP_TEMPLATES.values():
        points = hand_keypoints(human_hand, grasp, scale=1.1)
        lengths = bone_lengths(points)
        for (parent, child), length in zip(BONES, lengths):
            if parent != 0:  # finger bones; palm bones follow the measured palm layout
                name = next(n for n in human_hand.bone_lengths if n.endswith(f"-{_name(child)}"))
                assert length == pytest.approx(1.1 * human_hand.bone_lengths[name], rel=1e-9)
    assert set(OBJECT_GRASPS) == set(OBJECTS)


def _name(index):
    from dexvip.priors.keypoints import KEYPOINT_NAMES

    return KEYPOINT_NAMES[index]


def test_grasp_types_close_the_hand_as_expected(human_hand):
    def tip_to_palm(grasp):
        points = hand_keypoints(human_hand, GRASP_TEMPLATES[grasp])
        return np.mean([np.linalg.norm(points[FINGER_CHAINS[f][3]] - points[FINGER_CHAINS[f][0]])
                        for f in ("index", "middle", "ring", "little")])
    assert tip_to_palm("small_wrap") < tip_to_palm("large_wrap") < tip_to_palm("loose_fist")


def test_measured_hand_matches_the_bundled_measurement(real_keypoints):
    measured = measure_hand(real_keypoints, "keypoints_right.npy").to_json()
    bundled = load_human_hand(ASSETS / "human_hand.json").to_json()
    assert measured == bundled
