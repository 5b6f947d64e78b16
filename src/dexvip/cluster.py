"""Sweeps through Hydra's submitit launcher (``pip install -e ".[cluster]"``; ``hydra/launcher=slurm``,
``conf/hydra/launcher/slurm.yaml``, or the plugin's ``submitit_slurm`` / ``submitit_local``), whose jobs
submitit requeues on SLURM's preemption or pre-timeout signal.

A requeued job runs again with the same job number, so in the same folder (``hydra.sweep.subdir`` is the job
number), and with ``resume=auto`` (``ResumeAutoUnderSubmitit``) it continues its ``checkpoints/last.pt``.
Nothing here imports submitit: the training process only needs to know whether it runs as submitit's job.
"""

from __future__ import annotations

import logging
import os
import signal
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, read_write

log = logging.getLogger("dexvip.cluster")

SUBMITIT_LAUNCHERS = "hydra_plugins.hydra_submitit_launcher."
RESUME_AUTO = "resume=auto"


def under_scheduler() -> bool:
    """Whether this process is a submitit job (``SUBMITIT_EXECUTOR``: ``slurm``, ``local``), which submitit
    requeues on ``requeue_signal()``, and whose SIGTERM it ignores (``Trainer._on_signal``)."""
    return bool(os.environ.get("SUBMITIT_EXECUTOR"))


def requeue_signal() -> signal.Signals:
    """The signal on which submitit checkpoints and requeues its job: USR2 unless ``SUBMITIT_PREEMPT_SIGNAL``
    names another. SLURM sends it ``hydra.launcher.signal_delay_s`` before the time limit (``--signal``), and on
    a preemption where the cluster sends the job's signal."""
    return signal.Signals[f"SIG{os.environ.get('SUBMITIT_PREEMPT_SIGNAL', 'USR2')}"]


def start_resource_tracker_deaf_to_requeue() -> None:
    """Start multiprocessing's resource tracker (which unlinks the semaphores and shared memory of this process
    and its collector processes once they end) with the requeue signal blocked. SLURM signals every process of
    the job, and the tracker, which ignores SIGINT and SIGTERM only, would die of USR2 and be restarted with
    tracebacks about what it lost; blocked, the signal stays pending in it. A no-op if it already runs."""
    from multiprocessing import resource_tracker

    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {requeue_signal()})
    try:
        resource_tracker.ensure_running()
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)


def sets_resume(overrides: list[str]) -> bool:
    """Whether command-line overrides set ``resume`` (``resume=``, ``+resume=``, ``++resume=``, ``~resume``)."""
    return any(override.split("=", 1)[0].lstrip("+~") == "resume" for override in overrides)


class ResumeAutoUnderSubmitit(Callback):
    """Gives every job of a multirun through a submitit launcher ``resume=auto`` unless the command line sets
    ``resume``, so that a requeued job continues its checkpoint without being asked (``conf/config.yaml``,
    ``hydra.callbacks``).

    An override, appended before the sweep splits the command line into jobs: the launch log's job lines and each
    job's ``.hydra/overrides.yaml`` and ``config.yaml`` show it, and ``resume=false`` (start over) or ``true``
    given by hand still wins. A value in the launcher presets cannot do this: Hydra composes its own config groups
    before the app's config, whose ``resume: false`` (for runs started by hand) would replace it, and the plugin's
    own presets would need it too."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        del kwargs
        if not str(config.hydra.launcher.get("_target_", "")).startswith(SUBMITIT_LAUNCHERS):
            return
        overrides = config.hydra.overrides.task
        if sets_resume(list(overrides)):
            return
        with read_write(config.hydra.overrides):
            overrides.append(RESUME_AUTO)
        log.info("submitit launcher: every job gets %s (a requeued job continues its checkpoint; resume=false on the "
                 "command line starts each anew)", RESUME_AUTO)
