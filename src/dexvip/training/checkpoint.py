"""Checkpoints: one file holding everything a run needs to continue exactly, written atomically."""

from __future__ import annotations

import copy
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import torch

from dexvip.errors import UserError

CHECKPOINT_VERSION = 1


class CheckpointError(UserError):
    """A checkpoint that is missing, torn, or does not fit the run that loads it."""


def on_cpu(value: Any) -> Any:
    """``value`` with every tensor in it (through dicts, lists and tuples) on the CPU: a checkpoint of a learner
    on a GPU then loads on a machine without one. Dicts keep their type and attributes (a state dict's
    ``_metadata``); CPU tensors are not copied."""
    if isinstance(value, torch.Tensor):
        return value.cpu()
    if isinstance(value, dict):
        moved = copy.copy(value)
        moved.update((key, on_cpu(item)) for key, item in value.items())
        return moved
    if isinstance(value, (list, tuple)):
        return type(value)(on_cpu(item) for item in value)
    return value


def save_checkpoint(path: str | os.PathLike, state: dict[str, Any]) -> None:
    """Write ``state`` (its tensors on the CPU, ``on_cpu``) to ``path`` through a temporary file in the same
    folder and a rename, so a crash mid-write leaves the previous checkpoint intact."""
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, tmp = tempfile.mkstemp(prefix=path.name, suffix=".tmp", dir=path.parent)
        os.close(handle)
        torch.save({"version": CHECKPOINT_VERSION, **on_cpu(state)}, tmp)
        os.replace(tmp, path)
    except OSError as error:  # a full disk, an unwritable or missing folder: the previous checkpoint stays
        raise CheckpointError(f"cannot write checkpoint {path}: {_os_error_text(error)}") from None
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)


def _os_error_text(error: OSError) -> str:
    """The reason, and the path at fault when the system names one (e.g. a file where a folder should be)."""
    reason = error.strerror or str(error)
    return f"{reason} ({error.filename})" if error.filename and not str(error.filename).endswith(".tmp") else reason


def load_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """Read a checkpoint written by ``save_checkpoint``; one-line ``CheckpointError`` otherwise."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint not found: {path}")
    try:
        state = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as error:  # torch raises many types for a torn or foreign file
        raise CheckpointError(f"checkpoint {path} cannot be read ({type(error).__name__}): torn or not a dexvip checkpoint") from None
    if not isinstance(state, dict) or state.get("version") != CHECKPOINT_VERSION:
        raise CheckpointError(f"checkpoint {path} is not a dexvip checkpoint of version {CHECKPOINT_VERSION}")
    return state


def mismatch_text(error: Exception, limit: int = 400) -> str:
    """A state-dict loading error on one line: torch names the missing and unexpected keys on the lines after
    its first, which alone says only "Error(s) in loading state_dict"."""
    text = " ".join(str(error).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def check_complete(state: dict[str, Any], keys: tuple[str, ...], path: str | os.PathLike) -> None:
    """Refuse a checkpoint that lacks any of ``keys`` (written by another version of this code, or by hand)."""
    missing = [key for key in keys if key not in state]
    if missing:
        raise CheckpointError(f"checkpoint {path} lacks {', '.join(missing)}: not written by this version of dexvip")


def check_compatible(state: dict[str, Any], obs: str, path: str | os.PathLike) -> None:
    """Refuse a checkpoint trained with another observation setup than ``obs``, or that does not say which."""
    try:
        saved = state["config"]["obs"]["name"]
    except (KeyError, TypeError):
        raise CheckpointError(f"checkpoint {path} holds no config.obs.name: not a dexvip run checkpoint") from None
    if saved != obs:
        raise CheckpointError(f"checkpoint {path} was trained with obs={saved}, not obs={obs}")


SNAPSHOT_PREFIX = "frames_"


def snapshot_path(checkpoint_dir: str | os.PathLike, frames: int) -> Path:
    """The frame-stamped copy of a run's checkpoint at ``frames`` collected frames."""
    return Path(checkpoint_dir) / f"{SNAPSHOT_PREFIX}{frames:010d}.pt"


def kept_snapshots(checkpoint_dir: str | os.PathLike) -> list[Path]:
    """A run's frame-stamped checkpoints (``snapshot_path``), oldest first."""
    return sorted(Path(checkpoint_dir).glob(f"{SNAPSHOT_PREFIX}[0-9]*.pt"))


def keep_snapshot(checkpoint: str | os.PathLike, frames: int, keep: int) -> Path:
    """Copy ``checkpoint`` to its frame-stamped name beside it (atomically, as ``save_checkpoint`` writes) and
    delete all but the newest ``keep`` copies."""
    checkpoint = Path(checkpoint)
    target = snapshot_path(checkpoint.parent, frames)
    tmp = None
    try:
        handle, tmp = tempfile.mkstemp(prefix=target.name, suffix=".tmp", dir=checkpoint.parent)
        os.close(handle)
        shutil.copyfile(checkpoint, tmp)
        os.replace(tmp, target)
        for old in kept_snapshots(checkpoint.parent)[:-keep]:
            old.unlink()
    except OSError as error:
        raise CheckpointError(f"cannot write checkpoint {target}: {_os_error_text(error)}") from None
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
    return target
