"""Every option of every config group composes against the schema; seed ranges expand."""

from __future__ import annotations

import sys

import pytest

from dexvip import paths
from dexvip.cli import check_group_choices, check_one_mode, expand_ranges
from tests.conftest import compose_config

GROUPS = sorted(p.name for p in paths.conf_dir().iterdir() if p.is_dir())
OPTIONS = [(group, option.stem) for group in GROUPS for option in sorted((paths.conf_dir() / group).glob("*.yaml"))]


def test_every_group_folder_has_options():
    assert {"env", "obs", "objects", "noise", "reward", "method", "agent", "logger", "experiment", "priors", "shaping"} <= set(GROUPS)


@pytest.mark.parametrize(("group", "option"), OPTIONS, ids=[f"{g}={o}" for g, o in OPTIONS])
def test_every_option_composes(group, option):
    cfg = compose_config(f"{group}={option}")
    assert cfg.env.episode_steps > 0 and cfg.agent.ppo.gamma == 0.99


@pytest.mark.parametrize(
    ("method", "reward"), [("dexvip", "full"), ("graff", "aff"), ("touch", "touch"), ("com", "com"), ("noprior", "succ"), ("dapg", "succ")]
)
def test_methods_set_their_reward_unless_the_command_line_does(method, reward):
    cfg = compose_config(f"method={method}")
    assert cfg.reward.name == cfg.method.reward == reward
    assert compose_config(f"method={method}", "reward=aff_touch").reward.name == "aff_touch"


METHODS = [option for group, option in OPTIONS if group == "method"]
EXPERIMENTS = [option for group, option in OPTIONS if group == "experiment"]
# The reward fields a method chooses; every other reward field belongs to the experiment (its shaping).
METHOD_WEIGHTS = {"name", "succ", "aff", "pose", "touch", "com"}


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_every_method_gets_the_same_shaping_under_one_experiment(experiment):
    shared = []
    for method in METHODS:
        cfg = compose_config(f"experiment={experiment}", f"method={method}")
        reward = {k: v for k, v in cfg.reward.items() if k not in METHOD_WEIGHTS}
        shared.append((cfg.shaping.name, cfg.critic.name, cfg.env.action_mode, reward, cfg.agent))
    assert all(entry == shared[0] for entry in shared), experiment


def test_the_paper_experiment_has_no_shaping_and_the_quickstart_names_its_own():
    graff = compose_config("experiment=paper", "method=graff")
    assert graff.shaping.name == "none"
    weights = {k: graff.reward[k] for k in ("succ", "aff", "pose", "touch", "com", "lift", "table")}
    assert weights == {"succ": 1.0, "aff": 1.0, "pose": 0.0, "touch": 0.0, "com": 0.0, "lift": 0.0, "table": 0.0}
    assert graff.reward.aff_threshold == 0.0
    quick = compose_config("method=graff")
    assert quick.shaping.name == "cpu"
    assert (quick.reward.lift, quick.reward.table, quick.reward.touch_fraction_threshold) == (20.0, 1.0, 0.1)
    assert (quick.reward.succ, quick.reward.aff, quick.reward.pose) == (1.0, 1.0, 0.0)


def test_the_quickstart_starts_the_noise_once_the_policy_grasps_and_the_paper_from_the_first_frame():
    quick = compose_config("noise=heavy")
    assert quick.noise.name == "heavy" and list(quick.noise.ramp_success) == [0.1, 0.3]
    assert quick.noise.ramp_success_every_object and list(quick.noise.ramp_success_deadline) == [1_000_000, 1_200_000]
    assert (quick.collector.normalize_observations_until, quick.agent.ppo.lr_schedule.value) == (1_000_000, "adaptive")
    paper = compose_config("experiment=paper", "noise=heavy")
    assert (paper.collector.normalize_observations_until, paper.agent.ppo.lr_schedule.value) == (None, "constant")
    assert quick.noise.proprio_std == compose_config("experiment=paper", "noise=heavy").noise.proprio_std
    for overrides in (["experiment=paper"], ["noise_schedule=full"], ["noise.ramp_success=null"]):
        cfg = compose_config("noise=heavy", *overrides)
        assert cfg.noise.ramp_success is None and cfg.noise.ramp_frames is None, overrides


def test_the_quickstart_critic_reads_the_true_state_with_a_bounded_update_and_the_paper_is_one_override_away():
    quick = compose_config("noise=heavy")
    assert (quick.critic.name, quick.agent.model.critic_inputs.value, quick.agent.ppo.max_kl) == (
        "asymmetric", "true_state_shared_encoder", 0.1)
    paper = compose_config("experiment=paper")
    for cfg in (compose_config("noise=heavy", "critic=paper"), paper):
        assert (cfg.critic.name, cfg.agent.model.critic_inputs.value, cfg.agent.ppo.max_kl) == ("paper", "observed", None)
    # The command line's keys win over the group's.
    assert compose_config("agent.ppo.max_kl=0.05").agent.ppo.max_kl == 0.05


def test_seed_ranges_expand_into_a_multirun():
    assert expand_ranges(["seed=0..3", "noise=heavy"]) == ["--multirun", "seed=range(0,4)", "noise=heavy"]
    assert expand_ranges(["-m", "seed=2..3"]) == ["-m", "seed=range(2,4)"]
    assert expand_ranges(["seed=1"]) == ["seed=1"]
    with pytest.raises(SystemExit):
        expand_ranges(["seed=3..1"])


def sweep_jobs(argv: list[str]) -> list[list[str]]:
    """The job overrides Hydra's basic sweeper makes of a multirun command line (after ``expand_ranges``)."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    overrides = OverridesParser.create().parse_overrides([a for a in argv if a not in ("-m", "--multirun")])
    (batch,) = BasicSweeper.split_arguments(overrides, max_batch_size=None)
    return batch


@pytest.mark.parametrize(("sugar", "hydra_sweep", "seeds"), [("seed=0..1", "seed=range(0,2)", [0, 1]),
                                                             ("seed=-1..2", "seed=range(-1,3)", [-1, 0, 1, 2])])
def test_a_seed_range_sweeps_the_jobs_of_hydras_range_sweep(sugar, hydra_sweep, seeds):
    hydra_argv = ["-m", hydra_sweep, "noise=heavy"]
    assert expand_ranges(hydra_argv) == hydra_argv  # Hydra's own syntax is left to Hydra
    sugar_argv = expand_ranges([sugar, "noise=heavy"])
    assert sugar_argv[0] == "--multirun"
    jobs = [[f"seed={s}", "noise=heavy"] for s in seeds]
    assert sweep_jobs(sugar_argv) == sweep_jobs(hydra_argv) == jobs
    assert sweep_jobs(["-m", "seed=" + ",".join(map(str, seeds)), "noise=heavy"]) == jobs


MODES = "give one of --run, --multirun, --cfg, --info, --shell-completion"


@pytest.mark.parametrize(("argv", "message"), [
    (["-m", "seed=0,1", "--info"], f"error: --multirun and --info: {MODES}"),
    (["seed=0..3", "--cfg", "job"], f"error: --multirun and --cfg: {MODES} (seed=a..b is a multirun)"),
    (["--run", "--cfg", "hydra"], f"error: --run and --cfg: {MODES}"),
])
def test_two_of_hydras_modes_end_on_one_line(argv, message):
    with pytest.raises(SystemExit) as exit_info:
        check_one_mode(expand_ranges(argv), argv)
    assert str(exit_info.value.code) == message
    for one_mode in (["--cfg", "job", "seed=1"], ["-m", "seed=0,1"], ["seed=0..1"], ["--info"]):
        check_one_mode(expand_ranges(one_mode), one_mode)


def test_a_wrong_type_fails_at_composition():
    with pytest.raises(Exception, match="lr"):
        compose_config("agent.ppo.lr=fast")


def test_the_quickstart_evaluates_the_best_of_its_last_three_checkpoints():
    quick = compose_config("experiment=quickstart")
    assert (quick.checkpoint_interval, quick.checkpoints_kept, quick.eval.select_from) == (200_000, 3, 3)
    assert quick.collector.total_frames - 2 * quick.checkpoint_interval == 1_400_000
    paper = compose_config("experiment=paper")
    assert (paper.checkpoints_kept, paper.eval.select_from) == (0, 1)


def test_the_comparison_preset_trains_as_the_main_job_and_only_resumes_and_evaluates_longer():
    from omegaconf import OmegaConf

    for method in ("graff", "dapg"):
        quick = _leaves(OmegaConf.to_container(compose_config("experiment=quickstart", f"method={method}"), resolve=True))
        compare = _leaves(OmegaConf.to_container(compose_config("experiment=compare", f"method={method}"), resolve=True))
        changed = {key: (quick.get(key), compare.get(key)) for key in quick.keys() | compare.keys()
                   if quick.get(key) != compare.get(key)}
        assert changed == {"resume": (False, "auto"), "eval.after_training_episodes_per_object": (4, 20)}, method
    assert compose_config("experiment=compare").eval.selection_episodes_per_object == 10


def _leaves(node, prefix=""):
    if isinstance(node, dict):
        return {key: value for name, child in node.items() for key, value in _leaves(child, f"{prefix}{name}.").items()}
    return {prefix.rstrip("."): node}


def test_paper_cpu_is_the_paper_with_only_the_scale_changed():
    from omegaconf import OmegaConf

    paper = _leaves(OmegaConf.to_container(compose_config("experiment=paper"), resolve=True))
    paper_cpu = _leaves(OmegaConf.to_container(compose_config("experiment=paper_cpu"), resolve=True))
    changed = {key for key in paper.keys() | paper_cpu.keys() if paper.get(key) != paper_cpu.get(key)}
    scale = {"collector.total_frames", "collector.frames_per_batch", "collector.workers",
             "collector.worlds_per_worker", "checkpoint_interval"}
    assert changed - scale and all(key.startswith("objects.") for key in changed - scale), sorted(changed)
    assert paper_cpu["objects.set"] == "quick" and paper_cpu["collector.total_frames"] == 1_800_000
    assert paper_cpu["obs.name"] == paper["obs.name"] and paper_cpu["shaping.name"] == paper["shaping.name"]


@pytest.mark.parametrize("argv", [["seed=1", "--cfg", "job"], ["--cfg", "job", "seed=1"], ["--info"], ["-m", "seed=0,1"], []])
def test_an_added_override_joins_the_command_lines_own(monkeypatch, argv):
    from hydra._internal.utils import get_args_parser

    from dexvip.cli import add_override

    monkeypatch.setattr(sys, "argv", ["train.py", *argv])
    add_override("+x=1")
    parsed = get_args_parser().parse_args(sys.argv[1:])
    given = get_args_parser().parse_args(argv)
    assert parsed.overrides == ["+x=1", *given.overrides]
    assert (parsed.cfg, parsed.info, parsed.multirun) == (given.cfg, given.info, given.multirun)


@pytest.mark.parametrize("arg, named", [("objects=quick_contactdb", None), ("noise=none,heavy", None), ("noise=null", None),
                                        ("seed=3", None), ("reward.lift=2", None), ("objects=nope", "objects=nope"),
                                        ("noise=none,loud", "noise=loud")])
def test_a_group_option_that_does_not_exist_ends_the_program_on_one_line(arg, named):
    if named is None:
        check_group_choices([arg], paths.conf_dir())
        return
    with pytest.raises(SystemExit) as exit_info:
        check_group_choices([arg], paths.conf_dir())
    text = str(exit_info.value.code)
    group = named.split("=")[0]
    assert text.startswith(f"error: {named}: no such option (conf/{group}/{named.split('=')[1]}.yaml); known: ")
    assert "\n" not in text
    assert text.split("known: ")[1].split(", ") == sorted(f.stem for f in (paths.conf_dir() / group).glob("*.yaml"))
