"""The Posture metric's judge: the joint error (degrees) of an episode's final hand pose against the target pose
of the run's hand-pose priors for its object (``PoseReward.error``), and where the priors file is found. Without
priors (or without a prior for an object) Posture is NaN, with one warning per cause.
"""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np

from dexvip import paths

# The name under which these warnings always appeared, from python -m dexvip.evaluate and from training alike.
log = logging.getLogger("dexvip.evaluate")


@dataclasses.dataclass
class PostureJudge:
    """The Posture metric's joint error against the priors' target pose (``PoseReward.error``, in degrees).

    Without a priors file (or without a prior for an object) the error is ``None`` and a warning is logged
    once; Posture is then NaN.
    """

    priors_path: str | None
    pose_weights: dict

    @classmethod
    def of_run(cls, cfg, priors_path: str | None = None) -> PostureJudge:
        """The judge of a run's config: its priors file (``priors_path`` in its place if given) and its
        ``reward.pose_weights``."""
        return cls(paths.resolve_in_repo(priors_path or cfg.priors.path), dict(cfg.reward.pose_weights))

    def __post_init__(self):
        self._reward = None
        self._warned: set[str] = set()
        self._loaded = False

    def _load(self) -> None:
        self._loaded = True
        if not self.pose_weights:
            self._warn("*", "reward.pose_weights is empty: Posture is NaN")
            return
        if self.priors_path is None:
            self._warn("*", "no priors file configured (priors.path): Posture is NaN")
            return
        try:
            from dexvip.envs.factory import object_target_poses
            from dexvip.priors import load_priors
            from dexvip.rewards.terms import PoseReward

            priors = load_priors(self.priors_path)
        except (ImportError, OSError, ValueError) as error:
            self._warn("*", f"priors unavailable ({str(error).splitlines()[0]}): Posture is NaN")
            return
        self._reward = PoseReward(object_target_poses(priors), self.pose_weights, fraction=0.0)

    def _warn(self, key: str, message: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            log.warning(message)

    def error_deg(self, joint_pos: np.ndarray, object_name: str) -> float | None:
        if not self._loaded:
            self._load()
        if self._reward is None:
            return None
        try:
            return math.degrees(self._reward.error(joint_pos, object_name))
        except ValueError as error:  # PriorsFileError: no prior for this object
            self._warn(object_name, f"{str(error).splitlines()[0]}: Posture of '{object_name}' is NaN")
            return None

    def __getstate__(self):
        return {"priors_path": self.priors_path, "pose_weights": self.pose_weights}

    def __setstate__(self, state):
        self.__init__(**state)
