"""Executing DEM runs: one run, one task, one run file; serially or on a Dask cluster.

Every pipeline that runs an engine (the campaign, the speed-accuracy study, the
calibration) describes each run as a :class:`RunTask` and hands the list to
:func:`execute`:

* a task names its packing file, its backend, mode, material and scene options, the
  run file it writes, and its run key (:mod:`shapematters.runkey`); the worker checks
  that the key it would compute is the one asked for (a worker with another engine
  version refuses instead of writing a mislabelled run);
* the run file is written atomically when the run ends, so finished work survives an
  interruption and a rerun skips it;
* tasks go out longest first (:attr:`RunTask.cost`), so that no worker idles at the
  end while one long run finishes;
* runs go to a Dask ``LocalCluster`` (one single-threaded worker process per core) by
  default, to SLURM through dask-jobqueue, or run in-process (``"serial"``).
"""

from __future__ import annotations

import dataclasses
import logging
import os
from collections.abc import Callable, Sequence

from shapematters.errors import InputError, SetupError

SCHEDULERS = ("local", "slurm", "serial")


@dataclasses.dataclass(frozen=True)
class RunTask:
    """One DEM run: what to run, where its run file goes, and its identity."""

    specimen: str
    mode: str
    backend: str
    backend_spec: str  # "module:Class", resolved in the submitting process
    packing_path: str
    out_path: str
    run_key: str
    material: object  # a Material
    seed: int
    options: dict
    #: Relative cost estimate used to send the longest runs first (particles x steps).
    cost: float = 0.0
    #: Extra provenance recorded in the run file (e.g. a study's sweep coordinates).
    tags: tuple[tuple[str, object], ...] = ()
    #: Keyword arguments of the backend's constructor (e.g. ``ball_contact="hertz"``).
    engine_options: dict = dataclasses.field(default_factory=dict)
    #: A run the engine refuses or that blows up is recorded next to its run file
    #: (``<run file stem>.failed.json``) instead of raised: a study maps such failures.
    record_failures: bool = False


def run_task(task: RunTask) -> str:
    """Execute one run and write its run file (on a Dask worker or in-process).

    The run's CPU time (``time.process_time``, the worker being single-threaded) is
    recorded in the provenance as ``cpu_time_s``.
    """
    import json
    import time
    from pathlib import Path

    from shapematters import backends, cube
    from shapematters.backends import Specimen
    from shapematters.errors import SetupError, StabilityError
    from shapematters.io import write_text_atomic

    specimen = Specimen.load(task.packing_path)
    engine = backends.load_class(task.backend_spec)(material=task.material, seed=task.seed,
                                                    **task.engine_options)
    key = engine.run_key(specimen, task.mode, **task.options)
    if key != task.run_key:
        raise InputError(
            f"run {task.backend}/{task.mode}/{task.specimen}: this worker's engine would make "
            f"another run (key {key[:12]} instead of {task.run_key[:12]}): is the worker on "
            "another shapematters version?")
    start = time.process_time()
    try:
        result = engine.run(specimen, task.mode, **task.options)
    except (StabilityError, SetupError) as err:
        if not task.record_failures:
            raise
        out = Path(task.out_path)
        record = {"run_key": task.run_key, "kind": type(err).__name__, "message": str(err),
                  "cpu_time_s": time.process_time() - start}
        failed = out.with_name(out.stem + ".failed.json")
        write_text_atomic(failed, json.dumps(record, indent=1, sort_keys=True) + "\n")
        return str(failed)
    result.provenance["cpu_time_s"] = time.process_time() - start
    result.provenance["run_key"] = task.run_key
    result.provenance.update(dict(task.tags))
    cube.write_run(task.out_path, result, specimen)
    return task.out_path


def run_task_on_worker(task: RunTask) -> str:
    """:func:`run_task` in a worker process, its warnings one line each as the command line
    shows them (a worker's stderr is the user's terminal, or a SLURM job's log)."""
    from shapematters.errors import one_line_warnings

    with one_line_warnings():
        return run_task(task)


def execute(tasks: Sequence[RunTask], scheduler: str = "local", n_workers: int | None = None,
            progress: bool | None = None, slurm_options: dict | None = None,
            on_done: Callable[[str], None] | None = None, desc: str = "runs") -> list[str]:
    """Run every task, longest first; returns the run files written.

    A failed run raises (after the runs already finished were written); Ctrl-C stops
    the cluster and keeps every finished run file.
    """
    from shapematters.progress import progress as bar

    if scheduler not in SCHEDULERS:
        raise InputError(f"unknown scheduler {scheduler!r}; use one of {', '.join(SCHEDULERS)}")
    if n_workers is not None and n_workers < 1:
        raise InputError(f"the number of workers must be >= 1, got {n_workers}")
    todo = sorted(tasks, key=lambda t: -t.cost)
    written: list[str] = []
    if not todo:
        return written
    if scheduler == "serial":
        for task in bar(todo, desc=desc, total=len(todo), enabled=progress):
            written.append(run_task(task))
            if on_done:
                on_done(written[-1])
        return written
    client, cluster = dask_client(scheduler, n_workers, slurm_options)
    try:
        from dask.distributed import as_completed

        futures = [client.submit(run_task_on_worker, task, pure=False,
                                 priority=len(todo) - k,
                                 key=f"{task.backend}-{task.mode}-{task.specimen}-"
                                     f"{task.run_key[:12]}")
                   for k, task in enumerate(todo)]
        for future in bar(as_completed(futures), desc=desc, total=len(futures),
                          enabled=progress):
            written.append(future.result())  # a failed run raises here, finished ones stay
            if on_done:
                on_done(written[-1])
    finally:
        client.close()
        cluster.close()
    return written


def dask_client(scheduler: str, n_workers: int | None, slurm_options: dict | None):
    """(client, cluster) of a local or SLURM Dask cluster."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise InputError("Dask is not installed; `pip install shapematters[distributed]` or "
                         "use --scheduler serial") from None
    if scheduler == "local":
        workers = n_workers or os.cpu_count() or 1
        # One single-threaded process per core: the engine's own threads would oversubscribe.
        # No dashboard (its port may be taken: a warning on every run) and only Dask's
        # errors in the log (its shutdown chatter after a Ctrl-C is not ours to show).
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, scheduler_kwargs={"dashboard": False},
                               silence_logs=logging.ERROR, env={"NUMBA_NUM_THREADS": "1"},
                               preload=[__name__])  # dask_setup: Ctrl-C is the client's
    else:
        cluster = slurm_cluster(**(slurm_options or {}))
        try:
            check_slurm(cluster)
        except BaseException:
            cluster.close()
            raise
        # adapt, not scale: a worker job that ends (scancel, a node lost, its walltime) is
        # replaced by a new one, and the tasks it held are run again elsewhere
        jobs = n_workers or 1
        cluster.adapt(minimum_jobs=jobs, maximum_jobs=jobs)
    return Client(cluster), cluster


def dask_setup(worker) -> None:
    """Dask's preload hook, run in each ``LocalCluster`` worker process as it starts.

    A terminal's Ctrl-C reaches every process of the job.  The client answers it (it
    stops the cluster, keeps the finished run files and prints one line); a worker that
    took it too would die with a traceback of its own, printed to the same terminal.  So a
    worker ignores SIGINT and is stopped by the client's shutdown instead.
    """
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def slurm_cluster(cores: int = 1, memory: str = "4GB", walltime: str = "04:00:00",
                  queue: str | None = None, account: str | None = None,
                  job_script_prologue: Sequence[str] = (), **kwargs):
    """A ``dask_jobqueue.SLURMCluster`` for campaigns that outgrow one machine.

    Each job is one single-threaded worker process per core.  Site settings (the network
    interface, extra ``#SBATCH`` lines, a ``module load``) come from dask-jobqueue's
    configuration (``~/.config/dask/jobqueue.yaml``, section ``jobqueue: slurm:``); its
    ``job-script-prologue`` lines run before ours.
    """
    try:
        import dask
        from dask_jobqueue import SLURMCluster
    except ImportError:
        raise InputError("dask-jobqueue is not installed; `pip install "
                         "shapematters[distributed]`") from None
    prologue = [*(dask.config.get("jobqueue.slurm.job-script-prologue", None) or []),
                "export NUMBA_NUM_THREADS=1", *job_script_prologue]
    return SLURMCluster(cores=cores, processes=cores, memory=memory, walltime=walltime,
                        queue=queue, account=account, job_script_prologue=prologue, **kwargs)


def check_slurm(cluster, timeout_s: float = 60.0) -> None:
    """Refuse, in one line and before any job is queued, a worker job SLURM would not run.

    ``sbatch --test-only`` checks the job script against the controller (partition,
    account, memory, walltime) without submitting it; without it a refused submission
    would leave the campaign waiting for workers that never come.
    """
    import shutil
    import subprocess
    import tempfile

    sbatch = shutil.which("sbatch")
    if sbatch is None:
        raise SetupError("sbatch not found: --scheduler slurm runs where SLURM's commands are "
                         "(your cluster's login node); use --scheduler local or serial here")
    with tempfile.NamedTemporaryFile("w", suffix=".sh", prefix="shapematters-job-",
                                     delete=False) as script:
        script.write(cluster.job_script())
    try:
        probe = subprocess.run([sbatch, "--test-only", script.name], capture_output=True,
                               text=True, timeout=timeout_s, check=False)
    except subprocess.TimeoutExpired:
        raise SetupError(f"sbatch --test-only did not answer in {timeout_s:.0f} s; is the "
                         "SLURM controller reachable from here?") from None
    finally:
        os.unlink(script.name)
    if probe.returncode != 0:
        lines = [line for line in probe.stderr.splitlines() if line.strip()]
        reason = lines[-1].removeprefix("sbatch: error: ") if lines else \
            f"exit status {probe.returncode}"
        raise SetupError(f"SLURM refuses the worker job: {reason}; check --slurm-queue, "
                         "--slurm-account, --slurm-memory and --slurm-walltime")
