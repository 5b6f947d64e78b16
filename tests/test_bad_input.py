"""Bad input, gathered in one table: each case gives an entry point a malformed override or file and must end in
one line naming the key or the file at fault, with no traceback: a ``UserError`` or a ``SystemExit`` in process, a
non-zero status from a command. Cases call the entry points in process where they can (``Trainer``, whose first
act is to check its config, the evaluation's ``run``, the ``main`` of the priors, the demonstrations and the
oracle's evaluation); a few run the command itself. None trains: a config fails at start, and the checkpoint
the evaluation and resume cases read is saved before any frame is collected.
"""

from __future__ import annotations

import dataclasses
import json
import os
import pickle
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from dexvip import paths
from dexvip.errors import UserError
from tests.conftest import compose_config

REPO = paths.repo_root()
# The smoke world without normalisation (a checkpoint saved before any step has no statistics to normalise with).
SMOKE = ("experiment=smoke", "collector.normalize_observations=false", "eval.after_training=false")
GARBAGE = b"\x00garbage" * 50
# A folder no one can create, root included (a virtual file system).
UNCREATABLE = "/proc/dexvip_output"


def older_checkpoint_of(commit: str) -> Callable[[dict], None]:
    """An edit making a checkpoint look written at ``commit`` by a dexvip whose config had no env.episode_steps."""

    def edit(state: dict) -> None:
        state["config"]["env"].pop("episode_steps")
        state["code_version"] = commit

    return edit


@dataclasses.dataclass
class Workspace:
    """What a case builds its input in: a fresh folder, and the module's checkpoint (made on first use)."""

    tmp: Path
    request: pytest.FixtureRequest

    @property
    def checkpoint(self) -> Path:
        return self.request.getfixturevalue("checkpoint")

    def folder(self, name: str) -> Path:
        path = self.tmp / name
        path.mkdir(parents=True, exist_ok=True)
        return path

    def write(self, name: str, content: bytes | str) -> Path:
        path = self.folder(str(Path(name).parent)) / Path(name).name
        path.write_bytes(content.encode() if isinstance(content, str) else content)
        return path

    def npy(self, name: str, shape: tuple[int, ...]) -> Path:
        """A ``.npy`` of zeros of ``shape``."""
        path = self.folder(str(Path(name).parent)) / Path(name).name
        np.save(path, np.zeros(shape))
        return path

    def edited_checkpoint(self, edit: Callable[[dict], None]) -> Path:
        """A copy of the module's checkpoint, as ``<tmp>/run/checkpoints/last.pt``, with ``edit`` applied to its
        state (``version`` and all)."""
        state = torch.load(self.checkpoint, map_location="cpu", weights_only=False)
        edit(state)
        path = self.folder("run/checkpoints") / "last.pt"
        torch.save(state, path)
        return path

    def run_dir_with(self, checkpoint: Path) -> Path:
        """A run dir whose ``checkpoints/last.pt`` is a copy of ``checkpoint``."""
        target = self.tmp / "resumed" / "checkpoints" / "last.pt"
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(checkpoint.read_bytes())
        return target.parent.parent


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory) -> Path:
    """A smoke run's checkpoint, saved before any frame was collected: what evaluation and resume read."""
    from dexvip.training.loop import Trainer

    trainer = Trainer(compose_config(*SMOKE), tmp_path_factory.mktemp("run"))
    trainer.save()
    trainer.close()
    return trainer.checkpoint_path


# ----- how each entry point is called ---------------------------------------------------------------------


def train(ws: Workspace, *overrides: str, run_dir: Path | None = None) -> Callable[[], Any]:
    """``Trainer`` on the smoke config with ``overrides``: what ``python -m dexvip.train`` runs first."""
    from dexvip.training.loop import Trainer

    return lambda: Trainer(compose_config(*SMOKE, *overrides), run_dir or ws.tmp / "run")


def evaluate(*overrides: str) -> Callable[[], Any]:
    """The body of ``python -m dexvip.evaluate`` on ``conf/evaluate.yaml`` with ``overrides``."""
    from hydra import compose, initialize_config_dir

    from dexvip.evaluation.cli import run
    from dexvip.evaluation.config import register_config

    def call():
        register_config()
        with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
            ecfg = compose("evaluate", overrides=list(overrides))
        return run(ecfg)

    return call


def priors(*argv: str) -> Callable[[], Any]:
    """``python -m dexvip.priors argv``'s ``main``: returns the exit status."""
    from dexvip.priors.__main__ import main

    return lambda: main(list(argv))


def demos(*argv: str) -> Callable[[], Any]:
    """``python -m dexvip.training.demos record argv``'s ``main``."""
    from dexvip.training.demos import main

    return lambda: main(["record", *argv])


def oracle_evaluation(*argv: str) -> Callable[[], Any]:
    """``python -m dexvip.evaluation.oracle argv``'s ``main``."""
    from dexvip.evaluation.oracle import main

    return lambda: main(list(argv))


def scripted_oracle(*overrides: str) -> Callable[[], Any]:
    """The body of ``python -m dexvip.evaluation.oracle_lift`` on ``conf/oracle.yaml`` with ``overrides``."""
    from hydra import compose, initialize_config_dir

    from dexvip.cli import one_line_errors, register_schemas
    from dexvip.evaluation.oracle_lift import SCHEMAS, run

    def call():
        register_schemas(SCHEMAS)
        with initialize_config_dir(config_dir=str(paths.conf_dir()), version_base="1.3"):
            cfg = compose("oracle", overrides=["objects=smoke", *overrides])
        return one_line_errors(run)(cfg)

    return call


def command(module: str, *argv: str) -> Callable[[], subprocess.CompletedProcess]:
    """``python -m <module> argv`` in the repository, as a user runs it."""
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "HYDRA_FULL_ERROR": "0"}
    return lambda: subprocess.run([sys.executable, "-m", module, *argv], cwd=REPO, capture_output=True, text=True,
                                  timeout=120, env=env)


def report_runs(folder: Path) -> Callable[[], Any]:
    """The run folders ``python -m dexvip.report dirs=[<folder>]`` finds."""
    from dexvip.reporting.runs import find_runs

    return lambda: find_runs([folder])


def demo_file(ws: Workspace, **changes: Any) -> Path:
    """A one-demonstration file of the documented format (``dexvip.training.demos``), with ``changes`` to its arrays."""
    steps = 4
    arrays = {"version": np.array(1), "objects": np.array(["mug_standin"]), "yaws": np.zeros(1), "lifted": np.ones(1, bool),
              "action_mode": np.array("absolute")}
    for key, width in (("joint_pos", 30), ("joint_vel", 30), ("touch", 21), ("hand_aff_dist", 200), ("action", 30)):
        arrays[key] = np.zeros((1, steps, width), np.float32)
    arrays.update(changes)
    path = ws.tmp / "demos.npz"
    np.savez(path, **arrays)
    return path


def load_demo_file(path: Path) -> Callable[[], Any]:
    """What ``method=dapg method.demos=<path>`` loads for the smoke run's object."""
    from dexvip.sim.world import load_assets
    from dexvip.training.demos import load_demos

    return lambda: load_demos(path, load_assets(compose_config(*SMOKE).objects), "absolute")


def frankmocap_left_only(ws: Workspace) -> Path:
    """A FrankMocap prediction pickle with only a left hand."""
    person = {"right_hand": None, "left_hand": {"pred_joints_smpl": np.zeros((21, 3), np.float32)}}
    return ws.write("pan/0_prediction_result.pkl", pickle.dumps({"pred_output_list": [person]}))


class _Payload:
    """A pickle that would run code when loaded."""

    def __reduce__(self):
        return (print, ("pwned",))


# ----- the table: case id -> (the call, given a workspace; a substring of its message) ---------------------

Case = Callable[[Workspace], tuple[Callable[[], Any], str]]

# Training overrides that fail at start, and the message's key and value.
TRAIN_OVERRIDES = {
    "collector.total_frames=-5": "collector.total_frames=-5: must be > 0",
    "collector.frames_per_batch=0": "collector.frames_per_batch=0: must be > 0",
    "collector.frames_per_batch=201": "collector.frames_per_batch=201",
    "collector.workers=0": "collector.workers=0: must be >= 1",
    "collector.worlds_per_worker=0": "collector.worlds_per_worker=0: must be >= 1",
    "collector.update_threads=0": "collector.update_threads=0: must be >= 1",
    "collector.physics_threads=0": "collector.physics_threads=0",
    "agent.ppo.epochs=0": "agent.ppo.epochs=0: must be >= 1",
    "agent.ppo.minibatches=0": "agent.ppo.minibatches=0: must be >= 1",
    "agent.ppo.minibatches=3": "agent.ppo.minibatches=3",
    "agent.ppo.lr=0": "agent.ppo.lr=0.0: must be > 0",
    "agent.ppo.gamma=1.5": "agent.ppo.gamma=1.5: must be in (0, 1]",
    "agent.ppo.lmbda=0": "agent.ppo.lmbda=0.0: must be in (0, 1]",
    "agent.ppo.clip_epsilon=0": "agent.ppo.clip_epsilon=0.0: must be > 0",
    "agent.ppo.max_grad_norm=-1": "agent.ppo.max_grad_norm=-1.0: must be > 0",
    "agent.ppo.reward_scale=0": "agent.ppo.reward_scale=0.0: must be > 0",
    "agent.model.motor_hidden=[]": "agent.model.motor_hidden=[]",
    "env.episode_steps=0": "env.episode_steps=0: must be >= 1",
    "env.control_timestep=0.003": "env.control_timestep=0.003: must be a multiple of env.physics_timestep=0.002",
    "env.physics.object_condim=2": "env.physics.object_condim=2: must be one of 1, 3, 4, 6",
    "env.initial_hand_pose=[0,0]": "env.initial_hand_pose=[0.0, 0.0]: must be null or 30 numbers",
    "env.action_mode=relative env.relative_action_step=0": "env.relative_action_step=0.0",
    "obs=visual obs.image_size=16": "obs.image_size=16: must be >= 36",
    "eval.success_window=60": "eval.success_window=60: must be in [1, env.episode_steps=50]",
    "eval.episodes_per_object=0": "eval.episodes_per_object=0: must be >= 1",
    "eval.after_training=true eval.after_training_episodes_per_object=0": "eval.after_training_episodes_per_object=0",
    "eval.after_training=true eval.perturbation_steps=0": "eval.perturbation_steps=0: must be >= 1",
    "eval.perturbation_force=-1": "eval.perturbation_force=-1.0: must be >= 0",
    "eval.functionality_threshold=0": "eval.functionality_threshold=0.0: must be > 0",
    "eval.posture_scale_deg=0": "eval.posture_scale_deg=0.0: must be > 0",
    "eval.select_from=0": "eval.select_from=0: must be >= 1",
    "eval.select_from=3": "eval.select_from=3: needs checkpoints_kept >= 3",
    "eval.selection_episodes_per_object=0": "eval.selection_episodes_per_object=0: must be >= 1",
    "checkpoint_interval=0": "checkpoint_interval=0: must be >= 1",
    "checkpoints_kept=-1": "checkpoints_kept=-1: must be >= 0",
    "noise=heavy noise.freeze_prob=1.5": "noise.freeze_prob=1.5: must be in [0, 1]",
    "noise=heavy noise.tracking_std=-0.01": "noise.tracking_std=-0.01: must be >= 0",
    "noise=heavy noise.ramp_frames=[100,10]": "noise.ramp_frames=[100, 10]",
    "noise=heavy noise.ramp_success=[0.3,0.1]": "noise.ramp_success=[0.3, 0.1]: must be null or [low, high]",
    "noise=heavy noise_schedule=success_every_object_deadline noise.ramp_frames=[0,100]": "choose one, e.g. noise_schedule=full",
    "reward.lift=inf": "reward.lift=inf: must be a finite number",
    "+reward.pose_weights.thumb=1": "reward.pose_weights: unknown joint levels ['thumb']",
    "seed=-1": "seed=-1",
    "resume=maybe": "resume='maybe': must be true, false or auto",
    "device=cuda": "device=cuda",
}


def _train_override(overrides: str) -> Case:
    def build(ws: Workspace):
        if overrides == "device=cuda" and torch.cuda.is_available():
            pytest.skip("CUDA is available here")
        return train(ws, *overrides.split()), TRAIN_OVERRIDES[overrides]

    return build


CASES: dict[str, Case] = {f"train {o}": _train_override(o) for o in TRAIN_OVERRIDES}

CASES.update({
    # Resuming a run from its checkpoint.
    "train resume=true without a checkpoint": lambda ws: (
        train(ws, "resume=true"), f"no checkpoint to resume at {ws.tmp / 'run' / 'checkpoints' / 'last.pt'}"),
    "train resume=true from a truncated checkpoint": lambda ws: (
        train(ws, "resume=true", run_dir=ws.run_dir_with(ws.write("torn.pt", ws.checkpoint.read_bytes()[:500]))),
        "cannot be read"),
    "train resume=true from another observation mode": lambda ws: (
        train(ws, "resume=true", "obs=visual", run_dir=ws.run_dir_with(ws.checkpoint)),
        "was trained with obs=state, not obs=visual"),
    "train resume=true from an older schema (no RNG states)": lambda ws: (
        train(ws, "resume=true", run_dir=ws.run_dir_with(ws.edited_checkpoint(lambda s: s.pop("rng")))), "lacks rng"),
    "train resume=true with another model": lambda ws: (
        train(ws, "resume=true", "agent.model.motor_hidden=[32]", run_dir=ws.run_dir_with(ws.checkpoint)),
        "does not match this run's model"),
    "train resume=true with a normaliser the checkpoint has none of": lambda ws: (
        train(ws, "resume=true", "collector.normalize_observations=true", run_dir=ws.run_dir_with(ws.checkpoint)),
        "does not match this run's model or observations: Error(s) in loading state_dict for Compose: Missing key(s) "
        'in state_dict: "transforms.0.initialized"'),
    # Objects: library names, ContactDB-format folders, mesh files.
    "train objects=custom without any object": lambda ws: (train(ws, "objects=custom"), "objects: no object selected"),
    "train an unknown object set": lambda ws: (train(ws, "objects.set=tools"), "unknown object set 'tools'"),
    "train an unknown object name": lambda ws: (
        train(ws, "objects=custom", "objects.names=[spork]"), "unknown object 'spork'"),
    "train an object folder that does not exist": lambda ws: (
        train(ws, "objects=custom", f"objects.contactdb_dirs=[{ws.tmp / 'nothing'}]"), "nothing"),
    "train an object folder without object.json": lambda ws: (
        train(ws, "objects=custom", f"objects.contactdb_dirs=[{ws.folder('bowl')}]"),
        "bowl has no object.json"),
    "train an object folder whose object.json is not JSON": lambda ws: (
        train(ws, "objects=custom", f"objects.contactdb_dirs=[{ws.write('pan/object.json', '{ not json').parent}]"),
        "pan/object.json: not valid JSON"),
    "train a corrupt mesh file": lambda ws: (
        train(ws, "objects=custom", f"objects.mesh_files=[{ws.write('broken.stl', GARBAGE)}]"),
        "broken.stl"),
    "train a mesh file of an unknown format": lambda ws: (
        train(ws, "objects=custom", f"objects.mesh_files=[{ws.write('notes.txt', 'hello')}]"), "notes.txt"),
    # Priors files (the smoke run's reward has R_pose).
    "train priors file not found": lambda ws: (train(ws, f"priors.path={ws.tmp / 'absent.json'}"), "absent.json"),
    "train priors file not JSON": lambda ws: (
        train(ws, f"priors.path={ws.write('priors.json', '{ torn')}"), "priors.json"),
    "train priors file of another version": lambda ws: (
        train(ws, f"priors.path={ws.write('priors.json', json.dumps({'version': 99, 'objects': {}}))}"), "version 99"),
    # Demonstration files.
    "train method=dapg with a torn demonstration file": lambda ws: (
        train(ws, "method=dapg", f"method.demos={ws.write('demos.npz', b'PK torn')}"), "demos.npz cannot be read"),
    "demonstrations not found": lambda ws: (load_demo_file(ws.tmp / "none.npz"), "demonstrations not found"),
    "demonstrations with a malformed version": lambda ws: (
        load_demo_file(demo_file(ws, version=np.array([1, 2]))), "'version' must be 1"),
    "demonstrations with a wrong width": lambda ws: (
        load_demo_file(demo_file(ws, joint_pos=np.zeros((1, 4, 29), np.float32))), "'joint_pos' has shape (1, 4, 29)"),
    "demonstrations of another action mode": lambda ws: (
        load_demo_file(demo_file(ws, action_mode=np.array("relative"))), "hold relative actions"),
    "demos record --per-object 0": lambda ws: (demos("--per-object", "0"), "--per-object: must be >= 1, got 0"),
    "demos record env.physics_timestep=0": lambda ws: (
        demos("experiment=smoke", "env.physics_timestep=0", "--out", str(ws.tmp / "d.npz")), "env.physics_timestep=0.0"),
    # The evaluation: checkpoints, its own settings, the protocol, sweeps.
    "evaluate a checkpoint that does not exist": lambda ws: (
        evaluate(f"checkpoint={ws.tmp / 'nope.pt'}"), "checkpoint not found"),
    "evaluate a truncated checkpoint": lambda ws: (
        evaluate(f"checkpoint={ws.write('torn.pt', ws.checkpoint.read_bytes()[:1000])}"), "torn.pt cannot be read"),
    "evaluate a checkpoint of another observation mode": lambda ws: (
        evaluate(f"checkpoint={ws.checkpoint}", "expected_obs=visual"), "trained with obs=state, not obs=visual"),
    "evaluate a checkpoint of another format version": lambda ws: (
        evaluate(f"checkpoint={ws.edited_checkpoint(lambda s: s.update(version=0))}"), "not a dexvip checkpoint of version 1"),
    "evaluate a checkpoint of an older schema (a field missing)": lambda ws: (
        evaluate(f"checkpoint={ws.edited_checkpoint(lambda s: s['config']['env'].pop('episode_steps'))}"),
        "config lacks env.episode_steps"),
    "evaluate a checkpoint of an older schema that names its commit": lambda ws: (
        evaluate(f"checkpoint={ws.edited_checkpoint(older_checkpoint_of('9f0bbad'))}"),
        "config lacks env.episode_steps: written by an older dexvip (9f0bbad; evaluate it there)"),
    "evaluate a checkpoint of another schema (an unknown field)": lambda ws: (
        evaluate(f"checkpoint={ws.edited_checkpoint(lambda s: s['config'].update(horizon=3))}"), "horizon"),
    "evaluate a checkpoint without its config": lambda ws: (
        evaluate(f"checkpoint={ws.edited_checkpoint(lambda s: s.pop('config'))}", "expected_obs=state"),
        "does not match its own config"),
    "evaluate a checkpoint whose own protocol is out of range": lambda ws: (
        evaluate(f"checkpoint={ws.edited_checkpoint(lambda s: s['config']['eval'].update(success_window=0))}"),
        "last.pt: eval.success_window=0: must be >= 1"),
    "evaluate worlds=0": lambda ws: (evaluate(f"checkpoint={ws.checkpoint}", "worlds=0"), "worlds=0: must be >= 1"),
    "evaluate episodes_per_object=0": lambda ws: (
        evaluate(f"checkpoint={ws.checkpoint}", "episodes_per_object=0"), "episodes_per_object=0: must be null or >= 1"),
    "evaluate an odd video height": lambda ws: (
        evaluate(f"checkpoint={ws.checkpoint}", "video.episodes_per_object=1", "video.height=15"),
        "video.height=15: must be even and >= 16"),
    "evaluate robustness.masses=[0]": lambda ws: (
        evaluate(f"checkpoint={ws.checkpoint}", "robustness.masses=[0.0]"), "robustness.masses=[0.0]"),
    "evaluate noise=heavy noise.freeze_prob=2": lambda ws: (
        evaluate(f"checkpoint={ws.checkpoint}", "noise=heavy", "noise.freeze_prob=2"), "noise.freeze_prob=2.0"),
    "evaluate eval=paper with a window longer than the run's episodes": lambda ws: (
        evaluate(f"checkpoint={ws.checkpoint}", "eval=paper", "eval.success_window=500"),
        "eval.success_window=500: must be in [1, env.episode_steps=50]"),
    "evaluate eval=paper eval.perturbation_steps=0 with the stability test": lambda ws: (
        evaluate(f"checkpoint={ws.checkpoint}", "eval=paper", "eval.perturbation_steps=0"),
        "eval.perturbation_steps=0: must be >= 1 for the stability test"),
    "evaluate neither a checkpoint nor a sweep": lambda ws: (evaluate(), "give exactly one of checkpoint"),
    "evaluate a sweep folder that does not exist": lambda ws: (
        evaluate(f"sweep={ws.tmp / 'no_sweep'}"), "sweep dir not found"),
    "evaluate a sweep folder without runs": lambda ws: (
        evaluate(f"sweep={ws.folder('sweep')}"), "holds no run checkpoint"),
    "evaluate a sweep folder with a truncated run checkpoint": lambda ws: (
        evaluate(f"sweep={ws.write('sweep/0/checkpoints/last.pt', b'torn').parents[2]}"), "0/checkpoints/last.pt"),
    "evaluation.oracle env.episode_steps=0": lambda ws: (
        oracle_evaluation("experiment=smoke", "env.episode_steps=0", "--out", str(ws.tmp)), "env.episode_steps=0"),
    "evaluation.oracle --episodes-per-object 0": lambda ws: (
        oracle_evaluation("--episodes-per-object", "0"), "--episodes-per-object: must be >= 1, got 0"),
    "oracle_lift env.episode_steps=0": lambda ws: (scripted_oracle("env.episode_steps=0"), "env.episode_steps=0"),
    "oracle_lift env.physics_timestep=0": lambda ws: (scripted_oracle("env.physics_timestep=0"), "env.physics_timestep=0"),
    "oracle_lift a control step that is not whole physics steps": lambda ws: (
        scripted_oracle("env.control_timestep=0.003"), "env.control_timestep=0.003"),
    "oracle_lift yaws=0": lambda ws: (scripted_oracle("yaws=0"), "yaws=0: must be >= 1"),
    # The priors: keypoint files, images, videos, FrankMocap pickles, records and poses files.
    "priors measure-hand on keypoints of the wrong shape": lambda ws: (
        priors("measure-hand", str(ws.npy("hand.npy", (3, 20, 3))), "--out",
               str(ws.tmp / "h.json")), "hand.npy: expected (N, 21, 3) keypoints"),
    "priors measure-hand on a corrupt .npy": lambda ws: (
        priors("measure-hand", str(ws.write("hand.npy", b"\x93NUMPY garbage")), "--out", str(ws.tmp / "h.json")),
        "hand.npy: unreadable keypoints"),
    "priors bank with a corrupt human hand file": lambda ws: (
        priors("bank", "--human-hand", str(ws.write("hand.json", "{ torn")), "--out", str(ws.tmp / "bank.npz"),
               "--objects", "mug"), "hand.json: unreadable human hand file"),
    "priors estimate on a corrupt image": lambda ws: (
        priors("estimate", str(ws.write("mug/0001.jpg", "not an image")), "--out", str(ws.tmp / "r.npz")),
        "0001.jpg: cannot read the image"),
    "priors estimate on a corrupt video": lambda ws: (
        priors("estimate", str(ws.write("mug/clip.mp4", "not a video")), "--out", str(ws.tmp / "r.npz")),
        "clip.mp4: cannot open the video"),
    "priors estimate on a keypoint .json that is not JSON": lambda ws: (
        priors("estimate", str(ws.write("mug/pose.json", '{"keypoints": [[0, 0')), "--out", str(ws.tmp / "r.npz")),
        "pose.json: unreadable JSON"),
    "priors estimate on a keypoint .npy of the wrong shape": lambda ws: (
        priors("estimate", str(ws.npy("mug/pose.npy", (20, 3))), "--out", str(ws.tmp / "r.npz")),
        "pose.npy: expected keypoints of shape (21, 3)"),
    "priors estimate on a FrankMocap pickle that is not one": lambda ws: (
        priors("estimate", str(ws.write("pan/0.pkl", "x")), "--out", str(ws.tmp / "r.npz")),
        "0.pkl: unreadable FrankMocap pickle"),
    "priors estimate on a FrankMocap pickle with only a left hand": lambda ws: (
        priors("estimate", str(frankmocap_left_only(ws)), "--out", str(ws.tmp / "r.npz")),
        "0_prediction_result.pkl: only a left hand"),
    "priors estimate on a pickle that would run code": lambda ws: (
        priors("estimate", str(ws.write("pan/evil.pkl", pickle.dumps({"pred_output_list": [_Payload()]}))), "--out",
               str(ws.tmp / "r.npz")), "refusing to unpickle builtins.print"),
    "priors build on a file that is not a records file": lambda ws: (
        priors("build", str(ws.write("records.npz", "not a records file")), "--out", str(ws.tmp / "p.json"),
               "--poses", ""), "records.npz: not a records file"),
    "priors build --k 0": lambda ws: (priors("build", "r.npz", "--k", "0"), "--k: must be >= 1, got 0"),
    "priors tsne on a poses file that does not exist": lambda ws: (
        priors("tsne", str(ws.tmp / "poses.npz"), "--out", str(ws.tmp / "t.png")), "poses.npz: poses file not found"),
    # The report's run folders.
    "report a folder that does not exist": lambda ws: (report_runs(ws.tmp / "nowhere"), "not a directory"),
    "report a folder without runs": lambda ws: (report_runs(ws.tmp), "no run found in"),
    # The commands themselves: status, stderr.
    "command: python -m dexvip.train collector.total_frames=-5": lambda ws: (
        command("dexvip.train", "experiment=smoke", "collector.total_frames=-5", f"hydra.run.dir={ws.tmp}"),
        "collector.total_frames=-5: must be > 0"),
    "command: python -m dexvip.train with a run folder that cannot be created": lambda ws: (
        command("dexvip.train", "experiment=smoke", f"hydra.run.dir={UNCREATABLE}"),
        f"hydra.run.dir={UNCREATABLE}: cannot create the folder"),
    "command: python -m dexvip.train -m with a sweep folder that cannot be created": lambda ws: (
        command("dexvip.train", "-m", "experiment=smoke", "seed=0,1", f"hydra.sweep.dir={UNCREATABLE}"),
        f"hydra.sweep.dir={UNCREATABLE}: cannot create the folder"),
    "command: python -m dexvip.evaluate with a run folder that cannot be created": lambda ws: (
        command("dexvip.evaluate", f"checkpoint={ws.checkpoint}", f"hydra.run.dir={UNCREATABLE}"),
        f"hydra.run.dir={UNCREATABLE}: cannot create the folder"),
    "command: python -m dexvip.evaluation.oracle_lift with a run folder that cannot be created": lambda ws: (
        command("dexvip.evaluation.oracle_lift", "objects=smoke", f"hydra.run.dir={UNCREATABLE}"),
        f"hydra.run.dir={UNCREATABLE}: cannot create the folder"),
    "command: python -m dexvip.affordance with an output folder that cannot be created": lambda ws: (
        command("dexvip.affordance", "evaluate", f"out_dir={UNCREATABLE}"),
        f"hydra.run.dir={UNCREATABLE}: cannot create the folder"),
    "command: python -m dexvip.affordance evaluate on a corrupt model": lambda ws: (
        command("dexvip.affordance", "evaluate", f"train.checkpoint={ws.write('model.pt', GARBAGE)}", f"out_dir={ws.tmp}"),
        "model.pt cannot be read (UnpicklingError): torn or not a dexvip affordance model"),
    "command: python -m dexvip.affordance score on a corrupt model": lambda ws: (
        command("dexvip.affordance", "score", f"train.checkpoint={ws.write('model.pt', GARBAGE)}", f"out_dir={ws.tmp}"),
        "model.pt cannot be read (UnpicklingError)"),
    "priors estimate --out in a folder that cannot be created": lambda ws: (
        priors("estimate", str(ws.npy("mug/pose.npy", (21, 3))), "--out", f"{UNCREATABLE}/r.npz"),
        f"--out {UNCREATABLE}/r.npz: cannot create its folder"),
    "demos record --out in a folder that cannot be created": lambda ws: (
        demos("experiment=smoke", "--out", f"{UNCREATABLE}/d.npz"), f"--out {UNCREATABLE}/d.npz: cannot create its folder"),
    "evaluation.oracle --out that cannot be created": lambda ws: (
        oracle_evaluation("experiment=smoke", "--out", UNCREATABLE), f"--out {UNCREATABLE}: cannot create its folder"),
    "command: python -m dexvip.train resume=true without a checkpoint": lambda ws: (
        command("dexvip.train", "experiment=smoke", "resume=true", f"hydra.run.dir={ws.tmp}"),
        f"no checkpoint to resume at {ws.tmp / 'checkpoints' / 'last.pt'} (resume=auto"),
})


# ----- the test ---------------------------------------------------------------------------------------------


def failure(call: Callable[[], Any], capsys) -> tuple[str, str]:
    """How ``call`` ended on bad input: its one-line message and all it said (message, stdout, stderr). Fails the
    test if it succeeded; any exception but a ``UserError`` or ``SystemExit`` propagates with its traceback."""
    try:
        result = call()
    except UserError as error:
        return str(error), str(error)
    except SystemExit as error:
        assert error.code not in (0, None), "exited with status 0"
        captured = capsys.readouterr()
        said = captured.out + captured.err
        return (error.code if isinstance(error.code, str) else _last_line(captured.err)), said + str(error.code)
    if isinstance(result, subprocess.CompletedProcess):
        assert result.returncode != 0, result.stdout[-2000:]
        return _last_line(result.stderr), result.stdout + result.stderr
    assert isinstance(result, int) and not isinstance(result, bool) and result != 0, f"no error: returned {result!r}"
    captured = capsys.readouterr()
    return _last_line(captured.err), captured.out + captured.err


def _last_line(text: str) -> str:
    lines = text.strip().splitlines()
    return lines[-1] if lines else ""


# Cases whose last line itself must name the input at fault (not only a line printed before it): a command, and
# the hand-pose estimation, which skips bad files one by one and then finds nothing.
NAMED_ON_THE_LAST_LINE = ("command:", "priors estimate")


@pytest.mark.parametrize(
    "name", [pytest.param(name, marks=pytest.mark.slow) if name.startswith("command:") else name for name in CASES]
)
def test_bad_input_ends_in_one_line_naming_it(name, tmp_path, request, capsys):
    call, expected = CASES[name](Workspace(tmp_path, request))
    message, said = failure(call, capsys)
    assert "Traceback" not in said, said[-3000:]
    assert message and "\n" not in message, said[-3000:]
    assert expected in (message if name.startswith(NAMED_ON_THE_LAST_LINE) else said), said[-3000:]
