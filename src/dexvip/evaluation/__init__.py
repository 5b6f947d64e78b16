"""Evaluation of a trained policy with the paper's protocol (Sec. 4, Supp. E.2), the work behind
``python -m dexvip.evaluate`` and the evaluation at the end of training: :mod:`.protocol` schedules the
episodes, :mod:`.worlds` builds the evaluation's worlds, :mod:`.policies` loads and adapts the policy,
:mod:`.rollout` runs and scores the episodes (with :mod:`.posture` for the Posture metric and
:mod:`dexvip.evaluation.metrics` for the rest), :mod:`.writers` and :mod:`.tables` write and print the results,
:mod:`.robustness` adds the mass × scale grid, :mod:`.runs` evaluates a checkpoint, a trainer or a sweep, and
:mod:`.cli` is the Hydra entry point on the schema of :mod:`.config`.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported; worker processes inherit it
