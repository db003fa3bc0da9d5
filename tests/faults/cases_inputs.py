"""Fault cases of the commands that read meshes and cubes: specimens, descriptors, predict,
crossval, report."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from faults.fixtures import box, predict_cube, predicted_rows
from faults.harness import Case

#: A path no process may write, even as root (a read-only kernel file system).
READ_ONLY = "/proc/shapematters-fault-case"


def _write(root: Path, name: str, text: str | bytes) -> Path:
    path = root / name
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path


def open_box(path: Path) -> Path:
    import trimesh

    mesh = trimesh.creation.box((10.0, 10.0, 10.0))
    trimesh.Trimesh(mesh.vertices, mesh.faces[:-2], process=False).export(path)
    return path


def two_boxes(path: Path) -> Path:
    import trimesh

    a = trimesh.creation.box((4.0, 4.0, 4.0))
    b = trimesh.creation.box((4.0, 4.0, 4.0))
    b.apply_translation((10.0, 0.0, 0.0))
    trimesh.util.concatenate([a, b]).export(path)
    return path


def bowtie(path: Path) -> Path:
    """Two tetrahedra sharing one edge: one body, an edge with four faces (not manifold,
    and trimesh's repairs cannot make it so)."""
    v = np.array([[0, 0, 0], [0, 0, 4], [3, 0, 2], [0, 3, 2], [-3, 0, 2], [0, -3, 2]], float)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3],
                  [0, 1, 4], [0, 5, 1], [0, 4, 5], [1, 5, 4]])
    import trimesh

    trimesh.Trimesh(v, f, process=False).export(path)
    return path


def nan_obj(path: Path) -> Path:
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 1\nf 1 2 3\nf 1 2 4\nf 2 3 4\nf 1 3 4\n")
    return path


# ------------------------------------------------------------------------------ specimens
def _user_stl_in_library(root: Path) -> list[str]:
    box(root / "lib" / "rock_001.stl", (7.0, 6.0, 5.0))  # the user's own scan
    return ["specimens", "--out", "lib"]


def _no_manifest(root: Path, run) -> str | None:
    return "manifest written" if (root / "lib" / "manifest.json").exists() else None


SPECIMENS = [
    Case("specimens-n-zero", "specimens", "option", lambda r: ["specimens", "--n", "0"], 2,
         r"--n.*(positive|>= 1)"),
    Case("specimens-seed-negative", "specimens", "option",
         lambda r: ["specimens", "--seed", "-1"], 2, r"--seed.*(non-negative|>= 0)"),
    Case("specimens-n-too-many", "specimens", "option",
         lambda r: ["specimens", "--n", "1000", "--out", "lib"], 1, r"1\.\.999"),
    Case("specimens-unknown-preset", "specimens", "option",
         lambda r: ["specimens", "--preset", "nope", "--out", "lib"], 1,
         r"unknown preset 'nope'.*paper"),
    Case("specimens-out-is-a-file", "specimens", "path",
         lambda r: (_write(r, "lib", "x"), ["specimens", "--out", "lib"])[1], 1,
         r"lib.*not a folder"),
    Case("specimens-out-under-a-file", "specimens", "path",
         lambda r: (_write(r, "afile", "x"), ["specimens", "--out", "afile/lib"])[1], 1,
         r"afile.*is a file", defects=(8,)),
    Case("specimens-out-read-only", "specimens", "path",
         lambda r: ["specimens", "--out", READ_ONLY], 1, r"cannot write", defects=(8,)),
    Case("specimens-user-stl-in-out", "specimens", "library", _user_stl_in_library, 1,
         r"rock_001\.stl.*not .*this library.*(move|another --out)", check=_no_manifest,
         defects=(2,)),
]


# ------------------------------------------------------------------------------ descriptors
def _descriptors(*files, out="d.csv", extra=()):
    return ["descriptors", *files, "--out", out, *extra]


def _two_stems(root: Path) -> list[str]:
    box(root / "a" / "rock.stl")
    box(root / "b" / "rock.stl", (9.0, 9.0, 9.0))
    return _descriptors("a/rock.stl", "b/rock.stl")


DESCRIPTORS = [
    Case("descriptors-empty-file", "descriptors", "input",
         lambda r: (_write(r, "e.stl", b""), _descriptors("e.stl"))[1], 1, r"e\.stl.*empty"),
    Case("descriptors-not-a-mesh", "descriptors", "input",
         lambda r: (_write(r, "t.stl", "hello\n"), _descriptors("t.stl"))[1], 1,
         r"t\.stl.*not a readable STL"),
    Case("descriptors-open-mesh", "descriptors", "input",
         lambda r: (open_box(r / "o.stl"), _descriptors("o.stl"))[1], 1,
         r"o\.stl.*not watertight.*--repair"),
    Case("descriptors-repair-cannot-fix", "descriptors", "input",
         lambda r: (bowtie(r / "bt.stl"), _descriptors("bt.stl", extra=["--repair"]))[1], 1,
         r"bt\.stl.*not manifold(?!.*rerun with --repair)", defects=(14,)),
    Case("descriptors-two-bodies", "descriptors", "input",
         lambda r: (two_boxes(r / "two.stl"), _descriptors("two.stl"))[1], 1,
         r"two\.stl.*2 separate bodies"),
    Case("descriptors-nan-vertex", "descriptors", "input",
         lambda r: (nan_obj(r / "n.obj"), _descriptors("n.obj"))[1], 1, r"n\.obj.*NaN"),
    Case("descriptors-missing-file", "descriptors", "input",
         lambda r: _descriptors("nowhere.stl"), 1, r"nowhere\.stl.*no such file"),
    Case("descriptors-same-stem", "descriptors", "input", _two_stems, 1,
         r"two files give the specimen name 'rock'"),
    Case("descriptors-keep-largest-alone", "descriptors", "option",
         lambda r: (box(r / "b.stl"), _descriptors("b.stl", extra=["--keep-largest"]))[1], 1,
         r"--keep-largest needs --repair"),
    Case("descriptors-out-not-csv", "descriptors", "path",
         lambda r: (box(r / "b.stl"), _descriptors("b.stl", out="d.txt"))[1], 1, r"\.csv"),
    Case("descriptors-out-is-a-folder", "descriptors", "path",
         lambda r: (box(r / "b.stl"), (r / "d.csv").mkdir(), _descriptors("b.stl"))[2], 1,
         r"d\.csv.*is a folder", defects=(8,)),
    Case("descriptors-out-under-a-file", "descriptors", "path",
         lambda r: (box(r / "b.stl"), _write(r, "f", "x"),
                    _descriptors("b.stl", out="f/d.csv"))[2], 1, r"f.*is a file", defects=(8,)),
    Case("descriptors-out-read-only", "descriptors", "path",
         lambda r: (box(r / "b.stl"), _descriptors("b.stl", out=f"{READ_ONLY}/d.csv"))[1], 1,
         r"cannot write", defects=(8,)),
]


# ------------------------------------------------------------------------------ predict
def _predict(root: Path, *extra, cube_kw=None, meshes=("cut.stl",)) -> list[str]:
    predict_cube(root / "cube.nc", **(cube_kw or {}))
    for name in meshes:
        box(root / name, (30.0, 4.0, 2.0))  # far outside the library: flat and long
    return ["predict", *meshes, "--cube", "cube.nc", *extra]


def _no_impossible_values(root: Path, run) -> str | None:
    rows = predicted_rows(root)
    bad = rows[(rows.predicted <= 0) | (rows.lower < 0)]
    if len(bad):
        return f"negative predictions or bounds: {bad[['output', 'mode', 'predicted']].values[:3]}"
    unflagged = rows[rows.extrapolation.isna() | (rows.extrapolation == "")]
    if len(unflagged):
        return f"a cutting outside the library not flagged: {unflagged.output.tolist()[:4]}"
    return None


def _mean_only_flagged(root: Path, run) -> str | None:
    rows = predicted_rows(root)
    mean_only = rows[rows.predictors == "(mean only)"]
    if mean_only.empty:
        return "the case needs an intercept-only model"
    if (mean_only.extrapolation.fillna("") == "").any():
        return "an intercept-only prediction outside the library is not flagged"
    return None


def _nan_reason_printed(root: Path, run) -> str | None:
    if "constant" not in run.out:
        return f"a NaN prediction without its reason: {run.out[-400:]!r}"
    return None


def _dup_stems(root: Path) -> list[str]:
    predict_cube(root / "cube.nc")
    box(root / "a" / "cut.stl")
    box(root / "b" / "cut.stl", (9.0, 8.0, 7.0))
    return ["predict", "a/cut.stl", "b/cut.stl", "--cube", "cube.nc"]


PREDICT = [
    Case("predict-cube-missing", "predict", "input",
         lambda r: (box(r / "cut.stl"), ["predict", "cut.stl", "--cube", "none.nc"])[1], 1,
         r"none\.nc not found"),
    Case("predict-cube-corrupt", "predict", "input",
         lambda r: (box(r / "cut.stl"), _write(r, "bad.nc", b"CDF\x01garbage"),
                    ["predict", "cut.stl", "--cube", "bad.nc"])[2], 1,
         r"bad\.nc.*(cannot read|not a results cube)"),
    Case("predict-same-stem", "predict", "input", _dup_stems, 1,
         r"two files give the specimen name 'cut'", defects=(7,)),
    Case("predict-unknown-backend", "predict", "option",
         lambda r: _predict(r, "--backend", "nope"), 1, r"backend 'nope' is not in the cube"),
    Case("predict-bad-mesh", "predict", "input",
         lambda r: (predict_cube(r / "cube.nc"), open_box(r / "o.stl"),
                    ["predict", "o.stl", "--cube", "cube.nc"])[2], 1, r"o\.stl.*watertight"),
    Case("predict-out-is-a-file", "predict", "path",
         lambda r: (_write(r, "p", "x"), _predict(r, "--out", "p"))[1], 1,
         r"p is a file, not a folder", defects=(8,)),
    Case("predict-out-under-a-file", "predict", "path",
         lambda r: (_write(r, "f", "x"), _predict(r, "--out", "f/p"))[1], 1,
         r"f.*is a file", defects=(8,)),
    Case("predict-out-holds-a-report", "predict", "path",
         lambda r: (_write(r, "p/report.json", "{}"), _predict(r, "--out", "p"))[1], 1,
         r"p/report\.json already exist.*never overwrites"),
    Case("predict-outside-library", "predict", "input",
         lambda r: _predict(r, "--out", "out"), 0, outputs=("out/*",),
         check=_no_impossible_values, defects=(7,)),
    Case("predict-mean-only-model", "predict", "input",
         lambda r: _predict(r, "--out", "out",
                            cube_kw={"noise_output": "modulus_GPa_dynamic"}), 0,
         outputs=("out/*",), check=_mean_only_flagged, defects=(7,)),
    Case("predict-nan-says-why", "predict", "input",
         lambda r: _predict(r, "--out", "out",
                            cube_kw={"constant_output": "modulus_GPa_static"}), 0,
         outputs=("out/*",), check=_nan_reason_printed, defects=(7,)),
]


# ------------------------------------------------------------------------------ crossval
def _crossval(root: Path, *extra) -> list[str]:
    box(root / "specs" / "rock_001.stl")
    return ["crossval", "--backends", "toy", "--specimens", "rock_001", "--specimen-dir",
            "specs", "--out", "cv", *extra]


CROSSVAL = [
    Case("crossval-timeout-negative", "crossval", "option",
         lambda r: _crossval(r, "--timeout", "-5"), 2, r"--timeout.*positive", defects=(10,)),
    Case("crossval-threads-zero", "crossval", "option",
         lambda r: _crossval(r, "--threads", "0"), 2, r"--threads.*(positive|>= 1)"),
    Case("crossval-particles-negative", "crossval", "option",
         lambda r: _crossval(r, "--particles-across", "-3"), 2,
         r"--particles-across.*positive"),
    Case("crossval-steps-factor-negative", "crossval", "option",
         lambda r: _crossval(r, "--max-steps-factor", "-1"), 2, r"--max-steps-factor.*>= 0"),
    Case("crossval-unknown-backend", "crossval", "option",
         lambda r: ["crossval", "--backends", "nope", "--out", "cv"], 1,
         r"unknown backend 'nope'"),
    Case("crossval-unknown-mode", "crossval", "option",
         lambda r: _crossval(r, "--modes", "sideways"), 1, r"unknown mode 'sideways'"),
    Case("crossval-missing-specimen", "crossval", "input",
         lambda r: _crossval(r, "--specimens", "rock_999"), 1, r"rock_999"),
    Case("crossval-collect-missing", "crossval", "path",
         lambda r: ["crossval", "--collect", "nowhere", "--out", "cv"], 1,
         r"nowhere does not exist"),
    Case("crossval-out-is-a-file", "crossval", "path",
         lambda r: (_write(r, "cv", "x"), _crossval(r))[1], 1, r"cv.*not a folder", defects=(8,)),
]


# ------------------------------------------------------------------------------ report
REPORT = [
    Case("report-cube-missing", "report", "input",
         lambda r: ["report", "--cube", "none.nc", "--out", "rep"], 1, r"none\.nc not found"),
    Case("report-cube-corrupt", "report", "input",
         lambda r: (_write(r, "bad.nc", b"\x89HDF\r\n\x1a\ngarbage"),
                    ["report", "--cube", "bad.nc", "--out", "rep"])[1], 1,
         r"cannot read .*bad\.nc"),
    Case("report-unknown-format", "report", "option",
         lambda r: (predict_cube(r / "cube.nc"),
                    ["report", "--cube", "cube.nc", "--formats", "docx"])[1], 1,
         r"unknown report format.*docx"),
    Case("report-unknown-backend", "report", "option",
         lambda r: (predict_cube(r / "cube.nc"),
                    ["report", "--cube", "cube.nc", "--backend", "nope", "--out", "rep"])[1],
         1, r"backend 'nope' is not in the cube", defects=(14,)),
    Case("report-out-is-a-file", "report", "path",
         lambda r: (predict_cube(r / "cube.nc"), _write(r, "rep", "x"),
                    ["report", "--cube", "cube.nc", "--out", "rep"])[2], 1,
         r"rep.*not a folder", defects=(8,)),
]

CASES = SPECIMENS + DESCRIPTORS + PREDICT + CROSSVAL + REPORT
