"""Human hand-pose priors (DexVIP Sec. 3.2, Supp. C, D): estimation, retargeting, consensus, priors file.

Training reads the priors file named by config ``priors.path``::

    from dexvip.priors import load_priors
    target = load_priors(cfg.priors.path).target_pose("mug")   # (30,), order dexvip.sim.adroit_model.JOINTS

The pipeline runs as ``python -m dexvip.priors <subcommand>`` (see :mod:`dexvip.priors.__main__`).
"""

from dexvip.priors.priors_file import ObjectPrior, Priors, PriorsFileError, PriorsFileNotFound, load_priors

__all__ = ["ObjectPrior", "Priors", "PriorsFileError", "PriorsFileNotFound", "load_priors"]
