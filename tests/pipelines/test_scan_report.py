"""A scan to strength end to end: the real stone against the packaged example cube."""

import dataclasses
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from shapematters.cli import main
from shapematters.data import DEFAULT_MATERIAL, PLACEHOLDER_MATERIAL
from shapematters.descriptors.pointload import point_load
from shapematters.pipelines.scan_output import OUTPUT_FILES, report_json, write_report
from shapematters.pipelines.scan_report import example_cube_path, scan_report

ROOT = Path(__file__).resolve().parents[2]
STONE = ROOT / "tests" / "data" / "real_stones" / "low_res_AAA.ply"


@pytest.fixture(scope="module")
def stone_report():
    return scan_report([STONE], units="m")


def test_real_stone_gets_predictions_with_intervals(stone_report):
    table = stone_report.predictions
    assert len(table) == 8  # four outputs x two modes
    ok = table[table.status == "ok"]
    # the stone is about 200 mm across, the library 10 mm: its SA/V, roughness and concavity
    # lie outside the library, and a model that extrapolates to a non-positive value says so
    # instead of answering
    assert {"peak_force", "strength", "modulus"} <= set(ok.output) and len(ok) >= 4
    assert (ok.lower < ok.predicted).all() and (ok.predicted < ok.upper).all()
    refused = table[table.status != "ok"]
    assert refused.status.str.startswith("no prediction: the model gives").all()
    assert refused.status.str.contains("not a positive value").all()
    assert (refused.outside_range.str.len() > 0).all() and refused.predicted.isna().all()
    assert set(table.unit) == {"kN", "MPa", "GPa"}
    assert stone_report.cube.path == str(example_cube_path())
    assert stone_report.cube.example
    assert stone_report.cube.material == DEFAULT_MATERIAL
    notes = " ".join(stone_report.notes)
    assert "EXAMPLE cube" in notes and "shapematters paper" in notes
    assert "PLACEHOLDER" not in notes  # the example is of the calibrated material


def test_a_cube_of_the_placeholder_material_says_so(stone_report):
    """Predictions from a cube whose runs used the uncalibrated material carry that warning."""
    info = dataclasses.replace(stone_report.cube, material=PLACEHOLDER_MATERIAL)
    assert info.placeholder and not stone_report.cube.placeholder
    assert any("PLACEHOLDER" in note and PLACEHOLDER_MATERIAL in note for note in info.notes())


def test_stone_index_values_follow_from_its_predicted_load(stone_report):
    geometry = stone_report.geometry.loc["low_res_AAA"]
    # the stone is about 0.2 x 0.107 x 0.131 m; it rests with its shortest side up
    assert 90 < geometry.loading_distance_mm < 135
    row = stone_report.indices[stone_report.indices.basis == "predicted static F_f"].iloc[0]
    predicted = stone_report.predictions.query("output == 'peak_force' and mode == 'static'")
    load = float(predicted.predicted.iloc[0])
    from shapematters.descriptors.pointload import LoadingGeometry

    expected = point_load(load, LoadingGeometry(geometry.loading_distance_mm,
                                                geometry.section_area_mm2))
    for key, value in expected.items():
        assert row[key] == pytest.approx(value, rel=1e-12)


def test_a_scan_built_outside_the_library_is_flagged(tmp_path):
    """A long thin bar (100 x 4 x 3 mm) has no like in a library of compact rocks."""
    bar = trimesh.creation.box(extents=(100.0, 4.0, 3.0))
    path = tmp_path / "bar.stl"
    bar.export(path)
    report = scan_report([path])
    ranges = report.ranges.loc["bar"]
    assert ranges.outside.sum() >= 3
    assert ranges.loc["zingg_c_a", "outside"]  # c/a = 0.03, far below any rock
    assert bool(report.distances.loc["bar", "outside"])
    assert report.predictions.extrapolation.str.len().gt(0).any()


def test_output_files_carry_units_and_are_never_overwritten(stone_report, tmp_path, capsys):
    out = tmp_path / "out"
    written = write_report(stone_report, out)
    assert sorted(p.name for p in written) == sorted(OUTPUT_FILES)
    data = json.loads((out / "report.json").read_text())
    assert data["cube"]["material_is_placeholder"] is False
    assert data["index_values"]["units"]["point_load_index_50_MPa"] == "MPa"
    assert data["descriptors"]["units"]["sa_v"] == "mm^-1"
    assert {r["unit"] for r in data["predictions"]["rows"]} == {"kN", "MPa", "GPa"}
    assert data == json.loads(json.dumps(report_json(stone_report), default=str))
    before = (out / "predictions.csv").read_bytes()
    status = main(["predict", str(STONE), "--units", "m", "--out", str(out)])
    assert status == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "never overwrites your files" in err
    assert (out / "predictions.csv").read_bytes() == before


def test_bad_scan_gets_the_descriptors_commands_error_and_nothing_is_written(tmp_path,
                                                                             capsys):
    sphere = trimesh.creation.icosphere(2, radius=10.0)
    bad = tmp_path / "open.stl"
    trimesh.Trimesh(sphere.vertices, sphere.faces[3:]).export(bad)
    assert main(["descriptors", str(bad), "--out", str(tmp_path / "d.csv")]) == 1
    expected = capsys.readouterr().err.strip()
    out = tmp_path / "out"
    assert main(["predict", str(STONE), str(bad), "--units", "mm", "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip()
    assert err == expected and len(err.splitlines()) == 1 and "not watertight" in err
    assert not out.exists()


def test_the_example_cube_ships_in_the_wheel(tmp_path):
    """Build the wheel from a copy of the sources and look for the cube in it."""
    import zipfile

    uv = shutil.which("uv")
    assert uv, "uv builds the wheel (it is what nox uses)"
    source = tmp_path / "src"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(
        ".git", ".nox", "tests", "build", "*.egg-info", "__pycache__", "_build"))
    subprocess.run([uv, "build", "--wheel", "--out-dir", str(tmp_path / "dist"), str(source)],
                   check=True, capture_output=True, timeout=600)
    wheel = next((tmp_path / "dist").glob("shapematters-*.whl"))
    assert "shapematters/data/example_cube.nc" in zipfile.ZipFile(wheel).namelist()


@pytest.mark.slow
def test_predict_works_after_a_plain_install_in_a_fresh_venv(tmp_path):
    """pip install, then `shapematters predict scan.ply --units m` (acceptance of issue 16)."""
    uv = shutil.which("uv")
    assert uv
    source = tmp_path / "src"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(
        ".git", ".nox", "tests", "build", "*.egg-info", "__pycache__", "_build"))
    subprocess.run([uv, "build", "--wheel", "--out-dir", str(tmp_path / "dist"), str(source)],
                   check=True, capture_output=True, timeout=600)
    wheel = next((tmp_path / "dist").glob("shapematters-*.whl"))
    venv = tmp_path / "venv"
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
    env.update({"UV_PYTHON_DOWNLOADS": "never", "MPLBACKEND": "Agg",
                "NUMBA_CACHE_DIR": str(tmp_path / "numba")})
    subprocess.run([uv, "venv", "-q", str(venv), "--python", sys.executable], check=True,
                   env=env, timeout=600)
    subprocess.run([uv, "pip", "install", "-q", "--python", str(venv / "bin" / "python"),
                    str(wheel)], check=True, env=env, timeout=900)
    scan = tmp_path / "scan.ply"
    shutil.copy(STONE, scan)
    done = subprocess.run([str(venv / "bin" / "shapematters"), "predict", str(scan), "--units",
                           "m"], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=1200)
    assert done.returncode == 0, done.stderr
    assert "95% interval" in done.stdout and "peak_force" in done.stdout
    assert "EXAMPLE cube" in done.stdout and f"material {DEFAULT_MATERIAL}," in done.stdout
    assert np.isfinite(float(done.stdout.split("peak_force")[1].split()[2]))


@pytest.mark.slow
def test_simulate_packs_the_stone_and_runs_both_modes(tmp_path, capsys):
    """--simulate at a coarse resolution (4 across: 3 gives the stone under 20 particles)."""
    out = tmp_path / "out"
    status = main(["predict", str(STONE), "--units", "m", "--simulate", "--particles-across",
                   "4", "--out", str(out)])
    assert status == 0
    printed = capsys.readouterr().out
    assert "simulated" in printed
    data = json.loads((out / "report.json").read_text())
    simulated = data["simulated"]
    assert len(simulated) == 8 and {r["mode"] for r in simulated} == {"static", "dynamic"}
    assert all(r["simulated"] > 0 and r["particles_across"] == 4 for r in simulated
               if r["output"] == "peak_force")
    force = next(r["simulated"] for r in simulated
                 if r["output"] == "peak_force" and r["mode"] == "static")
    index = next(r for r in data["index_values"]["rows"]
                 if r["basis"] == "simulated static F_f")
    assert index["load_kN"] == pytest.approx(force, rel=1e-12)
    assert index["point_load_index_MPa"] == pytest.approx(
        force * 1e3 / index["equivalent_diameter_mm"] ** 2, rel=1e-12)
