"""Atomic file output and the processed/skipped summary shared by every stage of the pipeline."""

from __future__ import annotations

import collections
import dataclasses
import io
import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any


def write_atomic(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and ``os.replace``.

    A crash or an error leaves either the old file or the new one, never a truncated file.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    # mkstemp creates the file 0600: give it the mode an ordinary write would (the old file's, else umask's).
    if target.exists():
        mode = target.stat().st_mode & 0o777
    else:
        umask = os.umask(0)
        os.umask(umask)
        mode = 0o666 & ~umask
    handle, temp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())
        os.chmod(temp_name, mode)
        os.replace(temp_name, target)
    except BaseException:
        Path(temp_name).unlink(missing_ok=True)
        raise
    return target


def write_json_atomic(path: str | os.PathLike, payload: Any) -> Path:
    """``payload`` as indented JSON (strict: NaN and infinity are refused), written atomically."""
    text = json.dumps(payload, indent=1, allow_nan=False) + "\n"
    return write_atomic(path, text.encode("utf-8"))


def write_with_buffer(path: str | os.PathLike, writer: Callable[[io.BytesIO], None]) -> Path:
    """Run ``writer`` on an in-memory buffer (e.g. ``np.savez``, ``fig.savefig``) and write it atomically."""
    buffer = io.BytesIO()
    writer(buffer)
    return write_atomic(path, buffer.getvalue())


@dataclasses.dataclass
class Summary:
    """Counts what a stage processed and what it skipped, with one reason per skipped item.

    ``skip`` prints the one-line message at once (so the user sees it next to the item), ``text`` gives the
    closing summary: processed and skipped counts, and the skipped items grouped by reason.
    """

    stage: str
    echo: Callable[[str], None] | None = print
    processed: int = 0
    skipped: list[tuple[str, str]] = dataclasses.field(default_factory=list)

    def ok(self, count: int = 1) -> None:
        self.processed += count

    def skip(self, item: str, reason: str) -> None:
        self.skipped.append((item, reason))
        if self.echo is not None:
            self.echo(f"skipped {item}: {reason}")

    def note(self, message: str) -> None:
        """Information about an item that was processed (e.g. a video's detection count)."""
        if self.echo is not None:
            self.echo(f"note {message}")

    def skipped_text(self, limit: int = 3) -> str:
        """The skipped items with their reasons on one line (the first ``limit``, then how many more)."""
        shown = "; ".join(f"{item}: {reason}" for item, reason in self.skipped[:limit])
        more = len(self.skipped) - limit
        return shown + (f"; and {more} more" if more > 0 else "")

    def text(self) -> str:
        lines = [f"{self.stage}: processed {self.processed}, skipped {len(self.skipped)}"]
        by_reason = collections.Counter(_reason_kind(reason) for _, reason in self.skipped)
        for kind, count in by_reason.most_common():
            lines.append(f"  {count} x {kind}")
        return "\n".join(lines)


def _reason_kind(reason: str) -> str:
    """The part of a reason before any detail after ':' (groups "no hand detected" across files)."""
    return reason.split(":", 1)[0]
