"""The third-party warnings that this code cannot avoid, ignored in one place, each by its message."""

from __future__ import annotations

import warnings


def ignore_unavoidable_warnings() -> None:
    """Ignore the warnings that TorchRL gives about its own code or about a layout this code chose. Called by
    every entry point and at the start of every worker process (a spawned process starts with Python's own
    filters)."""
    # Importing dm_control's composer runs warnings.simplefilter("always", DeprecationWarning), which would put
    # its filter ahead of the ones below: imported first (a no-op when already imported).
    import dm_control.composer  # noqa: F401

    # torchrl.collectors defines TorchRL's own legacy weight updaters on a base class it deprecates, when it is
    # imported; this code passes weight_sync_schemes. The warning is attributed to the ABCMeta frame (module
    # "abc"), so only its message and category can name it.
    warnings.filterwarnings(
        "ignore", message=r"Creating \w+ which inherits from WeightUpdaterBase is deprecated", category=DeprecationWarning
    )
    # The worlds of a batched env share one set of normaliser statistics (reduce_batch_dims=True), a layout that
    # TorchRL supports but calls experimental.
    warnings.filterwarnings(
        "ignore",
        message=r"Support of \w+ for containers with non-empty batch-size is experimental",
        category=UserWarning,
        module=r"torchrl\.envs\.transforms\.vecnorm",
    )
