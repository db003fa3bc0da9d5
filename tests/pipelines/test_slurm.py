"""Scale-out on a real scheduler: a one-node SLURM cluster started by the test session.

Debian's ``slurm-wlm`` and ``munge`` (installed by ``.ci/run``) run here as a private
cluster: a munge daemon with its own key and socket, ``slurmctld`` and ``slurmd`` with a
configuration, ports, spool and state of their own in a temporary folder, so nothing of
the machine's own SLURM (if any) is touched.  A small campaign runs through
dask-jobqueue on two worker jobs; one job is cancelled (``scancel``) while it is in the
middle of a run.  The campaign still finishes, and its cube is byte-identical to the same
campaign run locally.  Without slurm-wlm and munge (or without root, which ``slurmd``
needs) the tests are skipped with that reason.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from faults.fixtures import toy_library, toy_registered

from shapematters.errors import SetupError
from shapematters.pipelines.campaign import Campaign, CampaignConfig

DAEMONS = ("munged", "mungekey", "slurmctld", "slurmd", "sbatch", "squeue", "scancel", "sinfo")
MISSING = [name for name in DAEMONS if shutil.which(name) is None
           and not Path("/usr/sbin", name).exists()]
TESTS = Path(__file__).resolve().parents[1]

pytestmark = [
    pytest.mark.skipif(bool(MISSING), reason=f"SLURM is not installed here ({', '.join(MISSING)} "
                       "missing): apt-get install slurm-wlm munge, as .ci/run does"),
    pytest.mark.skipif(os.geteuid() != 0, reason="slurmd of a private one-node cluster needs "
                       "root"),
]


def _tool(name: str) -> str:
    return shutil.which(name) or str(Path("/usr/sbin", name))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


SLURM_CONF = """\
ClusterName=shapematters-test
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={ctld_port}
SlurmdPort={d_port}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={root}/munge/munge.socket
StateSaveLocation={root}/state
SlurmdSpoolDir={root}/spool
SlurmctldPidFile={root}/slurmctld.pid
SlurmdPidFile={root}/slurmd.pid
SlurmctldLogFile={root}/log/slurmctld.log
SlurmdLogFile={root}/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/builtin
MpiDefault=none
ReturnToService=2
InactiveLimit=0
KillWait=5
NodeName=testnode NodeAddr=127.0.0.1 NodeHostname={host} CPUs={cpus} RealMemory=4000 \
State=UNKNOWN
PartitionName=test Nodes=testnode Default=YES MaxTime=INFINITE State=UP
"""


@pytest.fixture(scope="module")
def slurm(tmp_path_factory):
    """A private one-node SLURM cluster; yields the environment its commands need."""
    root = tmp_path_factory.mktemp("slurm")
    for sub in ("munge", "state", "spool", "log"):
        (root / sub).mkdir()
    (root / "munge").chmod(0o700)
    subprocess.run([_tool("mungekey"), "--create", "--keyfile", str(root / "munge" / "key"),
                    "--force"], check=True, capture_output=True)
    host = socket.gethostname().split(".")[0]
    conf = root / "slurm.conf"
    conf.write_text(SLURM_CONF.format(host=host, root=root, ctld_port=_free_port(),
                                      d_port=_free_port(), cpus=max(os.cpu_count() or 2, 2)))
    env = {**os.environ, "SLURM_CONF": str(conf)}
    started: list[subprocess.Popen] = []
    logs = []

    def daemon(*argv):
        log = open(root / "log" / f"{Path(argv[0]).name}.out", "w")  # noqa: SIM115
        logs.append(log)
        started.append(subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT))

    try:
        daemon(_tool("munged"), "--foreground", "--force",
               f"--socket={root}/munge/munge.socket", f"--key-file={root}/munge/key",
               f"--log-file={root}/log/munged.log", f"--pid-file={root}/munge/munged.pid",
               f"--seed-file={root}/munge/seed")
        _wait(lambda: (root / "munge" / "munge.socket").exists(), 60, "munged")
        daemon(_tool("slurmctld"), "-D", "-i", "-f", str(conf))
        daemon(_tool("slurmd"), "-D", "-f", str(conf), "-N", "testnode")
        _wait(lambda: subprocess.run([_tool("sinfo"), "-h", "-o", "%T"], env=env, text=True,
                                     capture_output=True).stdout.strip() == "idle", 120,
              "the SLURM node", root)
        yield env
    finally:
        for proc in reversed(started):
            proc.terminate()
        for proc in reversed(started):
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for log in logs:
            log.close()


def _wait(ready, timeout_s: float, what: str, root: Path | None = None) -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if ready():
            return
        time.sleep(0.5)
    detail = ""
    if root is not None:
        detail = "; ".join(p.read_text()[-300:] for p in sorted((root / "log").glob("*")))
    pytest.fail(f"{what} did not start in {timeout_s:.0f} s {detail}")


def _campaign(**kw) -> Campaign:
    """The campaign of the working directory's ``specs``, in ``camp`` (relative paths, so
    that two campaigns in two folders record the same configuration; a SLURM job starts
    in the folder it was submitted from)."""
    return Campaign("camp", CampaignConfig(specimen_dir="specs", backends=("slowtoy",),
                                           replicates=1, **kw))


def _cancel_a_job_mid_run(env, logs: Path, runs: Path, cancelled: list, stop: threading.Event):
    """scancel the first worker job seen running a run that has not finished."""
    while not stop.is_set():
        jobs = subprocess.run(["squeue", "-h", "-o", "%i %T"], env=env, text=True,
                              capture_output=True).stdout.split("\n")
        for line in filter(None, jobs):
            job, state = line.split()
            log = next(iter(logs.glob(f"*{job}.err")), None)
            if state != "RUNNING" or log is None:
                continue
            marks = [m.split()[2:4] for m in log.read_text().splitlines()
                     if m.startswith("MARK stepping")]
            if marks and not (runs / marks[-1][1] / f"{marks[-1][0]}.nc").exists():
                subprocess.run(["scancel", job], env=env, check=True)
                cancelled.append((job, tuple(marks[-1])))
                return
        time.sleep(0.2)


def _too_long(signum, frame):
    raise TimeoutError("the SLURM campaign did not finish in 20 min")


@pytest.mark.slow
def test_campaign_on_slurm_survives_a_cancelled_worker_job(slurm, tmp_path, monkeypatch):
    for key, value in slurm.items():
        monkeypatch.setenv(key, value)
    local_root, slurm_root = tmp_path / "local", tmp_path / "on-slurm"
    for root in (local_root, slurm_root):
        toy_library(root)
    logs = tmp_path / "job-logs"
    with toy_registered():
        monkeypatch.chdir(local_root)
        local = _campaign()
        local.run(scheduler="serial")
        reference = local.build_cube().read_bytes()
        monkeypatch.chdir(slurm_root)
        campaign = _campaign()
        options = {"memory": "500MB", "walltime": "00:20:00", "log_directory": str(logs),
                   "job_script_prologue": [f"export PYTHONPATH={TESTS}",
                                           "export SHAPEMATTERS_SLOW_TOY_S=4"],
                   "python": sys.executable}
        cancelled: list = []
        stop = threading.Event()
        watcher = threading.Thread(target=_cancel_a_job_mid_run, daemon=True, args=(
            slurm, logs, slurm_root / "camp" / "runs" / "slowtoy", cancelled, stop))
        watcher.start()
        start = time.monotonic()
        previous = signal.signal(signal.SIGALRM, _too_long)
        signal.alarm(1200)  # a campaign that never ends fails the test instead of hanging it
        try:
            written = campaign.run(scheduler="slurm", n_workers=2, slurm_options=options)
        finally:
            signal.alarm(0)
            signal.signal(signal.SIGALRM, previous)
            stop.set()
            watcher.join(timeout=10)
        elapsed = time.monotonic() - start
        cube = campaign.build_cube()
    assert cancelled, "no worker job was seen in the middle of a run"
    job, (specimen, mode) = cancelled[0]
    assert (slurm_root / "camp" / "runs" / "slowtoy" / mode / f"{specimen}.nc").exists()
    assert len(written) == 6
    assert cube.read_bytes() == reference
    print(f"SLURM campaign: 6 runs on 2 jobs, job {job} cancelled during {specimen} {mode}; "
          f"{elapsed:.1f} s")


def test_a_worker_job_slurm_refuses_is_one_line_before_any_job(slurm, tmp_path, monkeypatch):
    for key, value in slurm.items():
        monkeypatch.setenv(key, value)
    toy_library(tmp_path)
    with toy_registered(), pytest.raises(SetupError, match="SLURM refuses the worker job: .*"
                                         "partition"):
        monkeypatch.chdir(tmp_path)
        _campaign().run(scheduler="slurm", slurm_options={"queue": "nosuchqueue",
                                                          "memory": "500MB"})
    jobs = subprocess.run(["squeue", "-h"], env=slurm, text=True, capture_output=True).stdout
    assert jobs.strip() == ""
    with contextlib.suppress(FileNotFoundError):
        assert not list((tmp_path / "camp" / "runs").rglob("*.nc"))
