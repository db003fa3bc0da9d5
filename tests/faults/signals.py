"""Signals at chosen stages of a running command, in a fresh interpreter.

The prelude ``marks`` makes the program say where it is on stderr: ``MARK packing NAME``
as a specimen's packing starts, ``MARK stepping`` as a Numba run's first chunk starts
(the slow toy backend prints its own), and ``MARK cube`` once the cube's temporary file
is written, just before it is renamed into place (the prelude then pauses
``SHAPEMATTERS_FAULT_PAUSE_S`` seconds, a slow disk, so that a signal can land inside the
write).  :func:`interrupt` waits for a mark, waits a drawn delay more (a random point of
that stage), sends the signal and collects what the process left.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from faults import harness


def prelude_marks(patch) -> None:
    import xarray as xr

    from shapematters.backends import specimen as specimen_module
    from shapematters.backends.bpm import simulation

    def say(text: str) -> None:
        print(f"MARK {text}", file=sys.stderr, flush=True)

    from_mesh = specimen_module.Specimen.from_mesh.__func__

    def marked_from_mesh(cls, mesh_or_path, *args, **kwargs):
        say(f"packing {kwargs.get('name', '')}")
        return from_mesh(cls, mesh_or_path, *args, **kwargs)

    patch.setattr(specimen_module.Specimen, "from_mesh", classmethod(marked_from_mesh))
    chunk = simulation.L.run_chunk

    def marked_chunk(*args):
        if args[9] == 0:  # step 0: the run's first chunk
            say("stepping")
        return chunk(*args)

    patch.setattr(simulation.L, "run_chunk", marked_chunk)
    to_netcdf = xr.Dataset.to_netcdf

    def slow_cube_write(self, path=None, *args, **kwargs):
        out = to_netcdf(self, path, *args, **kwargs)
        if path is not None and Path(path).name.startswith(".cube.nc."):
            say("cube")
            time.sleep(float(os.environ.get("SHAPEMATTERS_FAULT_PAUSE_S", "0")))
        return out

    patch.setattr(xr.Dataset, "to_netcdf", slow_cube_write)


@dataclasses.dataclass
class Outcome:
    status: int
    out: str
    err: str  # without the MARK lines
    marked: bool  # the mark was seen before the signal


def start(argv: list[str], cwd: Path, preludes=("toy", "marks"), env=None) -> subprocess.Popen:
    case = harness.Case("signal", argv[0], "signal", lambda r: argv, 0, preludes=preludes)
    environment = {**os.environ, "PYTHONFAULTHANDLER": "1", **(env or {})}
    return subprocess.Popen([*harness.subprocess_command(case), *argv], cwd=cwd, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=environment,
                            start_new_session=True)


class _Reader(threading.Thread):
    """Collects a stream's lines and notes when one starts with ``MARK <stage>``."""

    def __init__(self, stream, stage: str | None):
        super().__init__(daemon=True)
        self.stream, self.stage = stream, stage
        self.lines: list[str] = []
        self.seen = threading.Event()

    def run(self) -> None:
        for line in self.stream:
            self.lines.append(line)
            if self.stage and line.startswith(f"MARK {self.stage}"):
                self.seen.set()


def finish(proc: subprocess.Popen, readers, timeout_s: float = 900) -> Outcome:
    try:
        proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    for reader in readers:
        reader.join(timeout=30)
    out, err = ("".join(r.lines) for r in readers)
    err = "".join(line for line in err.splitlines(keepends=True) if not line.startswith("MARK "))
    return Outcome(proc.returncode, out, err, readers[1].seen.is_set())


def run(argv: list[str], cwd: Path, preludes=("toy", "marks"), env=None) -> Outcome:
    """Run to the end, no signal."""
    proc = start(argv, cwd, preludes, env)
    readers = [_Reader(proc.stdout, None), _Reader(proc.stderr, None)]
    for reader in readers:
        reader.start()
    return finish(proc, readers)


def interrupt(argv: list[str], cwd: Path, stage: str, delay_s: float, sig: int,
              preludes=("toy", "marks"), env=None, group: bool = False,
              timeout_s: float = 900) -> Outcome:
    """Run, and send ``sig`` ``delay_s`` after the first ``MARK <stage>`` (to the process
    group with ``group``, as a terminal's Ctrl-C reaches every process of a job)."""
    proc = start(argv, cwd, preludes, env)
    readers = [_Reader(proc.stdout, None), _Reader(proc.stderr, stage)]
    for reader in readers:
        reader.start()
    if _wait_for_mark(proc, readers[1], timeout_s):
        time.sleep(delay_s)
        if proc.poll() is None:
            if group:
                os.killpg(proc.pid, sig)
            else:
                proc.send_signal(sig)
    return finish(proc, readers, timeout_s)


def _wait_for_mark(proc: subprocess.Popen, reader: _Reader, timeout_s: float) -> bool:
    """Whether the mark came within ``timeout_s``; False as soon as the process has ended
    without it (a command that failed early is judged at once, not after the timeout)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if reader.seen.wait(timeout=0.2):
            return True
        if proc.poll() is not None:
            reader.join(timeout=5)  # its last lines may still be in the pipe
            return reader.seen.is_set()
    return False


def leftovers(root: Path) -> list[Path]:
    return [p for p in root.rglob(".*") if harness.ATOMIC_LEFTOVER.match(p.name)]


def unreadable_outputs(root: Path) -> list[str]:
    """Visible run files, packings and cubes under ``root`` that cannot be read whole."""
    from shapematters import cube
    from shapematters.backends import Specimen
    from shapematters.errors import InputError

    bad = []
    for path in sorted(root.rglob("*")):
        if path.name.startswith(".") or not path.is_file():
            continue
        try:
            if path.suffix == ".npz":
                Specimen.load(path)
            elif path.name == "cube.nc":
                cube.read_cube(path)
            elif path.suffix == ".nc":
                cube.read_run(path)
        except InputError as err:
            bad.append(f"{path.relative_to(root)}: {err}")
    return bad
