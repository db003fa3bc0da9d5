"""Fault cases of the commands that run a study or a calibration and export a run: study,
calibrate, export-vtk (the options, inputs and output folders each checks before any
work)."""

from __future__ import annotations

import shutil
from pathlib import Path

from faults.fixtures import toy_library
from faults.harness import Case

DATA = Path(__file__).resolve().parents[2] / "data"


def _write(root: Path, name: str, text: str) -> Path:
    path = root / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def _calibrate(root: Path, *extra) -> list[str]:
    shutil.copy(DATA / "calibration" / "siltstone.toml", root / "targets.toml")
    return ["calibrate", "--targets", "targets.toml", "--out", "cal", "--scheduler", "serial",
            *extra]


CALIBRATE = [
    Case("calibrate-seed-negative", "calibrate", "option",
         lambda r: _calibrate(r, "--seed", "-1"), 2, r"--seed.*non-negative", defects=(10,)),
    Case("calibrate-workers-zero", "calibrate", "option",
         lambda r: _calibrate(r, "--workers", "0"), 2, r"--workers.*positive"),
    Case("calibrate-radius-negative", "calibrate", "option",
         lambda r: _calibrate(r, "--mean-radius-mm", "-1"), 2, r"--mean-radius-mm.*positive"),
    Case("calibrate-design-points-zero", "calibrate", "option",
         lambda r: _calibrate(r, "--design-points", "0"), 2, r"--design-points.*positive"),
    Case("calibrate-targets-missing", "calibrate", "input",
         lambda r: ["calibrate", "--targets", "none.toml", "--out", "cal"], 1,
         r"cannot read targets file none\.toml"),
    Case("calibrate-targets-no-table", "calibrate", "input",
         lambda r: (_write(r, "bad.toml", '[x]\nucs = "a"\n'),
                    ["calibrate", "--targets", "bad.toml", "--out", "cal"])[1], 1,
         r"bad\.toml: no \[targets\] table"),
    Case("calibrate-out-is-a-file", "calibrate", "path",
         lambda r: (_write(r, "cal", "x"), _calibrate(r))[1], 1,
         r"output folder cal is a file, not a folder", defects=(8,)),
]


def _study(root: Path, *extra) -> list[str]:
    toy_library(root, packed=False)
    return ["study", "--specimen-dir", "specs", "--out", "st", "--preset", "tiny",
            "--scheduler", "serial", "--specimens", "rock_001", *extra]


STUDY = [
    Case("study-workers-zero", "study", "option", lambda r: _study(r, "--workers", "0"), 2,
         r"--workers.*positive", defects=(10,)),
    Case("study-no-library", "study", "input",
         lambda r: ["study", "--specimen-dir", "nowhere", "--out", "st"], 1,
         r"specimen directory nowhere does not exist"),
    Case("study-unknown-sweep", "study", "option", lambda r: _study(r, "--sweeps", "nosuch"),
         1, r"unknown sweep\(s\) nosuch; the tiny preset has"),
    Case("study-unknown-specimen", "study", "input",
         lambda r: (toy_library(r, packed=False),
                    ["study", "--specimen-dir", "specs", "--out", "st", "--preset", "tiny",
                     "--specimens", "rock_999"])[1], 1, r"rock_999 not in specs"),
    Case("study-out-is-a-file", "study", "path", lambda r: (_write(r, "st", "x"), _study(r))[1],
         1, r"output folder st is a file, not a folder", defects=(8,)),
]


VTK = [
    Case("export-vtk-run-missing", "export-vtk", "input",
         lambda r: ["export-vtk", "none.nc", "--out", "v"], 1, r"run file none\.nc not found"),
    Case("export-vtk-not-a-run-file", "export-vtk", "input",
         lambda r: (_write(r, "bad.nc", "CDF garbage"),
                    ["export-vtk", "bad.nc", "--out", "v"])[1], 1,
         r"cannot read netCDF file bad\.nc"),
]

CASES = CALIBRATE + STUDY + VTK
