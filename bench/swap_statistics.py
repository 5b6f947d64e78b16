"""One checkpoint's policy with another checkpoint's observation statistics: which of the two moved a policy.

    python bench/swap_statistics.py --weights <run>/checkpoints/frames_A.pt --statistics <run>/checkpoints/frames_B.pt
        [--keys hand_aff_dist,joint_pos] --out outputs/swap/A_with_B.pt

The output is ``--weights``' checkpoint whose normaliser statistics (location and variance) are those of
``--statistics``, for every key or only ``--keys``; evaluate it as any checkpoint (``python -m dexvip.evaluate
checkpoint=<out>``). Evaluating A, B, "A's weights with B's statistics" and "B's weights with A's statistics"
under one seed tells whether a change of behaviour between A and B came from the PPO update or from the
statistics alone (results/noise_heavy.md, "A policy undone by its normaliser").
"""

from __future__ import annotations

import argparse
import copy
import sys
from pathlib import Path

from dexvip.envs.normalization import normaliser_prefix
from dexvip.training.checkpoint import CheckpointError, load_checkpoint, save_checkpoint

STATISTIC_SEPARATOR = ".-|-."


def swapped(weights: dict, statistics: dict, keys: list[str] | None) -> dict:
    """``weights`` (a checkpoint's state) with the ``loc`` and ``var`` of ``statistics``' normaliser for
    ``keys`` (None: all of them); the sample counts stay ``weights``'."""
    out = copy.deepcopy(weights)
    target = out["env_transform"][normaliser_prefix(out["env_transform"]) + "_extra_state"]
    source = statistics["env_transform"][normaliser_prefix(statistics["env_transform"]) + "_extra_state"]
    names = {name.split(STATISTIC_SEPARATOR, 1)[1] for name in target}
    unknown = sorted(set(keys or []) - names)
    if unknown:
        raise SystemExit(f"error: --keys {','.join(unknown)}: not normalised in this run (it has {', '.join(sorted(names))})")
    for name in target:
        kind, key = name.split(STATISTIC_SEPARATOR, 1)
        if kind in ("loc", "var") and (keys is None or key in keys):
            target[name] = source[name].clone()
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", type=Path, required=True)
    parser.add_argument("--statistics", type=Path, required=True)
    parser.add_argument("--keys", default=None, help="comma-separated observation keys (default: all)")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    keys = args.keys.split(",") if args.keys else None
    try:
        out = swapped(load_checkpoint(args.weights), load_checkpoint(args.statistics), keys)
    except CheckpointError as error:
        raise SystemExit(f"error: {error}") from None
    args.out.parent.mkdir(parents=True, exist_ok=True)
    save_checkpoint(args.out, out)
    print(f"{args.out}: weights of {args.weights}, statistics of {args.statistics} ({args.keys or 'every key'})")


if __name__ == "__main__":
    sys.exit(main())
