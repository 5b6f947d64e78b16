"""Where a running training's CPU time goes: cores used by the training process and by each of its collector
processes, and the machine's idle cores, over one window of wall time.

A loop whose collectors wait while the learner updates leaves cores idle only if the update does not fill
them: the idle share is what overlapping collection with the update could win at most on this machine.

    python bench/cpu_share.py --pid <pid of python -m dexvip.train> --seconds 300

The last line is ``learner_cores=<x> collector_cores=<x> idle_cores=<x> cpus=<n>`` (cores: CPU seconds per
second of wall time; idle over the whole machine, whatever else runs on it).
"""

from __future__ import annotations

import argparse
import time

import psutil


def cpu_seconds(process: psutil.Process) -> float:
    times = process.cpu_times()
    return times.user + times.system


def collector_processes(trainer: psutil.Process) -> list[psutil.Process]:
    """The trainer's children that step worlds (TorchRL's collector processes are spawned workers); not
    multiprocessing's resource tracker."""
    children = trainer.children(recursive=True)
    return [c for c in children if "resource_tracker" not in " ".join(c.cmdline())]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pid", type=int, required=True, help="the training process (python -m dexvip.train)")
    parser.add_argument("--seconds", type=float, default=300.0, help="the window of wall time")
    args = parser.parse_args()
    trainer = psutil.Process(args.pid)
    collectors = collector_processes(trainer)
    before = {p.pid: cpu_seconds(p) for p in (trainer, *collectors)}
    idle_before = psutil.cpu_times().idle
    start = time.perf_counter()
    time.sleep(args.seconds)
    after = {p.pid: cpu_seconds(p) for p in (trainer, *collectors)}
    idle_after = psutil.cpu_times().idle
    wall = time.perf_counter() - start
    cores = {pid: (after[pid] - before[pid]) / wall for pid in before}
    for process in collectors:
        print(f"collector process {process.pid}: {cores[process.pid]:.3f} cores")
    print(f"training process {trainer.pid}: {cores[trainer.pid]:.3f} cores")
    collector_cores = sum(cores[p.pid] for p in collectors)
    print(f"learner_cores={cores[trainer.pid]:.3f} collector_cores={collector_cores:.3f} "
          f"idle_cores={(idle_after - idle_before) / wall:.3f} cpus={psutil.cpu_count()}")


if __name__ == "__main__":
    main()
