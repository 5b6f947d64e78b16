import numpy as np
from scipy.spatial.transform import Rotation

from dexvip.priors import keypoints as K


def test_canonicalise_ignores_the_input_frame(sample_hand):
    rng = np.random.default_rng(0)
    hand = sample_hand
    moved = hand @ Rotation.random(random_state=rng).as_matrix().T + np.array([0.3, -1.0, 2.0])
    np.testing.assert_allclose(K.canonicalise(moved), K.canonicalise(hand), atol=1e-12)


def test_palm_frame_is_a_right_handed_rotation_with_fingers_along_z(real_keypoints):
    # The recorded right hand: its knuckles lie ahead of the wrist and its index on the +x side.
    frame = K.palm_frame(real_keypoints[0])
    np.testing.assert_allclose(frame.T @ frame, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(frame), 1.0)
    canonical = K.canonicalise(real_keypoints[0])
    assert canonical[K.MIDDLE_MCP, 2] > 0.05          # knuckles ahead of the wrist
    assert canonical[K.INDEX_MCP, 0] > canonical[K.RING_MCP, 0]  # index on the +x side


def test_mirror_turns_a_left_hand_into_the_right_hand_geometry(sample_hand):
    right = sample_hand
    left = K.mirror(right)  # a left hand, in the same camera
    np.testing.assert_allclose(K.canonicalise(K.mirror(left)), K.canonicalise(right), atol=1e-12)
    # The left hand's own canonical form is the mirror image: index knuckle on the other side of the thumb.
    assert not np.allclose(K.canonicalise(left), K.canonicalise(right), atol=1e-3)


def test_smplx_order_conversion_is_a_permutation_that_maps_named_joints():
    smplx_names = (["wrist"] + [f"{f}{i}" for f in ("index", "middle", "little", "ring", "thumb") for i in (1, 2, 3)]
                   + [f"{f}_tip" for f in ("thumb", "index", "middle", "ring", "little")])
    converted = K.smplx_to_mediapipe(np.array(smplx_names))
    assert sorted(K.SMPLX_TO_MEDIAPIPE) == list(range(21))
    assert list(converted[[1, 4, 5, 8, 13, 17, 20]]) == ["thumb1", "thumb_tip", "index1", "index_tip", "ring1",
                                                         "little1", "little_tip"]


def test_bone_lengths_match_the_tree():
    points = np.zeros((21, 3))
    points[:, 2] = np.arange(21) * 0.01
    lengths = K.bone_lengths(points)
    assert lengths.shape == (20,)
    np.testing.assert_allclose(lengths[K.BONES.index((0, 5))], 0.05)
