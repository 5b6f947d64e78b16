"""Sweeps through Hydra's submitit launcher (``pip install -e ".[cluster]"``; ``hydra/launcher=slurm``,
``conf/hydra/launcher/slurm.yaml``, or the plugin's ``submitit_slurm`` / ``submitit_local``), whose jobs
submitit requeues on SLURM's preemption or pre-timeout signal.

A requeued job runs again with the same job number, so in the same folder (``hydra.sweep.subdir`` is the job
number), and with ``resume=auto`` (``ResumeAutoUnderSubmitit``) it continues its ``checkpoints/last.pt``.
Nothing here imports submitit: the training process only needs to know whether it runs as submitit's job.
``StopSignals`` is how a training run answers the signals that end or requeue it, under a scheduler or not.
"""

from __future__ import annotations

import functools
import logging
import os
import signal
from collections.abc import Callable
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, read_write

log = logging.getLogger("dexvip.cluster")
train_log = logging.getLogger("dexvip.train")

SUBMITIT_LAUNCHERS = "hydra_plugins.hydra_submitit_launcher."
RESUME_AUTO = "resume=auto"


def under_scheduler() -> bool:
    """Whether this process is a submitit job (``SUBMITIT_EXECUTOR``: ``slurm``, ``local``), which submitit
    requeues on ``requeue_signal()``, and whose SIGTERM it ignores (``StopSignals``)."""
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


class StopSignals:
    """What a training run does on SIGINT, SIGTERM and submitit's requeue signal while it collects and learns.

    SIGINT, SIGTERM: checkpoint after this batch and stop (``stop_signal``). In a submitit job, SIGTERM only
    checkpoints (``checkpoint_asked``): submitit ignores it, as it precedes the requeue signal on a preemption (or
    SLURM's own kill and requeue), and a job that exited on it would end unfinished, without a result, instead of
    requeued. ``progress`` gives the run's frames and those of its last checkpoint, for the requeue's message."""

    def __init__(self, progress: Callable[[], tuple[int, int]]):
        self._progress = progress
        self.stop_signal: int | None = None
        self.checkpoint_asked = False
        self.requeue_signalled = False
        self._previous: dict = {}

    def install(self) -> None:
        """Handle SIGINT and SIGTERM here, and the requeue signal where submitit has put its handler."""
        self._previous = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        if under_scheduler() and callable(submitit_handler := signal.getsignal(requeue_signal())):
            self._previous[requeue_signal()] = signal.signal(
                requeue_signal(), functools.partial(self._on_requeue, submitit_handler)
            )

    def take_back_sigterm(self) -> None:
        """Handle SIGTERM here again: ray.init (``collector=ray``) puts a handler of its own in place of this one."""
        signal.signal(signal.SIGTERM, self._on_signal)

    def restore(self) -> None:
        """The handlers there were before ``install``."""
        for s, handler in self._previous.items():
            signal.signal(s, handler)

    def _on_signal(self, signum, frame) -> None:
        del frame
        if signum == signal.SIGTERM and under_scheduler():
            self.checkpoint_asked = True
        else:
            self.stop_signal = signum

    def _on_requeue(self, submitit_handler, signum, frame) -> None:
        """submitit's requeue signal: log, then its handler requeues the job and ends this process at once (a
        batch may take longer than the notice before the time limit). Nothing is saved mid-batch: the requeued
        job continues from the last checkpoint (and so does a later ``resume=true`` if submitit does not requeue,
        after too many time-outs)."""
        frames, last_checkpoint = self._progress()
        train_log.warning("signal %d: submitit requeues this job at %d frames; it continues from the checkpoint at "
                          "%d frames", signum, frames, last_checkpoint)
        self.requeue_signalled = True
        submitit_handler(signum, frame)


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
