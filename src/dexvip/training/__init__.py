"""Training a grasping policy, the work behind ``python -m dexvip.train``: :mod:`.loop` is the ``Trainer``, one
PPO iteration after another over the parts that follow.

- :mod:`.collectors` builds TorchRL's collector (in this process, in collector processes or on Ray actors,
  :mod:`.ray_collection`) and keeps the learner's env in step with the workers';
- :mod:`.resume` restores a run from its checkpoint (or starts one from another run's, ``init_from``) and says
  what a checkpoint holds; :mod:`.checkpoint` is the file format, atomic writes and frame-stamped snapshots;
- :mod:`.cluster` handles the signals that stop, checkpoint or requeue a run (Ctrl-C, SIGTERM, submitit's
  requeue signal on SLURM) and gives a sweep's jobs ``resume=auto``;
- :mod:`.records` writes each iteration's metrics (``metrics.jsonl`` and TorchRL's logger) from the batch's
  episodes (:mod:`.episodes`);
- :mod:`.pretraining` is the behaviour cloning of ``method=dapg`` and ``method=bc`` on the demonstrations of
  :mod:`.demos`;
- :mod:`.run_header` describes the run at its start, and :mod:`.seeds` derives the seeds of its iterations.
"""
