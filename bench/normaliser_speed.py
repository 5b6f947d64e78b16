"""Cost of the observation normaliser in the quickstart's env: ``BatchVecNorm`` against TorchRL's ``VecNormV2``.

One env of the quickstart's training settings (``--worlds`` worlds in this process, one thread, random actions
in [-1, 1]^30), stepped in interleaved blocks of ``--steps`` steps whose normaliser is alternately this code's
``BatchVecNorm``, TorchRL's ``VecNormV2`` (the plain path it must equal, tested bit for bit) and, with
``--baseline-src <checkout>/src``, the ``BatchVecNorm`` of that checkout. The rows share one normaliser object
whose class is switched between blocks, so they share its statistics and the worlds' states. Per row: CPU time
per env step in the normaliser's ``_step`` and in the whole step (medians over blocks); the ratios are medians
of per-block-pair ratios of the whole step.

    python bench/normaliser_speed.py [--blocks 20] [--steps 50] [--worlds 10] [--baseline-src DIR] [overrides]

The last line is ``normaliser_us_per_step=<n> vecnormv2_us_per_step=<n> env_step_ratio=<r>`` (VecNormV2's whole
step over this code's).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import torch
from torchrl.envs import VecNormV2

sys.path.insert(0, str(Path(__file__).resolve().parent))
from train_speed import compose  # noqa: E402 - bench/ is not a package

from dexvip.envs.factory import make_env  # noqa: E402
from dexvip.envs.normalization import BatchVecNorm  # noqa: E402


def baseline_class(src: Path) -> type:
    """``BatchVecNorm`` as defined in another checkout's ``src`` (its module loaded under another name)."""
    spec = importlib.util.spec_from_file_location("baseline_normalization", src / "dexvip" / "envs" / "normalization.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.BatchVecNorm


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--blocks", type=int, default=20, help="blocks per row")
    parser.add_argument("--steps", type=int, default=50, help="env steps per block")
    parser.add_argument("--worlds", type=int, default=10)
    parser.add_argument("--baseline-src", type=Path, default=None)
    parser.add_argument("overrides", nargs="*", help="hydra overrides of the quickstart")
    args = parser.parse_args()
    torch.set_num_threads(1)

    cfg = compose(args.overrides)
    env = make_env(cfg, args.worlds, seed=0, normalize=True)
    norm = next(t for t in env.transform if isinstance(t, BatchVecNorm))
    rows = {"BatchVecNorm": BatchVecNorm, "VecNormV2": VecNormV2}
    if args.baseline_src is not None:
        rows["baseline BatchVecNorm"] = baseline_class(args.baseline_src)
    in_normaliser = {name: 0.0 for name in rows}
    current, depth = ["BatchVecNorm"], [0]
    for cls in rows.values():
        timed = vars(cls)["_step"]

        def wrapped(self, tensordict, next_tensordict, timed=timed):
            # Only the outermost call: a BatchVecNorm step that falls back to VecNormV2's runs both.
            depth[0] += 1
            start = time.process_time()
            try:
                return timed(self, tensordict, next_tensordict)
            finally:
                depth[0] -= 1
                if depth[0] == 0:
                    in_normaliser[current[0]] += time.process_time() - start

        cls._step = wrapped

    actions = torch.rand(args.blocks * len(rows) * args.steps, args.worlds, 30,
                         generator=torch.Generator().manual_seed(0)) * 2 - 1
    td = env.reset()
    whole = {name: [] for name in rows}
    normaliser = {name: [] for name in rows}
    step = 0
    for _ in range(args.blocks):
        for name, cls in rows.items():
            norm.__class__ = cls
            current[0] = name
            before = in_normaliser[name]
            start = time.process_time()
            for _ in range(args.steps):
                td["action"] = actions[step]
                step += 1
                td = env.step(td)["next"]
            whole[name].append((time.process_time() - start) / args.steps * 1e6)
            normaliser[name].append((in_normaliser[name] - before) / args.steps * 1e6)
    norm.__class__ = BatchVecNorm
    env.close()

    print(f"{args.worlds} worlds, {args.blocks} blocks of {args.steps} steps per row, keys: {list(norm.in_keys)}")
    print(f"{'row':<24}{'normaliser us/step':>20}{'env step us/step':>18}{'env step / this code':>22}")
    for name in rows:
        ratio = statistics.median(a / b for a, b in zip(whole[name], whole["BatchVecNorm"]))
        print(f"{name:<24}{statistics.median(normaliser[name]):>20.0f}{statistics.median(whole[name]):>18.0f}{ratio:>22.3f}")
    ratio = statistics.median(a / b for a, b in zip(whole["VecNormV2"], whole["BatchVecNorm"]))
    print(
        f"normaliser_us_per_step={statistics.median(normaliser['BatchVecNorm']):.0f} "
        f"vecnormv2_us_per_step={statistics.median(normaliser['VecNormV2']):.0f} env_step_ratio={ratio:.3f}"
    )


if __name__ == "__main__":
    main()
