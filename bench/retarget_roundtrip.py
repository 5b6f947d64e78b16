"""Round trip of both retargeting methods: random Adroit poses → 21 keypoints by forward kinematics → retarget.

Prints, per method and keypoint-noise level, the mean absolute joint-angle error (degrees) over the 22 finger
joints and per finger, the median palm-orientation error, and the time per pose; last, one summary line
``retarget_mean_deg analytic=<x> optimisation=<y>`` for the noise-free round trip. Wrist joints are not
scored as joints (no forearm in a hand's keypoints; the retargeting sets them to 0 and puts the palm's
orientation into the arm rotations), arm slides are not recoverable and not scored.

    python bench/retarget_roundtrip.py [--poses 200] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from dexvip.priors.kinematics import FINGER_JOINT_GROUPS, AdroitHand
from dexvip.priors.retarget import make_retargeter
from dexvip.priors.roundtrip import random_configurations, round_trip

# The paper's share of the little knuckle's elevation given to LFJ4 (Supp. D).
LITTLE_METACARPAL_RATIO = 0.25
NOISE_LEVELS_M = (0.0, 0.001, 0.002)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    hand = AdroitHand()
    configurations = random_configurations(hand, args.poses, args.seed)
    retargeters = {method: make_retargeter(method, hand, LITTLE_METACARPAL_RATIO)
                   for method in ("analytic", "optimisation")}
    fingers = list(FINGER_JOINT_GROUPS)
    header = f"{'method':<13}{'noise mm':>9}{'mean':>8}" + "".join(f"{f:>8}" for f in fingers) + \
        f"{'palm med':>10}{'ms/pose':>9}"
    print(f"round trip over {args.poses} random Adroit poses (seed {args.seed}); errors in degrees, 22 finger joints")
    print(header)
    print("-" * len(header))
    noise_free = {}
    for noise in NOISE_LEVELS_M:
        for method, retargeter in retargeters.items():
            start = time.perf_counter()
            result = round_trip(hand, retargeter.retarget, configurations, noise, seed=args.seed + 1)
            per_pose_ms = 1000.0 * (time.perf_counter() - start) / args.poses
            per_finger = result.per_finger()
            print(f"{method:<13}{noise * 1000:>9.1f}{result.mean:>8.3f}"
                  + "".join(f"{per_finger[f]:>8.3f}" for f in fingers)
                  + f"{float(np.median(result.palm_errors)):>10.3f}{per_pose_ms:>9.2f}")
            if noise == 0.0:
                noise_free[method] = result
    print()
    print("noise-free per-joint mean error (deg):")
    for method, result in noise_free.items():
        worst = sorted(result.per_joint().items(), key=lambda item: -item[1])[:5]
        print(f"  {method}: worst " + ", ".join(f"{name} {value:.2f}" for name, value in worst)
              + f"; palm orientation mean {result.palm_errors.mean():.2f} (arm rotations clipped to their ranges)")
    print(f"retarget_mean_deg analytic={noise_free['analytic'].mean:.3f} "
          f"optimisation={noise_free['optimisation'].mean:.3f}")


if __name__ == "__main__":
    main()
