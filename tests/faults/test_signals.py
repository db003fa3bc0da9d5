"""Signals at random points of packing, stepping and cube writing; two processes on one
campaign directory.  Each case runs the real command line in a fresh interpreter
(``faults.signals``) and then the same command again, which must finish the campaign with
a cube identical to that of an uninterrupted run (byte for byte, or apart from its
``wall_time`` where the runs take real time).

After SIGINT the program stops with one line (exit 130; SIGTERM, as ``scancel`` sends,
143) and leaves no temporary file;
after SIGKILL nothing can run, so the checks are that every visible file is whole and
that the rerun removes what the killed writes left.  The delays are drawn from a seeded
generator inside each stage's window (printed in the test ids).
"""

from __future__ import annotations

import shutil
import signal

import numpy as np
import pytest

from faults import signals
from faults.fixtures import box, toy_library

RNG = np.random.default_rng(15)
INTERRUPTED = "shapematters: interrupted; finished work is saved, rerun the same command to resume"

#: (stage, the command's extra options, its preludes, window of the delay in s)
TOY = ["run", "--specimen-dir", "specs", "--out", "camp", "--backends", "toy", "--replicates", "1",
       "--scheduler",
       "serial"]
NUMBA = ["run", "--specimen-dir", "specs", "--out", "camp", "--backends", "numba",
         "--replicates", "1",
         "--scheduler", "serial", "--particles-across", "5", "--modes", "static"]
STAGES = {
    "packing": (TOY + ["--particles-across", "8"], 2.0),
    "stepping": (NUMBA, 2.0),
    "cube": (TOY + ["--particles-across", "4"], 0.8),
}
CASES = [(stage, sig, float(RNG.uniform(0.0, STAGES[stage][1])))
         for stage in STAGES for sig in (signal.SIGINT, signal.SIGKILL)]
CASES.append(("packing", signal.SIGTERM, float(RNG.uniform(0.0, STAGES["packing"][1]))))
#: The one line and exit status of a signal the program can answer (``shapematters.cli``).
ANSWERED = {signal.SIGINT: (INTERRUPTED, 130),
            signal.SIGTERM: (INTERRUPTED.replace("interrupted", "terminated"), 143)}


def assert_same_cube(path, reference) -> None:
    """The same cube: byte for byte when the runs record no wall time (the toy backends),
    else identical apart from ``wall_time``, the one variable outside the cube's identity
    (``shapematters.cube``)."""
    import xarray as xr

    from shapematters import cube

    if path.read_bytes() == reference.read_bytes():
        return
    xr.testing.assert_identical(cube.read_cube(path).drop_vars("wall_time"),
                                cube.read_cube(reference).drop_vars("wall_time"))


def answer(err: str) -> list[str]:
    """The lines of ``err`` apart from the program's one-line warnings (a coarse resolution
    warns before the runs start)."""
    return [line for line in err.strip().splitlines()
            if not line.startswith("shapematters: warning: ")]


def _library(root, stage):
    if stage == "stepping":  # two small boxes at 5 particles across: a few hundred particles
        box(root / "specs" / "rock_001.stl", (8.0, 7.0, 6.0))
        box(root / "specs" / "rock_002.stl", (9.0, 7.0, 5.0))
    else:
        toy_library(root, packed=False)


@pytest.fixture(scope="module")
def references(tmp_path_factory):
    """The cube of each stage's command, run once without a signal."""
    made = {}

    def reference(stage):
        if stage not in made:
            root = tmp_path_factory.mktemp(f"reference-{stage}")
            _library(root, stage)
            outcome = signals.run(STAGES[stage][0], root)
            assert outcome.status == 0, outcome.err
            made[stage] = root / "camp" / "cube.nc"
        return made[stage]
    return reference


@pytest.mark.slow
@pytest.mark.parametrize(("stage", "sig", "delay"), CASES,
                         ids=[f"{s}-{signal.Signals(g).name}-{d:.2f}s" for s, g, d in CASES])
def test_a_signal_loses_nothing_and_the_rerun_finishes_identically(stage, sig, delay, tmp_path,
                                                                    references):
    _library(tmp_path, stage)
    argv = STAGES[stage][0]
    # a cube write pauses (a slow disk) until the signal, which so lands inside it however
    # slowly the machine goes; the other stages' cube writes pause 1.5 s
    env = {"SHAPEMATTERS_FAULT_PAUSE_S": "600" if stage == "cube" else "1.5"}
    if stage == "cube":  # a finished campaign whose cube is being rewritten
        assert signals.run(argv, tmp_path).status == 0
        (tmp_path / "camp" / "cube.nc").unlink()
    hit = signals.interrupt(argv, tmp_path, stage, delay, sig, env=env)
    assert hit.marked, f"the command never reached {stage}: {hit.err[-500:]}"
    assert "Traceback" not in hit.err and "Fatal Python error" not in hit.err, hit.err
    if hit.status == 0:  # the command finished before the signal: nothing to judge
        pytest.skip(f"the {stage} stage ended within {delay:.2f} s")
    assert signals.unreadable_outputs(tmp_path) == []  # every visible file is whole
    if sig in ANSWERED:
        line, status = ANSWERED[sig]
        assert hit.status == status, hit.err
        assert answer(hit.err) == [line]
        assert signals.leftovers(tmp_path) == []
    else:
        assert hit.status == -signal.SIGKILL
    rerun = signals.run(argv, tmp_path, env={"SHAPEMATTERS_FAULT_PAUSE_S": "0"})
    assert rerun.status == 0, rerun.err
    assert signals.leftovers(tmp_path) == []
    assert_same_cube(tmp_path / "camp" / "cube.nc", references(stage))


SLOW = ["run", "--specimen-dir", "specs", "--out", "camp", "--backends", "slowtoy",
        "--replicates", "1",
        "--scheduler", "serial", "--particles-across", "4"]


@pytest.mark.slow
def test_two_processes_on_one_campaign_directory(tmp_path):
    """The second is refused at once while the first runs; once the first is gone (even
    killed), the directory is free again and the campaign ends as if never shared."""
    toy_library(tmp_path)
    reference = tmp_path / "reference"
    shutil.copytree(tmp_path / "specs", reference / "specs")
    shutil.copytree(tmp_path / "camp", reference / "camp")
    assert signals.run(SLOW, reference, env={"SHAPEMATTERS_SLOW_TOY_S": "0"}).status == 0
    hold = {"SHAPEMATTERS_SLOW_TOY_HOLD": "1"}  # the first runs until it is killed
    first = signals.start(SLOW, tmp_path, env=hold)
    readers = [signals._Reader(first.stdout, None), signals._Reader(first.stderr, "stepping")]
    for reader in readers:
        reader.start()
    assert signals._wait_for_mark(first, readers[1], 600), \
        f"the first process never started a run: {''.join(readers[1].lines)[-500:]}"
    second = signals.run(SLOW, tmp_path, env=hold)
    assert second.status == 1
    assert second.err.strip().splitlines() == [
        f"shapematters: error: camp is in use by another shapematters process (pid {first.pid});"
        " wait for it to finish or use another --out"]
    assert second.out == ""
    first.send_signal(signal.SIGKILL)
    assert signals.finish(first, readers).status == -signal.SIGKILL
    again = signals.run(SLOW, tmp_path, env={"SHAPEMATTERS_SLOW_TOY_S": "0"})
    assert again.status == 0, again.err
    assert_same_cube(tmp_path / "camp" / "cube.nc", reference / "camp" / "cube.nc")
    assert not (tmp_path / "camp" / "campaign.lock").exists()


@pytest.mark.slow
def test_ctrl_c_on_a_local_dask_cluster_is_one_line(tmp_path):
    """Ctrl-C in a terminal reaches every process of the job: the client and the Dask
    workers.  One line, exit 130, no temporary file, and the rerun finishes the cube.  The
    runs hold until the signal, so it meets them running however slowly the machine goes."""
    toy_library(tmp_path)
    argv = [*SLOW[:-4], "--scheduler", "local", "--workers", "2", "--particles-across", "4"]
    hit = signals.interrupt(argv, tmp_path, "stepping", 1.0, signal.SIGINT, group=True,
                            env={"SHAPEMATTERS_SLOW_TOY_HOLD": "1"})
    assert hit.marked and hit.status == 130, hit.err
    assert answer(hit.err) == [INTERRUPTED]
    assert signals.leftovers(tmp_path) == [] and signals.unreadable_outputs(tmp_path) == []
    rerun = signals.run(argv, tmp_path, env={"SHAPEMATTERS_SLOW_TOY_S": "0"})
    assert rerun.status == 0, rerun.err
    assert "cube with 6 run(s)" in rerun.out
