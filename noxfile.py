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


#: What ``nox -s bench`` runs, in order: (script in benchmarks/, its arguments).  The engine
#: bench runs the engines on the disk and the block with the per-core ratios against
#: ESyS-Particle and YADE (``--ratios``: no scaling in N); the main job is timed from a fresh
#: clone as ``paper --quick`` (one packing per specimen).  Both finish in minutes; the full
#: versions take hours here and are run by hand: ``python benchmarks/bench_engine.py`` (the
#: scaling to 200 000 particles) and ``python benchmarks/bench_paper.py`` (the default job).
BENCH = (("bench_descriptors.py", ()), ("bench_analysis.py", ()),
         ("bench_engine.py", ("--ratios",)), ("bench_paper.py", ("--quick",)))


@nox.session(python=PYTHON)
def bench(session: nox.Session) -> None:
    """Benchmarks (:data:`BENCH`); results to ``benchmarks/results/``.

    ``nox -s bench -- engine paper`` runs only the scripts whose names contain a word given.
    ``bench_report.py`` needs a results cube and is run by hand (``python
    benchmarks/bench_report.py CUBE``).
    """
    session.install(".[distributed]")
    scripts = [(name, args) for name, args in BENCH
               if not session.posargs or any(p in name for p in session.posargs)]
    env = {"MPLBACKEND": "Agg", "NUMBA_CACHE_DIR": str(ROOT / ".nox" / "numba-cache")}
    for name, args in scripts:
        session.run("python", str(ROOT / "benchmarks" / name), *args, env=env)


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
