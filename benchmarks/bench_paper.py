"""The main job's wall time from a fresh clone (``nox -s bench``; target: 6 min on 2 cores).

What a user does, timed stage by stage:

1. ``git clone`` of this repository's committed HEAD into a temporary folder;
2. a fresh virtual environment with the package and its ``distributed,report``
   extras (``uv`` when it is on the PATH, else ``venv`` and ``pip``; packages come
   from the package index or the installer's cache);
3. ``shapematters paper`` in the clone with today's defaults (the library, its
   descriptors, the DEM campaign on the built-in engine with a Dask worker per
   core, the cube and the report), with an empty Numba cache, so compilation is
   part of the time as it is on a fresh machine.

Each line the job prints is time-stamped, so the stages' times (library,
descriptors, campaign, cube, report) come from the job's own progress lines.
The machine (CPU, cores, load average before and after) is stored beside the
numbers: timings taken while other work shares the machine are upper bounds.

Results go to ``benchmarks/results/bench_paper.json`` (or ``--out``).  Run:
``python benchmarks/bench_paper.py [--workers N] [--specimens rock_001,...]
[--skip-report] [--quick] [--keep DIR]``; ``--quick`` times ``paper --quick``
(one packing per specimen), the preset README offers when the default job is long.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

from shapematters.io import write_text_atomic

sys.path.insert(0, str(Path(__file__).parent))
from _machine import cpu_model  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
#: issue 18's target for the main job on 2 cores, s
TARGET_S = 360.0


def _load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def _timed(cmd: list[str], cwd: Path, env: dict, log) -> tuple[float, list[tuple[float, str]]]:
    """Run ``cmd``; returns (wall time in s, its output lines with their times since start)."""
    start = time.perf_counter()
    lines = []
    with subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True) as proc:
        for line in proc.stdout:
            stamp = time.perf_counter() - start
            lines.append((stamp, line.rstrip()))
            log.write(f"{stamp:8.1f} {line}")
            log.flush()
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        tail = "\n".join(text for _, text in lines[-20:])
        raise SystemExit(f"{' '.join(cmd[:3])} failed (exit {proc.returncode}):\n{tail}")
    return wall, lines


def _install(clone: Path, env: dict, log) -> tuple[float, Path]:
    """A fresh venv in the clone with the package installed as a user installs it."""
    venv = clone / ".venv"
    python = venv / "bin" / "python"
    uv = shutil.which("uv")
    start = time.perf_counter()
    if uv:
        _timed([uv, "venv", str(venv), "--python", sys.executable], clone, env, log)
        _timed([uv, "pip", "install", "--python", str(python), ".[distributed,report]"],
               clone, env, log)
    else:
        _timed([sys.executable, "-m", "venv", str(venv)], clone, env, log)
        _timed([str(python), "-m", "pip", "install", ".[distributed,report]"], clone, env, log)
    return time.perf_counter() - start, venv


def _stages(lines: list[tuple[float, str]]) -> dict:
    """Seconds from the job's start to each of its '[k/4]' progress lines, and per stage."""
    marks = {}
    for stamp, text in lines:
        if text.startswith("[") and "/4]" in text[:6]:
            marks[text[1]] = stamp
    names = {"1": "library", "2": "descriptors", "3": "campaign_and_cube", "4": "report"}
    out, previous = {}, 0.0
    for key in sorted(marks):
        out[f"{names[key]}_s"] = marks[key] - previous
        previous = marks[key]
    out["runs"] = sum(1 for _, text in lines if text.strip().startswith("run "))
    return out


def run_costs(campaign: Path) -> pd.DataFrame:
    """One row per run file of a finished campaign: its size, steps, CPU and wall time, how it
    ended, its quality gate and F_f, from the run file's own provenance and quality."""
    from shapematters import cube

    rows = []
    for path in sorted(campaign.glob("runs/*/*/*.nc")):
        run = cube.read_run(path)
        rows.append({"specimen": run.specimen, "mode": run.mode, "backend": run.backend,
                     "replicate": int(run.provenance.get("replicate", 0)),
                     "n_particles": run.provenance.get("n_particles"),
                     "steps": run.provenance.get("steps"),
                     "cpu_s": round(float(run.provenance.get("cpu_time_s", float("nan"))), 1),
                     "wall_s": round(float(run.provenance.get("wall_time_s", float("nan"))), 1),
                     "stop_reason": run.provenance.get("stop_reason", ""),
                     "gate": run.quality.get("gate", ""),
                     "peak_force_kN": round(float(run.peak_force_kN), 4)})
    return pd.DataFrame(rows)


def cost_summary(runs: pd.DataFrame) -> dict:
    """The campaign's engine cost: total CPU, and per mode the range of CPU s and steps, how
    the runs ended and how many passed the quality gate."""
    out = {"engine_cpu_s": round(float(runs["cpu_s"].sum()), 1), "modes": {}}
    for mode, group in runs.groupby("mode"):
        out["modes"][mode] = {
            "runs": len(group), "cpu_s": [float(group.cpu_s.min()), float(group.cpu_s.max())],
            "cpu_s_total": round(float(group.cpu_s.sum()), 1),
            "steps": [int(group.steps.min()), int(group.steps.max())],
            "particles": [int(group.n_particles.min()), int(group.n_particles.max())],
            "stop_reasons": group.stop_reason.value_counts().to_dict(),
            "gate_ok": int((group.gate == "ok").sum())}
    return out


def write_run_costs(campaign: Path, out_name: str) -> dict:
    """Write the campaign's run-cost table as ``<out stem>_runs.csv``; returns its summary."""
    runs = run_costs(campaign)
    write_text_atomic(RESULTS / f"{Path(out_name).stem}_runs.csv", runs.to_csv(index=False))
    return cost_summary(runs)


def tabulate(base: Path, out_name: str) -> dict:
    """Write the run-cost table and summary of a kept bench folder's campaign (``--keep``):
    ``<out stem>_runs.csv`` and the summary under ``"campaign"`` in ``out_name``."""
    record_path = RESULTS / out_name
    record = json.loads(record_path.read_text()) if record_path.exists() else {}
    record["campaign"] = write_run_costs(base / "clone" / "data" / "campaigns" / "paper",
                                         out_name)
    write_text_atomic(record_path, json.dumps(record, indent=1))
    return record


def main(workers: int | None, specimens: str | None, skip_report: bool, keep: str | None,
         out_name: str, quick: bool = False) -> dict:
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], check=True,
                          capture_output=True, text=True).stdout.strip()
    out = {"commit": head, "target_s": TARGET_S,
           "machine": {"cpu": cpu_model(), "cores": os.cpu_count(),
                       "python": platform.python_version(), "load_average_at_start": _load()}}
    base = Path(keep) if keep else Path(tempfile.mkdtemp(prefix="shapematters-bench-paper-"))
    clone = base / "clone"
    numba_cache = base / "numba-cache"
    env = {k: v for k, v in os.environ.items() if not k.startswith(("VIRTUAL_ENV", "NUMBA_"))}
    env.update(MPLBACKEND="Agg", NUMBA_CACHE_DIR=str(numba_cache), UV_PYTHON_DOWNLOADS="never")
    RESULTS.mkdir(parents=True, exist_ok=True)
    try:
        with open(base / "bench_paper.log", "w", encoding="utf-8") as log:
            start = time.perf_counter()
            _timed(["git", "clone", "--quiet", "--no-local", str(ROOT), str(clone)], base, env,
                   log)
            _timed(["git", "checkout", "--quiet", "--detach", head], clone, env, log)
            out["clone_s"] = time.perf_counter() - start
            out["install_s"], venv = _install(clone, env, log)
            cmd = [str(venv / "bin" / "shapematters"), "paper"]
            if workers:
                cmd += ["--workers", str(workers)]
            if specimens:
                cmd += ["--specimens", specimens]
            if skip_report:
                cmd += ["--skip-report"]
            if quick:
                cmd += ["--quick"]
            out["command"] = " ".join(cmd[1:])
            out["job_s"], lines = _timed(cmd, clone, env, log)
            out["total_s"] = time.perf_counter() - start
            out["stages"] = _stages(lines)
            out["campaign"] = write_run_costs(clone / "data" / "campaigns" / "paper", out_name)
    finally:
        if not keep:
            shutil.rmtree(base, ignore_errors=True)
    out["machine"]["load_average_at_end"] = _load()
    out["met"] = out["job_s"] <= TARGET_S
    write_text_atomic(RESULTS / out_name, json.dumps(out, indent=1))
    print(f"main job from a fresh clone: clone {out['clone_s']:.0f} s, install "
          f"{out['install_s']:.0f} s, shapematters paper {out['job_s']:.0f} s "
          f"({out['stages']}); target {TARGET_S:.0f} s for the job: "
          f"{'met' if out['met'] else 'NOT met'} (load {out['machine']})", flush=True)
    return out


def _cli() -> None:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, help="Dask workers (default: the job's, cores)")
    parser.add_argument("--specimens", help="comma-separated subset of the library")
    parser.add_argument("--skip-report", action="store_true", help="stop after the cube")
    parser.add_argument("--quick", action="store_true", help="time paper --quick")
    parser.add_argument("--keep", help="work in this folder and keep it (clone, venv, log)")
    parser.add_argument("--out", default="bench_paper.json",
                        help="results file name in benchmarks/results/")
    parser.add_argument("--tabulate", metavar="DIR",
                        help="only tabulate the runs of an earlier --keep DIR into --out")
    args = parser.parse_args()
    if args.tabulate:
        print(json.dumps(tabulate(Path(args.tabulate), args.out)["campaign"], indent=1))
        return
    main(args.workers, args.specimens, args.skip_report, args.keep, args.out, args.quick)


if __name__ == "__main__":
    _cli()
