"""Reading the project's own .npz files (DAPG's demonstrations, the affordance dataset) with one-line errors."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from dexvip.errors import UserError


def read_arrays(path: str | os.PathLike, what: str, how_to_make: str, error: type[UserError]) -> dict[str, np.ndarray]:
    """Every array of the .npz file at ``path`` (no pickles). A missing file raises ``error`` with
    "``<what>`` not found: <path> (``<how_to_make>``)", a torn or foreign one "``<what>`` <path> cannot be read
    (<exception type>)"."""
    path = Path(path)
    if not path.is_file():
        raise error(f"{what} not found: {path} ({how_to_make})")
    try:
        with np.load(path, allow_pickle=False) as data:
            return {key: data[key] for key in data.files}
    except Exception as failure:  # numpy raises several types for a torn or foreign file
        raise error(f"{what} {path} cannot be read ({type(failure).__name__})") from None
