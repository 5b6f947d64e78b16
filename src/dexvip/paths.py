"""Where the project's files live: the repository checkout, its committed assets, its Hydra configs, the cache.

The package uses a src layout (``<repo>/src/dexvip/paths.py``), so the checkout is two folders above the package.
An install that is not an editable checkout should point ``DEXVIP_ASSETS`` at a copy of ``assets/``.
"""

from __future__ import annotations

import os
from pathlib import Path

ASSETS_ENV = "DEXVIP_ASSETS"
CACHE_ENV = "DEXVIP_CACHE"


def repo_root() -> Path:
    """The repository checkout this module was imported from."""
    return Path(__file__).resolve().parents[2]


def assets_dir() -> Path:
    """Committed generated data (objects, pose bank, priors): ``$DEXVIP_ASSETS`` if set, else ``<repo>/assets``."""
    override = os.environ.get(ASSETS_ENV)
    return Path(override).expanduser() if override else repo_root() / "assets"


def resolve_in_repo(path: str | None) -> str | None:
    """``path`` as given if it is absolute or exists, else relative to the repository (default paths in
    ``conf/`` are relative to it, so a run started elsewhere still finds them)."""
    if path is None:
        return None
    candidate = Path(path).expanduser()
    if candidate.is_absolute() or candidate.exists():
        return str(candidate)
    in_repo = repo_root() / candidate
    return str(in_repo if in_repo.exists() else candidate)


def conf_dir() -> Path:
    """Hydra config groups: ``<repo>/conf``."""
    return repo_root() / "conf"


def cache_dir() -> Path:
    """Recomputable data (e.g. convex decompositions): ``$DEXVIP_CACHE`` if set, else ``~/.cache/dexvip``."""
    override = os.environ.get(CACHE_ENV)
    if override:
        return Path(override).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "dexvip"


def code_version() -> str | None:
    """The checkout's commit (``git describe --always --dirty``: ``-dirty`` when files differ from it), or None
    outside a git checkout."""
    import subprocess

    try:
        done = subprocess.run(["git", "-C", str(repo_root()), "describe", "--always", "--dirty"],
                              capture_output=True, text=True, timeout=10, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() or None


def prepare_output(path: str | os.PathLike, option: str, folder: bool = False) -> Path:
    """Create the folder an output goes to (``path`` itself with ``folder``, else its parent) before any work is
    done, so that an output that cannot be written is a one-line error naming ``option`` and the path at once,
    not a traceback after the work."""
    from dexvip.errors import UserError

    path = Path(path)
    try:
        (path if folder else path.parent).mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UserError(f"{option} {path}: cannot create its folder ({error.strerror or error})") from None
    return path
