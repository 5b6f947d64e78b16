"""Developer sessions: ``nox -s tests``, ``nox -s lint``, ``nox -s bench``."""

from __future__ import annotations

import nox

nox.options.sessions = ["tests", "lint"]
PYTHON = "3.11"


@nox.session(python=PYTHON)
def tests(session: nox.Session) -> None:
    """The README's test command in a fresh virtual environment."""
    session.install("-e", ".[test,video]")
    session.run("python", "-m", "pytest", *session.posargs, env={"MUJOCO_GL": "egl"})


@nox.session(python=PYTHON)
def lint(session: nox.Session) -> None:
    session.install("ruff")
    session.run("ruff", "check", "src", "tests", "bench", "noxfile.py")


@nox.session(python=PYTHON)
def bench(session: nox.Session) -> None:
    """Benchmarks (not tests): each prints a table and a one-line summary."""
    session.install("-e", ".[test]")
    env = {"MUJOCO_GL": "egl"}
    session.run("python", "bench/env_speed.py", env=env)
    session.run("python", "bench/train_speed.py", env=env)
    session.run("python", "bench/retarget_roundtrip.py", env=env)
