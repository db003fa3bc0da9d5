"""The fault corpus's machinery: run one case, look at everything it left, name the outcome.

A :class:`Case` builds its files in an empty folder (``setup``, which returns the command
line), runs one ``shapematters`` command there and says what a correct program does:
exit 0 (the fault is handled, e.g. a corrupt run file recomputed with a note), 1 (a
one-line error) or 2 (a usage error).  :func:`classify` then names the outcome, the first
that applies, in this order:

``traceback``  an exception escaped the program, or it died of a signal (a segfault);
``hang``       it did not end within the case's time limit;
``data lost``  a file that existed before (the user's, or finished work) was changed or
               removed, other than the outputs the command may rewrite (``outputs``);
``partial output``  a refused command left a new file, or any command left the temporary
               file of an atomic write;
``silent wrong result``  it exited 0 where it should have refused, or its result fails the
               case's own check;
``unclear error``  it refused, but not in one line naming the problem (extra lines, a
               placeholder such as ``{path}`` left in the text, colour codes, another
               message than the case expects), or refused what it should have handled;
``clean``      everything the case asks.

Cases run in this process (``run_in_process``: fast, used by the suite) or in a fresh
interpreter (``run_in_subprocess``: used for the figures of an older checkout, where a
case may hang).  Preludes are set-ups of the program itself that a case needs (the toy
backend registered, a small stand-in library for ``paper``); both runners apply them.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import io
import os
import re
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

#: Outcomes, in the order :func:`classify` tests them (``clean`` last).
OUTCOMES = ("traceback", "hang", "data lost", "partial output", "silent wrong result",
            "unclear error", "clean")
#: The temporary name of an interrupted atomic write (``tempfile.mkstemp`` beside the target).
ATOMIC_LEFTOVER = re.compile(r"^\..+\.[a-z0-9_]{8}(\.[A-Za-z0-9]+)?$")
#: A format field left in a message (a missing ``f`` prefix).
PLACEHOLDER = re.compile(r"\{[a-z_][a-z0-9_]*(![rs])?\}")
ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")
TESTS = Path(__file__).resolve().parents[1]


@dataclasses.dataclass(frozen=True)
class Case:
    """One fault: how to make it, what the command line is, what a correct program does."""

    name: str
    command: str
    fault: str  # "input", "option", "path", "campaign", "library", "signal", "concurrency"
    setup: Callable[[Path], list[str]]
    expect: int  # exit status of a correct program: 0, 1 or 2
    message: str = ""  # regex the error line (exit 1, 2) or the output (exit 0) must match
    #: Glob patterns (relative to the case folder) of files the command may write or rewrite.
    outputs: tuple[str, ...] = ()
    #: After the command: returns a problem ("silent wrong result") or None.
    check: Callable[[Path, Run], str | None] | None = None
    preludes: tuple[str, ...] = ("toy",)
    timeout_s: float = 300.0
    #: The defects of issue 15 this case reproduces (it failed before their fix).
    defects: tuple[int, ...] = ()


@dataclasses.dataclass
class Run:
    status: int | None  # None: hung
    out: str
    err: str
    crashed: bool  # an exception escaped, or a signal ended the process


# ------------------------------------------------------------------------------ preludes
def _boxes_library(out_dir, progress=None, **options):
    """A four-box stand-in for the 19-specimen library (the stages after it are real)."""
    import trimesh

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for k in range(4):
        path = out_dir / f"rock_{k + 1:03d}.stl"
        if not path.exists():
            trimesh.creation.box((10.0, 8.0 + k, 6.0 + 0.5 * k)).export(path)


def prelude_toy(patch) -> None:
    from shapematters import backends

    patch.setitem(backends.REGISTRY, "toy", "toy_backend:ToyBackend")
    patch.setitem(backends.REGISTRY, "slowtoy", "faults.slow_toy:SlowToyBackend")


def prelude_boxes(patch) -> None:
    from shapematters.descriptors import library

    patch.setattr(library, "build_library", _boxes_library)


def prelude_marks(patch) -> None:
    from faults.signals import prelude_marks as marks

    marks(patch)


PRELUDES = {"toy": prelude_toy, "boxes": prelude_boxes, "marks": prelude_marks}


class _DirectPatch:
    """monkeypatch's setitem/setattr for a fresh interpreter (nothing to undo)."""

    @staticmethod
    def setitem(mapping, key, value):
        mapping[key] = value

    @staticmethod
    def setattr(target, name, value):
        setattr(target, name, value)


# ------------------------------------------------------------------------------ running
def run_in_process(case: Case, root: Path, argv: list[str], patch) -> Run:
    """``shapematters.cli.main(argv)`` here, with the preludes applied through ``patch``."""
    from shapematters.cli import main

    for name in case.preludes:
        PRELUDES[name](patch)
    out, err = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    crashed = False
    os.chdir(root)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                status = main(argv)
            except SystemExit as exc:  # argparse: usage errors and --help
                status = exc.code if isinstance(exc.code, int) else 1
            except BaseException as exc:  # noqa: BLE001 - that is the outcome we look for
                import traceback

                traceback.print_exc(file=err)
                crashed, status = True, -1
                if isinstance(exc, KeyboardInterrupt):
                    raise
    finally:
        os.chdir(cwd)
    crashed = crashed or "internal error" in err.getvalue()
    return Run(status, out.getvalue(), err.getvalue(), crashed)


DRIVER = """
import sys
sys.path.insert(0, {tests!r})
from faults import harness
for name in {preludes!r}:
    harness.PRELUDES[name](harness._DirectPatch)
from shapematters.cli import main
sys.exit(main(sys.argv[1:]))
"""


def subprocess_command(case: Case) -> list[str]:
    code = DRIVER.format(tests=str(TESTS), preludes=tuple(case.preludes))
    return [sys.executable, "-c", code]


def run_in_subprocess(case: Case, root: Path, argv: list[str]) -> Run:
    """The case in a fresh interpreter (a hang is ended after ``case.timeout_s``)."""
    proc = subprocess.Popen([*subprocess_command(case), *argv], cwd=root, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        out, err = proc.communicate(timeout=case.timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, 9)
        out, err = proc.communicate()
        return Run(None, out, err, False)
    status = proc.returncode
    return Run(status, out, err, is_crash(status, err))


def is_crash(status: int, err: str) -> bool:
    """A traceback, a bug reported as one (``internal error``), or death by a signal."""
    return (status < 0 or status not in (0, 1, 2, 130, 143)
            or "Traceback (most recent call last)" in err or "internal error" in err)


# ------------------------------------------------------------------------------ judging
def snapshot(root: Path) -> dict[str, str]:
    """Relative path -> SHA-256 of every file under ``root``."""
    found = {}
    for path in sorted(root.rglob("*")):
        if path.is_file() and not path.is_symlink():
            found[path.relative_to(root).as_posix()] = hashlib.sha256(
                path.read_bytes()).hexdigest()
    return found


def _matches(path: str, patterns: tuple[str, ...]) -> bool:
    from fnmatch import fnmatch

    return any(fnmatch(path, pattern) for pattern in patterns)


def error_problem(case: Case, run: Run) -> str | None:
    """What is wrong with a refusal's message, or None."""
    lines = [line for line in run.err.splitlines() if line.strip()]
    if not lines:
        return "no message"
    if run.status == 1:
        # the error is the last line; lines before it may only be the program's own one-line
        # reports (a warning, a skipped or repaired mesh), never a third party's output
        if not lines[-1].startswith("shapematters: error: ") or \
                any(not line.startswith("shapematters: ") for line in lines[:-1]):
            return f"not one line: {run.err[-300:]!r}"
        line = lines[-1]
    else:  # argparse: usage lines, then "shapematters CMD: error: ..."
        line = lines[-1]
        if ": error: " not in line:
            return f"no error line: {run.err[-300:]!r}"
    if PLACEHOLDER.search(line):
        return f"a placeholder left in the message: {line!r}"
    if ANSI.search(line):
        return f"colour codes in the message: {line!r}"
    if case.message and not re.search(case.message, line):
        return f"another message than expected ({case.message!r}): {line!r}"
    return None


def classify(case: Case, root: Path, before: dict[str, str], run: Run) -> tuple[str, str]:
    """(outcome, detail) of one case (see the module docstring)."""
    after = snapshot(root)
    if run.crashed:
        return "traceback", run.err.strip().splitlines()[-1] if run.err.strip() else \
            f"exit {run.status}"
    if run.status is None:
        return "hang", f"no answer in {case.timeout_s:.0f} s"
    changed = [p for p, digest in before.items()
               if after.get(p) != digest and not _matches(p, case.outputs)]
    if changed:
        return "data lost", f"changed or removed: {', '.join(changed[:4])}"
    leftovers = [p for p in after if ATOMIC_LEFTOVER.match(Path(p).name) and p not in before]
    new = [p for p in after if p not in before]
    if leftovers:
        return "partial output", f"temporary files left: {', '.join(leftovers[:4])}"
    if run.status != 0 and new and case.expect != 0:
        return "partial output", f"a refused command wrote {', '.join(new[:4])}"
    if run.status == 0 and case.expect != 0:
        return "silent wrong result", f"exit 0 where it should refuse: {run.out[-200:]!r}"
    if run.status == 0 and case.message and not re.search(case.message, run.out + run.err):
        return "silent wrong result", f"output lacks {case.message!r}: {run.out[-300:]!r}"
    if run.status == 0 and case.check is not None:
        problem = case.check(root, run)
        if problem:
            return "silent wrong result", problem
    if run.status != 0:
        problem = error_problem(case, run)
        if problem:
            return "unclear error", problem
        if case.expect == 0:
            return "unclear error", f"refused what it should handle: {run.err.strip()!r}"
        if run.status != case.expect:
            return "unclear error", f"exit {run.status}, expected {case.expect}"
    return "clean", ""


def run_case(case: Case, root: Path, patch=None, in_process: bool = True) -> tuple[str, str]:
    """Set up, run and classify ``case`` in the empty folder ``root``."""
    root.mkdir(parents=True, exist_ok=True)
    argv = case.setup(root)
    before = snapshot(root)
    start = time.monotonic()
    if in_process:
        run = run_in_process(case, root, argv, patch)
    else:
        run = run_in_subprocess(case, root, argv)
    outcome, detail = classify(case, root, before, run)
    return outcome, f"{detail} ({time.monotonic() - start:.1f} s)".strip()
