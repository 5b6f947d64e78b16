"""Command-line conveniences shared by the Hydra entry points."""

from __future__ import annotations

import functools
import os
import re
import sys
from collections.abc import Callable

from hydra.experimental.callback import Callback

_RANGE = re.compile(r"^(?P<key>[\w.]*seed)=(?P<low>-?\d+)\.\.(?P<high>-?\d+)$")


def expand_ranges(argv: list[str]) -> list[str]:
    """Rewrite ``seed=a..b`` (both ends included) into Hydra's sweep ``seed=range(a,b+1)`` and switch on multirun:
    ``seed=0..3`` is sugar for ``-m seed='range(0,4)'``, the same four jobs (seeds 0, 1, 2, 3) under the same
    job overrides.

    Hydra's own sweeps (``-m seed=0,1,2,3``, ``-m seed='range(0,4)'``) pass through unchanged.
    """
    out, expanded = [], False
    for arg in argv:
        match = _RANGE.match(arg)
        if match:
            low, high = int(match["low"]), int(match["high"])
            if high < low:
                raise SystemExit(f"error: {arg}: the range's end is below its start")
            out.append(f"{match['key']}=range({low},{high + 1})")
            expanded = True
        else:
            out.append(arg)
    if expanded and not ({"-m", "--multirun"} & set(out)):
        out.insert(0, "--multirun")
    return out


_GROUP_CHOICE = re.compile(r"^(?P<group>[a-z_]+)=(?P<options>[\w,]+)$")


def check_group_choices(argv: list[str], conf_dir) -> None:
    """End the program on one line for a ``group=option`` (or a sweep ``group=a,b``) of a config group of
    ``conf_dir`` that has no such option, naming the file looked for and the known options; Hydra's own message
    spans a screen of search paths."""
    for arg in argv:
        match = _GROUP_CHOICE.match(arg)
        folder = conf_dir / match["group"] if match else None
        if folder is None or not folder.is_dir():
            continue
        known = sorted(f.stem for f in folder.glob("*.yaml"))
        for option in match["options"].split(","):
            if option not in known and option != "null":
                raise SystemExit(f"error: {match['group']}={option}: no such option "
                                 f"(conf/{match['group']}/{option}.yaml); known: {', '.join(known)}")


# Hydra's modes, of which a command line takes one (its parser's names, the flags as a user writes them).
_MODES = {"run": "--run", "multirun": "--multirun", "cfg": "--cfg", "info": "--info",
          "shell_completion": "--shell-completion"}


def check_one_mode(argv: list[str], given: list[str] | None = None) -> None:
    """End the program on one line for a command line with two of Hydra's modes (``--multirun --cfg job``, or
    ``seed=0..3``, a multirun, with ``--info``), which Hydra rejects with a traceback. ``given``: the command
    line before :func:`expand_ranges`, to say where ``seed=a..b`` made it a multirun."""
    from hydra._internal.utils import get_args_parser

    parsed, _ = get_args_parser().parse_known_args(argv)
    chosen = [flag for name, flag in _MODES.items() if getattr(parsed, name)]
    if len(chosen) > 1:
        by_range = given is not None and "--multirun" in chosen and not {"-m", "--multirun"} & set(given)
        raise SystemExit(f"error: {' and '.join(chosen)}: give one of {', '.join(_MODES.values())}"
                         + (" (seed=a..b is a multirun)" if by_range else ""))


def prepare_argv() -> None:
    """Apply ``expand_ranges`` to ``sys.argv`` before Hydra parses it, then ``check_one_mode`` and
    ``check_group_choices``."""
    from dexvip import paths

    given = sys.argv[1:]
    sys.argv[1:] = expand_ranges(given)
    check_one_mode(sys.argv[1:], given)
    check_group_choices(sys.argv[1:], paths.conf_dir())


def add_override(override: str) -> None:
    """Put ``override`` into ``sys.argv`` beside the command line's own overrides: Hydra's parser takes them as
    one run of positional arguments, so one appended after a flag (``seed=1 --cfg job``) would be rejected, and
    one after ``--info`` would be read as its value."""
    from hydra._internal.utils import get_args_parser

    given, _ = get_args_parser().parse_known_args(sys.argv[1:])
    at = sys.argv.index(given.overrides[0], 1) if given.overrides else 1
    sys.argv.insert(at, override)


def run_hydra(config_name: str, task: Callable, schemas: dict[str, type] | None = None) -> None:
    """Run ``task`` as a Hydra app on ``conf/<config_name>.yaml``, with ``schemas`` registered in Hydra's
    ConfigStore first (so the YAML can extend them in its defaults list) and ``seed=a..b`` expanded."""
    import hydra

    from dexvip import paths
    from dexvip.warning_filters import ignore_unavoidable_warnings

    ignore_unavoidable_warnings()
    prepare_argv()
    add_override(f"+hydra.callbacks.writable_output_dir._target_={__name__}.WritableOutputDirectory")
    register_schemas(schemas or {})
    hydra.main(config_path=str(paths.conf_dir()), config_name=config_name, version_base="1.3")(one_line_errors(task))()


class WritableOutputDirectory(Callback):
    """Creates a run's (or a sweep's) output folder before Hydra does: one that cannot be created (a read-only or
    virtual file system, a file in the way) ends the program on one line naming the key and the folder, where
    Hydra's own attempt would print a traceback. Every entry point of ``run_hydra`` has it."""

    def on_run_start(self, config, **kwargs) -> None:
        _make_output_dir(config.hydra.run.dir, "hydra.run.dir")

    def on_multirun_start(self, config, **kwargs) -> None:
        _make_output_dir(config.hydra.sweep.dir, "hydra.sweep.dir")


def _make_output_dir(folder: str, key: str) -> None:
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as error:
        raise SystemExit(f"error: {key}={folder}: cannot create the folder ({error.strerror or error})") from None


def one_line_errors(task: Callable) -> Callable:
    """``task`` with a ``UserError`` (bad input: a file, key or object at fault) ending the program with its
    one-line message instead of a traceback."""
    from dexvip.errors import UserError

    @functools.wraps(task)
    def wrapped(cfg):
        try:
            return task(cfg)
        except UserError as error:
            raise SystemExit(f"error: {error}") from None

    return wrapped


def register_schemas(schemas: dict[str, type]) -> None:
    """Store structured-config schemas in Hydra's ConfigStore under the given names."""
    from hydra.core.config_store import ConfigStore

    for name, node in schemas.items():
        ConfigStore.instance().store(name=name, node=node)
