"""Noise transforms (Supp. A) on a small deterministic fake env with the dexvip observation keys."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs import Compose, EnvBase, TransformedEnv
from torchrl.envs.utils import check_env_specs

from dexvip.envs.noise import (
    ActuationNoise,
    NoiseConfigError,
    NoiseRamp,
    PerceptionNoise,
    ProprioceptiveNoise,
    TrackingNoise,
    hand_affordance_distances,
    make_noise_transforms,
)

IMAGE = 8


class FakeGraspEnv(EnvBase):
    """Deterministic env with the dexvip keys; observations depend only on the step count ``t``.

    Affordance points move by 2 mm per step so that a frozen tracker is visible; ``applied_action`` echoes the
    action the env received. The rgb image has a black, a white and a mid-grey channel to exercise clipping.
    """

    def __init__(self, batch_size=()):
        super().__init__(batch_size=torch.Size(batch_size))
        b = self.batch_size
        self.observation_spec = Composite(
            joint_pos=Unbounded((*b, 30)),
            joint_vel=Unbounded((*b, 30)),
            touch=Bounded(0.0, 1.0, (*b, 21)),
            hand_points=Unbounded((*b, 10, 3)),
            aff_points=Bounded(-2.0, 2.0, (*b, 20, 3)),
            hand_aff_dist=Unbounded((*b, 200)),
            rgb=Bounded(0, 255, (*b, 3, IMAGE, IMAGE), dtype=torch.uint8),
            depth=Unbounded((*b, 1, IMAGE, IMAGE)),
            aff_map=Bounded(0.0, 1.0, (*b, 1, IMAGE, IMAGE)),
            applied_action=Bounded(-1.0, 1.0, (*b, 30)),
            shape=b,
        )
        self.action_spec = Bounded(-1.0, 1.0, (*b, 30))
        self.reward_spec = Unbounded((*b, 1))
        self._t = torch.zeros(b, dtype=torch.long)

    def _observation(self, applied_action: torch.Tensor) -> TensorDict:
        b = self.batch_size
        t = self._t.float()[..., None]
        hand = torch.linspace(-0.1, 0.1, 30).reshape(10, 3) + 0.001 * t[..., None]
        aff = torch.linspace(0.0, 0.2, 60).reshape(20, 3) + 0.002 * t[..., None]
        rgb = torch.stack(
            [torch.zeros(IMAGE, IMAGE), torch.full((IMAGE, IMAGE), 255.0), torch.full((IMAGE, IMAGE), 128.0)]
        ).to(torch.uint8)
        return TensorDict(
            joint_pos=0.1 * t + torch.linspace(-1.0, 1.0, 30),
            joint_vel=torch.full((*b, 30), 0.1),
            touch=torch.zeros(*b, 21),
            hand_points=hand,
            aff_points=aff,
            hand_aff_dist=hand_affordance_distances(hand, aff),
            rgb=rgb.expand(*b, 3, IMAGE, IMAGE).clone(),
            depth=torch.full((*b, 1, IMAGE, IMAGE), 0.5),
            aff_map=torch.zeros(*b, 1, IMAGE, IMAGE),
            applied_action=applied_action,
            done=torch.zeros(*b, 1, dtype=torch.bool),
            terminated=torch.zeros(*b, 1, dtype=torch.bool),
            batch_size=b,
        )

    def _reset(self, tensordict, **kwargs):
        reset = None if tensordict is None else tensordict.get("_reset", None)
        if reset is None:
            self._t = torch.zeros_like(self._t)
        else:
            self._t = torch.where(reset.reshape(self.batch_size), 0, self._t)
        return self._observation(torch.zeros(*self.batch_size, 30))

    def _step(self, tensordict):
        self._t = self._t + 1
        out = self._observation(tensordict["action"])
        out.set("reward", torch.zeros(*self.batch_size, 1))
        return out

    def _set_seed(self, seed):
        """Deterministic dynamics: nothing to seed."""


def constant_policy(value: float):
    def policy(td):
        td.set("action", torch.full((*td.batch_size, 30), value))
        return td

    return policy


def rollout(env, steps, value=0.0):
    return env.rollout(steps, policy=constant_policy(value), break_when_any_done=False)


def clean_rollout(batch_size, steps, value=0.0):
    return rollout(FakeGraspEnv(batch_size), steps, value)


def test_proprioceptive_noise_std_and_reset_obs():
    torch.manual_seed(0)
    env = TransformedEnv(FakeGraspEnv((64,)), ProprioceptiveNoise(0.01))
    noisy, clean = rollout(env, 20), clean_rollout((64,), 20)
    for key in ("joint_pos", "joint_vel"):
        diff = noisy[key] - clean[key]
        assert diff.std().item() == pytest.approx(0.01, rel=0.03)
        assert abs(diff.mean().item()) < 4 * 0.01 / diff.numel() ** 0.5
        # The reset observation (t = 0) is noisy too.
        assert (diff[:, 0] != 0).all()
    assert torch.equal(noisy["touch"], clean["touch"])


def test_actuation_noise_std_clipping_and_clean_action_kept():
    torch.manual_seed(0)
    env = TransformedEnv(FakeGraspEnv((64,)), ActuationNoise(0.1))
    data = rollout(env, 20, value=0.5)
    applied = data["next", "applied_action"]
    assert (applied - 0.5).std().item() == pytest.approx(0.1, rel=0.03)
    assert abs((applied - 0.5).mean().item()) < 4 * 0.1 / applied.numel() ** 0.5
    # The collected action is the policy's, not the noisy one.
    assert (data["action"] == 0.5).all()

    near_bound = rollout(env, 20, value=0.99)["next", "applied_action"]
    assert near_bound.max().item() == 1.0
    # P(0.99 + 0.1 z >= 1) = P(z >= 0.1)
    clipped_share = 1 - torch.special.ndtr(torch.tensor(0.1)).item()
    assert (near_bound == 1.0).float().mean().item() == pytest.approx(clipped_share, abs=0.03)
    assert near_bound.min().item() >= -1.0


def test_perception_noise_integer_bounded_clipped():
    torch.manual_seed(0)
    env = TransformedEnv(FakeGraspEnv((16,)), PerceptionNoise(5))
    rgb = rollout(env, 10)["next", "rgb"]
    assert rgb.dtype == torch.uint8
    black, white, grey = (rgb[..., c, :, :].long() for c in range(3))
    assert black.min() == 0 and black.max() == 5
    assert white.min() == 250 and white.max() == 255
    grey_noise = grey - 128
    assert set(grey_noise.unique().tolist()) == set(range(-5, 6))
    # Uniform on 11 integers: variance (11^2 - 1) / 12 = 10.
    assert grey_noise.float().var().item() == pytest.approx(10.0, rel=0.05)
    # Clipping piles the mass at the bound: P(black == 0) = 6/11.
    assert (black == 0).float().mean().item() == pytest.approx(6 / 11, abs=0.02)


def test_perception_noise_rejects_float_images():
    with pytest.raises(NoiseConfigError, match="uint8"):
        PerceptionNoise(5)._apply_transform(torch.zeros(3, 4, 4))


def test_tracking_gaussian_noise_reaches_distances():
    torch.manual_seed(0)
    env = TransformedEnv(FakeGraspEnv((32,)), TrackingNoise(std=0.01, freeze_frames=20, freeze_prob=0.0))
    noisy, clean = rollout(env, 20), clean_rollout((32,), 20)
    diff = noisy["next", "aff_points"] - clean["next", "aff_points"]
    assert diff.std().item() == pytest.approx(0.01, rel=0.03)
    assert abs(diff.mean().item()) < 4 * 0.01 / diff.numel() ** 0.5
    expected = hand_affordance_distances(noisy["next", "hand_points"], noisy["next", "aff_points"])
    torch.testing.assert_close(noisy["next", "hand_aff_dist"], expected)
    assert not torch.allclose(noisy["next", "hand_aff_dist"], clean["next", "hand_aff_dist"], atol=1e-3)
    # Row-major layout: entry i * 20 + j is hand point i to affordance point j.
    hand, aff = noisy["next", "hand_points"][0, 0], noisy["next", "aff_points"][0, 0]
    assert noisy["next", "hand_aff_dist"][0, 0, 3 * 20 + 7].item() == pytest.approx((hand[3] - aff[7]).norm().item())


def emitted_points(data):
    """Affordance points emitted at reset then at every step: (batch, steps + 1, 20, 3)."""
    return torch.cat([data["aff_points"][:, :1], data["next", "aff_points"]], dim=1)


def run_lengths(points):
    """Lengths of the runs of identical consecutive values along dim 0 of ``points`` (steps, 20, 3)."""
    same = (points[1:] == points[:-1]).flatten(1).all(-1).tolist()
    lengths, current = [], 1
    for s in same:
        if s:
            current += 1
        else:
            lengths.append(current)
            current = 1
    return lengths  # the last, possibly unfinished, run is left out


def test_freeze_holds_exactly_freeze_frames_then_releases():
    torch.manual_seed(0)
    env = TransformedEnv(FakeGraspEnv((2,)), TrackingNoise(std=0.01, freeze_frames=20, freeze_prob=1.0))
    points = emitted_points(rollout(env, 50))
    for b in range(2):
        # Every fresh value is held for 20 more frames: runs of 21 identical values.
        assert run_lengths(points[b]) == [21, 21]
        assert not torch.equal(points[b, 20], points[b, 21])


def test_freeze_runs_and_frozen_fraction_at_random_starts():
    torch.manual_seed(0)
    p, frames = 0.05, 20
    env = TransformedEnv(FakeGraspEnv((32,)), TrackingNoise(std=0.01, freeze_frames=frames, freeze_prob=p))
    points = emitted_points(rollout(env, 300))
    lengths = [n for b in range(32) for n in run_lengths(points[b])]
    assert set(lengths) == {1, frames + 1}
    frozen = sum(n - 1 for n in lengths) / sum(lengths)
    assert frozen == pytest.approx(p * frames / (1 + p * frames), abs=0.04)


def test_tracking_state_resets_per_env():
    torch.manual_seed(0)
    env = TransformedEnv(FakeGraspEnv((2,)), TrackingNoise(std=0.01, freeze_frames=20, freeze_prob=1.0))
    td = env.reset()
    held = td["aff_points"].clone()
    for _ in range(5):
        td = env.step_mdp(env.step(constant_policy(0.0)(td)))
    assert torch.equal(td["aff_points"], held)  # both envs frozen on their reset value
    td["_reset"] = torch.tensor([[True], [False]])
    td = env.reset(td)
    assert not torch.equal(td["aff_points"][0], held[0])  # env 0: fresh value at reset
    assert torch.equal(td["aff_points"][1], held[1])  # env 1: still frozen
    for _ in range(15):
        td = env.step_mdp(env.step(constant_policy(0.0)(td)))
    assert torch.equal(td["aff_points"][1], held[1])  # env 1 frozen for its 20th frame
    td = env.step_mdp(env.step(constant_policy(0.0)(td)))
    assert not torch.equal(td["aff_points"][1], held[1])  # env 1 released after 20 frames


HEAVY = SimpleNamespace(
    proprio_std=0.01, action_std=0.05, pixel_amplitude=5, tracking_std=0.01, freeze_frames=20, freeze_prob=0.01
)


def heavy_env(batch_size):
    return TransformedEnv(FakeGraspEnv(batch_size), Compose(*make_noise_transforms(HEAVY, "visual")))


def test_same_seed_same_noise():
    def noisy_rollout(seed):
        torch.manual_seed(seed)
        return rollout(heavy_env((4,)), 60, value=0.9)

    first, second, other = noisy_rollout(1), noisy_rollout(1), noisy_rollout(2)
    assert (first == second).all()
    for key in ("joint_pos", "rgb", "aff_points", "hand_aff_dist", "applied_action"):
        assert not torch.equal(first["next", key], other["next", key])


@pytest.mark.parametrize("batch_size", [(), (4,)])
def test_check_env_specs_with_all_noise(batch_size):
    env = heavy_env(batch_size)
    check_env_specs(env, seed=0)
    # Additive noise can leave the base env's bounds: the noisy keys become unbounded.
    assert isinstance(env.observation_spec["aff_points"], Unbounded)
    assert isinstance(env.observation_spec["rgb"], Bounded)


def test_make_noise_transforms():
    visual = make_noise_transforms(HEAVY, "visual")
    assert [type(t) for t in visual] == [ProprioceptiveNoise, ActuationNoise, PerceptionNoise, TrackingNoise]
    tracking = visual[-1]
    assert (tracking.std, tracking.freeze_frames, tracking.freeze_prob) == (0.01, 20, 0.01)
    assert PerceptionNoise not in [type(t) for t in make_noise_transforms(HEAVY, "state")]
    none = SimpleNamespace(
        proprio_std=0.0, action_std=None, pixel_amplitude=0, tracking_std=0.0, freeze_frames=20, freeze_prob=0.0
    )
    assert make_noise_transforms(none, "visual") == []
    freeze_only = SimpleNamespace(**{**vars(none), "freeze_prob": 0.01})
    (only,) = make_noise_transforms(freeze_only, "state")
    assert (only.std, only.freeze_frames, only.freeze_prob) == (0.0, 20, 0.01)
    with pytest.raises(NoiseConfigError, match="obs"):
        make_noise_transforms(HEAVY, "pixels")
    with pytest.raises(NoiseConfigError, match="freeze_prob"):
        make_noise_transforms(SimpleNamespace(**{**vars(HEAVY), "freeze_prob": 1.5}), "state")


def test_the_ramp_scales_every_source_from_zero_to_full_over_its_frames():
    torch.manual_seed(0)
    ramped = SimpleNamespace(**{**vars(HEAVY), "freeze_prob": 0.0, "ramp_frames": [64 * 10, 64 * 30]})
    transforms = make_noise_transforms(ramped, "visual", frames_per_step=64)
    ramp = transforms[0]
    assert isinstance(ramp, NoiseRamp) and all(t.ramp_scale == 0.0 for t in transforms[1:])
    env = TransformedEnv(FakeGraspEnv((64,)), Compose(*transforms))
    noisy, clean = rollout(env, 40, value=0.5), clean_rollout((64,), 40, value=0.5)
    next_noisy, next_clean = noisy["next"], clean["next"]
    # Step k's next observation is noised at scale clip((k + 1 - 10) / 20, 0, 1).
    for key, std in (("joint_pos", 0.01), ("aff_points", 0.01)):
        diff = next_noisy[key] - next_clean[key]
        assert torch.equal(diff[:, :9], torch.zeros_like(diff[:, :9])), key
        assert diff[:, 19].std().item() == pytest.approx(0.5 * std, rel=0.15), key
        assert diff[:, 30:].std().item() == pytest.approx(std, rel=0.05), key
    applied = next_noisy["applied_action"] - 0.5
    assert applied[:, 30:].std().item() == pytest.approx(0.05, rel=0.05)
    assert (next_noisy["rgb"][:, :9] == next_clean["rgb"][:, :9]).all()
    assert ramp.frames == 64 * 40 and ramp.scale == 1.0
    # The step count is in the state dict: a resumed run continues the ramp.
    assert int(env.transform.state_dict()["transforms.0.steps"]) == 40


def test_without_training_frames_there_is_no_ramp_and_a_bad_ramp_is_named():
    ramped = SimpleNamespace(**{**vars(HEAVY), "ramp_frames": [100, 200]})
    assert not any(isinstance(t, NoiseRamp) for t in make_noise_transforms(ramped, "state"))
    with pytest.raises(NoiseConfigError, match="noise.ramp_frames"):
        make_noise_transforms(SimpleNamespace(**{**vars(HEAVY), "ramp_frames": [200, 100]}), "state", frames_per_step=1)


def test_a_source_at_zero_scale_changes_nothing_and_draws_nothing():
    # Before the ramp starts the noisy env is the clean one, and the random stream is untouched, so the
    # policy's samples (drawn from the same stream) are those of the noise-free run.
    ramped = SimpleNamespace(**{**vars(HEAVY), "ramp_frames": [64 * 1000, 64 * 2000]})
    env = TransformedEnv(FakeGraspEnv((64,)), Compose(*make_noise_transforms(ramped, "visual", frames_per_step=64)))
    torch.manual_seed(0)
    before = torch.get_rng_state()
    noisy = rollout(env, 30, value=0.5)
    assert torch.equal(torch.get_rng_state(), before)
    clean = clean_rollout((64,), 30, value=0.5)
    for key in clean.keys(True, True):
        assert torch.equal(noisy[key], clean[key]), key
    assert (noisy["next", "noise_scale"] == 0).all()


def grasp_steps(ramp, grasped, done):
    """One step of ``ramp`` for a batch of worlds with these ``grasped`` and ``done`` flags."""
    n = len(grasped)
    nxt = TensorDict(grasped=torch.tensor(grasped).reshape(n, 1), done=torch.tensor(done).reshape(n, 1), batch_size=[n])
    return ramp._step(None, nxt)


def test_the_success_ramp_opens_as_training_success_rises_and_never_closes():
    from dexvip.envs.noise import SuccessNoiseRamp

    ramp = SuccessNoiseRamp(low=0.2, high=0.6, episodes=4, window=3)
    # Two worlds, 5-step episodes: world 0 grasped at the last 3 steps (a success), world 1 at the last 2.
    def episode():
        for t in range(5):
            out = grasp_steps(ramp, [t >= 2, t >= 3], [t == 4, t == 4])
        return out

    rate, rates, levels = 0.0, [], []
    for _ in range(3):
        out = episode()
        for success in (1.0, 0.0):
            rate += (success - rate) / 4
        rates.append(rate)
        assert float(ramp.success_rate) == pytest.approx(rate)
        levels.append(ramp.scale)
        assert torch.equal(out["noise_scale"], torch.full((2, 1), ramp.scale))
    # The mean over episodes after 1, 2, 3 episode pairs: 0.19, 0.29, 0.35; the noise rises from low = 0.2.
    assert rates == pytest.approx([0.1875, 0.29296875, 0.3522949], abs=1e-6)
    assert levels == pytest.approx([0.0, (rates[1] - 0.2) / 0.4, (rates[2] - 0.2) / 0.4])
    # Failures lower the success rate but not the noise.
    for t in range(5):
        grasp_steps(ramp, [False, False], [t == 4, t == 4])
    assert float(ramp.success_rate) < rate and ramp.scale == levels[-1]
    # Steady success takes it to full noise; the state dict carries it into a resumed run.
    for _ in range(10):
        for t in range(5):
            grasp_steps(ramp, [True, True], [t == 4, t == 4])
    assert ramp.scale == 1.0
    resumed = SuccessNoiseRamp(low=0.2, high=0.6, episodes=4, window=3)
    resumed.load_state_dict(ramp.state_dict())
    assert resumed.scale == 1.0 and float(resumed.success_rate) == float(ramp.success_rate)


def test_the_ramp_of_every_object_waits_for_the_least_grasped_object():
    from dexvip.envs.noise import SuccessNoiseRamp

    ramp = SuccessNoiseRamp(low=0.2, high=0.6, episodes=2, window=1, objects=3)

    def episode(grasped, objects):
        # One-step episodes of three worlds on ``objects``.
        n = len(objects)
        out = ramp._step(None, TensorDict(grasped=torch.tensor(grasped).reshape(n, 1), done=torch.ones(n, 1, dtype=torch.bool),
                                          object_index=torch.tensor(objects).reshape(n, 1), batch_size=[n]))
        return out["noise_scale"]

    # Objects 0 and 1 always grasped, object 2 never: the overall rate is 2/3, the noise stays off.
    for _ in range(6):
        assert torch.equal(episode([True, True, False], [0, 1, 2]), torch.zeros(3, 1))
    assert ramp.success_rate.tolist() == pytest.approx([1 - 0.5**6, 1 - 0.5**6, 0.0])
    # Object 2 grasped once: its rate 0.5, the lowest of the three, opens the noise to (0.5 - 0.2) / 0.4.
    assert float(episode([True, True, True], [2, 0, 1])[0]) == pytest.approx(0.75)
    resumed = SuccessNoiseRamp(low=0.2, high=0.6, episodes=2, window=1, objects=3)
    resumed.load_state_dict(ramp.state_dict())
    assert resumed.scale == ramp.scale and torch.equal(resumed.success_rate, ramp.success_rate)


def test_the_deadline_brings_the_noise_to_a_policy_that_never_grasps_and_not_before_its_frames():
    from dexvip.envs.noise import SuccessNoiseRamp

    gated = SimpleNamespace(**{**vars(HEAVY), "ramp_success": [0.1, 0.3], "ramp_success_episodes": 4,
                               "ramp_success_deadline": [4 * 10, 4 * 30]})
    ramp = make_noise_transforms(gated, "state", frames_per_step=4, success_window=1)[0]
    assert isinstance(ramp, SuccessNoiseRamp)
    # Never grasped: the success alone would keep it at 0; the frames bring it 0 to step 10, 1 from step 30.
    scales = [float(grasp_steps(ramp, [False] * 4, [t % 5 == 4] * 4)["noise_scale"][0]) for t in range(40)]
    assert scales[:10] == [0.0] * 10
    assert scales[19] == pytest.approx(0.5) and scales[29:] == [1.0] * 11
    assert float(ramp.success_rate) == 0.0
    # Success before the deadline opens it earlier, and the deadline never lowers what success earned.
    early = SuccessNoiseRamp(low=0.1, high=0.3, episodes=1, window=1, deadline=(4 * 10, 4 * 30), frames_per_step=4)
    assert float(grasp_steps(early, [True] * 4, [True] * 4)["noise_scale"][0]) == 1.0
    # The step count is in the state dict: a resumed run keeps the deadline's frames.
    resumed = SuccessNoiseRamp(low=0.1, high=0.3, episodes=4, window=1, deadline=(4 * 10, 4 * 30), frames_per_step=4)
    resumed.load_state_dict(ramp.state_dict())
    assert int(resumed.steps) == 40 and resumed.scale == 1.0
    with pytest.raises(NoiseConfigError, match="noise.ramp_success_deadline"):
        make_noise_transforms(SimpleNamespace(**{**vars(gated), "ramp_success_deadline": [30, 10]}), "state",
                              frames_per_step=4, success_window=1)
    with pytest.raises(NoiseConfigError, match="without noise.ramp_success"):
        make_noise_transforms(SimpleNamespace(**{**vars(gated), "ramp_success": None}), "state",
                              frames_per_step=4, success_window=1)


def test_the_success_ramp_scales_the_sources_and_is_for_training_only():
    from dexvip.envs.noise import SuccessNoiseRamp

    gated = SimpleNamespace(**{**vars(HEAVY), "ramp_success": [0.1, 0.3], "ramp_success_episodes": 50})
    transforms = make_noise_transforms(gated, "state", frames_per_step=64, success_window=50)
    ramp = transforms[0]
    assert isinstance(ramp, SuccessNoiseRamp) and all(t.ramp_scale == 0.0 for t in transforms[1:])
    ramp.level.fill_(0.5)
    assert all(t.ramp_scale == 0.5 for t in transforms[1:])
    assert not any(isinstance(t, SuccessNoiseRamp) for t in make_noise_transforms(gated, "state"))
    both = SimpleNamespace(**{**vars(gated), "ramp_frames": [0, 100]})
    with pytest.raises(NoiseConfigError, match="ramp_frames and noise.ramp_success"):
        make_noise_transforms(both, "state", frames_per_step=64, success_window=50)
    with pytest.raises(NoiseConfigError, match="noise.ramp_success"):
        make_noise_transforms(SimpleNamespace(**{**vars(gated), "ramp_success": [0.3, 0.1]}), "state",
                              frames_per_step=64, success_window=50)
