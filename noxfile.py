"""Sessions: ``nox -s paper`` (the main job), ``nox -s tests``, ``nox -s library``, ``nox -s lint``,
``nox -s bench``.

Runs on a fresh machine with nothing but the package registries: virtual
environments are made by uv from the Python that runs nox (uv never downloads
a Python build: ``UV_PYTHON_DOWNLOADS=never``), packages come from PyPI.
The YADE and ESyS-Particle engines are Debian packages driven as subprocesses
(``apt-get install -y yade esys-particle``; ``.ci/run`` does it); the test
session tests them when they are installed.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import nox

os.environ.setdefault("UV_PYTHON_DOWNLOADS", "never")
nox.options.default_venv_backend = "uv|virtualenv"
nox.options.sessions = ["lint", "tests"]
nox.options.reuse_existing_virtualenvs = True

PYTHON = f"{sys.version_info.major}.{sys.version_info.minor}"
ROOT = Path(__file__).parent


@nox.session(python=PYTHON)
def tests(session: nox.Session) -> None:
    """The test suite (installs the package as users do, not editable)."""
    session.install(".[test,distributed,report]")
    # pytest (not python -m pytest) so that the source folder shapematters/ does not shadow
    # the installed package, whose subpackages come from the top-level pipeline folders.
    session.run("pytest", "-q", "-p", "no:cacheprovider", *session.posargs,
                env={"MPLBACKEND": "Agg", "NUMBA_CACHE_DIR": str(ROOT / ".nox" / "numba-cache")})


@nox.session(python=PYTHON)
def lint(session: nox.Session) -> None:
    """ruff on the package, tests, benchmarks and this file."""
    session.install("ruff")
    session.run("ruff", "check", ".")


@nox.session(python=PYTHON)
def bench(session: nox.Session) -> None:
    """Benchmarks: every ``benchmarks/bench_*.py``; results to ``benchmarks/results/``."""
    session.install(".[distributed]")
    scripts = sorted((ROOT / "benchmarks").glob("bench_*.py"))
    if session.posargs:
        scripts = [s for s in scripts if any(p in s.stem for p in session.posargs)]
    for script in scripts:
        session.run("python", str(script), env={"MPLBACKEND": "Agg"})


@nox.session(python=PYTHON)
def paper(session: nox.Session) -> None:
    """The main job: the paper end to end (library, descriptors, DEM campaign, cube, report).

    Resumable: rerun after an interruption and finished runs are kept.  Extra
    arguments go to ``shapematters paper`` (e.g. ``nox -s paper -- --scheduler serial``).
    """
    session.install(".[distributed,report]")
    session.run("shapematters", "paper", *session.posargs,
                env={"MPLBACKEND": "Agg", "NUMBA_CACHE_DIR": str(ROOT / ".nox" / "numba-cache")})


@nox.session(python=PYTHON)
def library(session: nox.Session) -> None:
    """The first two stages only: the specimen library (data/specimens) and its descriptors."""
    session.install(".")
    session.run("shapematters", "specimens", "--out", "data/specimens")
    stls = sorted(str(p) for p in (ROOT / "data" / "specimens").glob("rock_*.stl"))
    session.run("shapematters", "descriptors", *stls, "--out", "data/descriptors.csv")
