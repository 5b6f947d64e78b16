"""Hand-pose priors from images and video: ``python -m dexvip.priors <subcommand> ...``.

Default paths are under ``$DEXVIP_ASSETS/priors`` (``./assets/priors`` when unset, i.e. run from the
repository root), the folder config ``priors.path`` points into. Every output is written atomically
(temporary file + ``os.replace``): an interrupted or failed run leaves the previous file intact. Bad items
(a video that cannot be opened, an image without a hand, only a left hand, a corrupt keypoint file, an object
with fewer than 3 poses) each get one ``skipped <item>: <reason>`` line, the rest carries on, and every
subcommand ends with a summary (processed / skipped, grouped by reason). Exit status: 0 when something was
produced, 1 when nothing usable was (the output file is then left untouched), 2 for bad arguments.

Subcommands
-----------
measure-hand KEYPOINTS.npy [--out assets/priors/human_hand.json]
    Measure a real right hand once: median bone lengths and palm layout of (N, 21, 3) MediaPipe keypoints
    (e.g. ``../shared/data/human_hand/keypoints_right.npy``). The JSON feeds ``bank`` and scales FrankMocap
    image-space joints.

bank [--out assets/priors/pose_bank.npz] [--human-hand assets/priors/human_hand.json]
     [--samples-per-object 26] [--outlier-fraction 0.2] [--angle-noise-deg 5] [--size-spread 0.08]
     [--keypoint-noise-m 0.0005] [--seed 0] [--objects NAME ...]
    Regenerate the synthetic pose bank (a records file, metadata ``"synthetic": true``): parametric human
    hand poses for the 27 objects from each object's grasp type, with per-sample variation and ~20% outliers.
    Deterministic for a given seed.

estimate INPUT ... --out RECORDS.npz [--object NAME] [--stride 1] [--max-frames N] [--selfie]
         [--mirror-left] [--model-complexity 1] [--min-detection-confidence 0.5]
         [--frankmocap-joint-order openpose|smplx] [--human-hand assets/priors/human_hand.json]
    Hand poses from videos, images (MediaPipe Hands, ``pip install 'dexvip[video]'``), ``.npy``/``.json``
    keypoint files (21 points, MediaPipe order, metres) and FrankMocap prediction pickles, given as files or
    folders (searched recursively). Right hands only; ``--mirror-left`` mirrors left-only detections.
    ``--object`` names the grasped object for all inputs; otherwise each file's folder name is its object
    (``frames/mug/0001.jpg`` → mug). Videos: every ``--stride``-th frame, at most ``--max-frames`` frames.
    ``--selfie``: the footage is mirrored (front camera), so MediaPipe's handedness is taken as is.

build RECORDS.npz ... [--out assets/priors/priors.json] [--poses assets/priors/poses.npz]
      [--method optimisation|analytic] [--little-metacarpal-ratio 0.25] [--k K] [--k-max 6] [--seed 0]
    Retarget every record onto the Adroit (``optimisation``: least-squares fit by MuJoCo forward kinematics;
    ``analytic``: the paper's azimuth/elevation transfer), cluster each object's poses with k-medoids
    (FasterPAM; k by silhouette unless ``--k``) and write the priors file: per object the medoid of the
    largest cluster as the target pose (30 named joints), the human medoid keypoints, cluster sizes,
    outliers and sources. ``--poses`` also stores every retargeted pose for ``tsne``.

tsne POSES.npz [--out assets/priors/tsne.png] [--agent-poses FINAL_POSES.npz] [--perplexity 30] [--seed 0]
    TSNE of the human and robot hand poses, coloured by object (the paper's Supp. C figure). With
    ``--agent-poses`` (arrays ``joint_pos`` (M, 30), ``object`` (M,)) the robot panel shows a trained agent's
    final poses instead of the retargeted ones.

The bundled defaults are rebuilt with::

    python -m dexvip.priors measure-hand ../shared/data/human_hand/keypoints_right.npy
    python -m dexvip.priors bank
    python -m dexvip.priors build assets/priors/pose_bank.npz
    python -m dexvip.priors tsne assets/priors/poses.npz
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from dexvip.priors.io import Summary
from dexvip.validation import positive_int

# The same folder as config ``priors.path`` (conf/priors): $DEXVIP_ASSETS if set, else ./assets.
ASSETS = Path(os.environ.get("DEXVIP_ASSETS", "assets")) / "priors"
HUMAN_HAND = ASSETS / "human_hand.json"
BANK = ASSETS / "pose_bank.npz"
PRIORS = ASSETS / "priors.json"
POSES = ASSETS / "poses.npz"
TSNE = ASSETS / "tsne.png"


class CommandFailed(Exception):
    """Nothing usable was produced; the message is the one-line reason."""


def _measure_hand(args: argparse.Namespace, echo: Callable[[str], None]) -> None:
    from dexvip.priors.bank import measure_hand, write_human_hand
    from dexvip.priors.records import InputError

    source = Path(args.keypoints)
    try:
        keypoints = np.load(source, allow_pickle=False)
    except (OSError, ValueError, EOFError) as error:
        raise CommandFailed(f"{source}: unreadable keypoints ({str(error).splitlines()[0]})") from None
    try:
        hand = measure_hand(keypoints, source.name)
    except InputError as error:
        raise CommandFailed(str(error)) from None
    write_human_hand(hand, args.out)
    echo(f"measured {hand.frames} frames of {source.name}: wrote {args.out}")


def _bank(args: argparse.Namespace, echo: Callable[[str], None]) -> None:
    from dexvip.priors.bank import OBJECTS, BankOptions, load_human_hand, write_bank
    from dexvip.priors.records import InputError

    unknown = [name for name in args.objects if name not in OBJECTS]
    if unknown:
        raise CommandFailed(f"unknown objects {', '.join(unknown)} (the bank knows {', '.join(OBJECTS)})")
    try:
        hand = load_human_hand(args.human_hand)
    except InputError as error:
        raise CommandFailed(str(error)) from None
    options = BankOptions(args.samples_per_object, args.outlier_fraction, args.angle_noise_deg,
                          args.size_spread, args.keypoint_noise_m, args.seed)
    write_bank(args.out, hand, options, tuple(args.objects))
    echo(f"bank: {len(args.objects)} objects x {args.samples_per_object} synthetic poses: wrote {args.out}")


def _estimate(args: argparse.Namespace, echo: Callable[[str], None]) -> None:
    from dexvip.priors.bank import load_human_hand
    from dexvip.priors.estimate import EstimationOptions, collect_records
    from dexvip.priors.records import InputError, save_records

    palm_length = None
    if Path(args.human_hand).is_file():
        try:
            hand = load_human_hand(args.human_hand)
            palm_length = float(np.linalg.norm(hand.palm_points["middle_mcp"]))  # the wrist is the origin
        except InputError as error:
            echo(f"note {error}; FrankMocap image-space joints cannot be scaled")
    options = EstimationOptions(stride=args.stride, max_frames=args.max_frames, selfie=args.selfie,
                                mirror_left=args.mirror_left, model_complexity=args.model_complexity,
                                min_detection_confidence=args.min_detection_confidence,
                                frankmocap_joint_order=args.frankmocap_joint_order, palm_length_m=palm_length)
    summary = Summary("estimate", echo)
    records = collect_records(args.inputs, options, summary, args.object)
    echo(summary.text())
    if not records:
        found_in = f" ({summary.skipped_text()})" if summary.skipped else ""
        raise CommandFailed(f"no hand poses found{found_in}; {args.out} not written")
    save_records(args.out, records, {"synthetic": False, "estimator": "mediapipe/keypoint files/frankmocap",
                                     "stride": args.stride})
    echo(f"wrote {len(records)} records to {args.out}")


def _build(args: argparse.Namespace, echo: Callable[[str], None]) -> None:
    from dexvip.priors.pipeline import BuildOptions, build_priors
    from dexvip.priors.priors_file import write_priors
    from dexvip.priors.records import InputError, load_records

    summary = Summary("build", echo)
    record_sets = []
    for path in args.records:
        try:
            record_sets.append((path, load_records(path)))
        except InputError as error:
            summary.skip(str(path), str(error).removeprefix(f"{path}: "))
    options = BuildOptions(args.method, args.little_metacarpal_ratio, args.k, args.k_max, args.seed)
    priors, poses = build_priors(record_sets, options, summary)
    for name, prior in priors.objects.items():
        echo(f"{name}: {prior.num_poses} poses, k={prior.k}, clusters {list(prior.cluster_sizes)}, "
             f"{prior.outliers} outliers")
    echo(summary.text())
    if not priors.objects:
        skipped = f" ({summary.skipped_text()})" if summary.skipped else ""
        raise CommandFailed(f"no object has a prior{skipped}; {args.out} not written")
    write_priors(priors, args.out)
    echo(f"wrote priors for {len(priors.objects)} objects to {args.out}")
    if args.poses:
        poses.save(args.poses)
        echo(f"wrote {len(poses.objects)} retargeted poses to {args.poses}")


def _tsne(args: argparse.Namespace, echo: Callable[[str], None]) -> None:
    from dexvip.priors.pipeline import RetargetedPoses
    from dexvip.priors.records import InputError
    from dexvip.priors.tsne import load_agent_poses, plot_tsne

    try:
        poses = RetargetedPoses.load(args.poses)
        agent = load_agent_poses(args.agent_poses) if args.agent_poses else None
        plot_tsne(poses, args.out, args.seed, args.perplexity, agent)
    except InputError as error:
        raise CommandFailed(str(error)) from None
    echo(f"wrote {args.out}")


def make_parser() -> argparse.ArgumentParser:
    from dexvip.priors.bank import OBJECTS

    parser = argparse.ArgumentParser(prog="python -m dexvip.priors",
                                     description="Hand-pose priors: estimate, retarget, cluster (see module docs).")
    sub = parser.add_subparsers(dest="command", required=True)

    measure = sub.add_parser("measure-hand", help="measure bone lengths and palm of a real hand")
    measure.add_argument("keypoints", help="(N, 21, 3) .npy of MediaPipe keypoints of one right hand")
    measure.add_argument("--out", default=str(HUMAN_HAND))
    measure.set_defaults(run=_measure_hand)

    bank = sub.add_parser("bank", help="regenerate the synthetic pose bank")
    bank.add_argument("--out", default=str(BANK))
    bank.add_argument("--human-hand", default=str(HUMAN_HAND))
    bank.add_argument("--samples-per-object", type=positive_int, default=26)
    bank.add_argument("--outlier-fraction", type=float, default=0.2)
    bank.add_argument("--angle-noise-deg", type=float, default=5.0)
    bank.add_argument("--size-spread", type=float, default=0.08)
    bank.add_argument("--keypoint-noise-m", type=float, default=0.0005)
    bank.add_argument("--seed", type=int, default=0)
    bank.add_argument("--objects", nargs="+", default=list(OBJECTS))
    bank.set_defaults(run=_bank)

    estimate = sub.add_parser("estimate", help="hand poses from videos, images, keypoint and FrankMocap files")
    estimate.add_argument("inputs", nargs="+", help="files or folders")
    estimate.add_argument("--out", required=True, help="records file (.npz)")
    estimate.add_argument("--object", default=None, help="object grasped in all inputs (default: folder name)")
    estimate.add_argument("--stride", type=positive_int, default=1, help="use every N-th video frame")
    estimate.add_argument("--max-frames", type=positive_int, default=None, help="sampled frames per video")
    estimate.add_argument("--selfie", action="store_true", help="footage is mirrored (front camera)")
    estimate.add_argument("--mirror-left", action="store_true", help="mirror left hands into right hands")
    estimate.add_argument("--model-complexity", type=int, choices=(0, 1), default=1)
    estimate.add_argument("--min-detection-confidence", type=float, default=0.5)
    estimate.add_argument("--frankmocap-joint-order", choices=("openpose", "smplx"), default="openpose")
    estimate.add_argument("--human-hand", default=str(HUMAN_HAND),
                          help="measured hand, to scale FrankMocap image-space joints")
    estimate.set_defaults(run=_estimate)

    build = sub.add_parser("build", help="records -> retarget -> cluster -> priors file")
    build.add_argument("records", nargs="+", help="records files (.npz) from 'estimate' or 'bank'")
    build.add_argument("--out", default=str(PRIORS))
    build.add_argument("--poses", default=str(POSES), help="also store all retargeted poses ('' for none)")
    build.add_argument("--method", choices=("optimisation", "analytic"), default="optimisation")
    build.add_argument("--little-metacarpal-ratio", type=float, default=0.25)
    build.add_argument("--k", type=positive_int, default=None, help="clusters (default: by silhouette)")
    build.add_argument("--k-max", type=positive_int, default=6)
    build.add_argument("--seed", type=int, default=0)
    build.set_defaults(run=_build)

    tsne = sub.add_parser("tsne", help="TSNE figure of human and robot poses")
    tsne.add_argument("poses", nargs="?", default=str(POSES), help="poses file from 'build --poses'")
    tsne.add_argument("--out", default=str(TSNE))
    tsne.add_argument("--agent-poses", default=None)
    tsne.add_argument("--perplexity", type=float, default=30.0)
    tsne.add_argument("--seed", type=int, default=0)
    tsne.set_defaults(run=_tsne)
    return parser


def main(argv: Sequence[str] | None = None, echo: Callable[[str], None] = print) -> int:
    from dexvip.errors import UserError
    from dexvip.paths import prepare_output

    args = make_parser().parse_args(argv)
    try:
        for option in ("out", "poses"):
            if getattr(args, option, None):
                prepare_output(getattr(args, option), f"--{option}")
        args.run(args, echo)
    except (CommandFailed, UserError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
