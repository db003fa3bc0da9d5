"""`shapematters paper`: every stage in order, resumable, on a small stand-in library."""

import pandas as pd
import pytest
import toy_backend
import trimesh

from shapematters import backends, cube
from shapematters.cli import main
from shapematters.descriptors import library


@pytest.fixture
def small_library(monkeypatch):
    """Replace the 19-specimen library by four boxes (the stages after it are the real ones)."""
    monkeypatch.setitem(backends.REGISTRY, "toy", "toy_backend:ToyBackend")
    toy_backend.CALLS.clear()
    toy_backend.FAIL_ON_CALL["n"] = None
    built = []

    def build_boxes(out_dir, progress=None, **options):
        out_dir.mkdir(parents=True, exist_ok=True)
        for k in range(4):
            path = out_dir / f"rock_{k + 1:03d}.stl"
            if not path.exists():
                trimesh.creation.box((10.0, 8.0 + k, 6.0 + 0.5 * k)).export(path)
        built.append(out_dir)

    monkeypatch.setattr(library, "build_library", build_boxes)
    return built


def run_paper(tmp_path, *extra):
    return main(["paper", "--data", str(tmp_path / "data"), "--backend", "toy",
                 "--particles-across", "4", "--scheduler", "serial", "--skip-report",
                 *(() if "--replicates" in extra else ("--quick",)), *extra])


def test_paper_runs_every_stage_and_resumes(tmp_path, small_library, capsys):
    assert run_paper(tmp_path) == 0
    out = capsys.readouterr().out
    assert [line[:5] for line in out.splitlines() if line.startswith("[")] == [
        "[1/4]", "[2/4]", "[3/4]"]  # the report stage is skipped on request
    assert "run 8/8" in out  # 4 specimens x 2 modes, one progress line each
    data = tmp_path / "data"
    assert (data / "descriptors.csv").exists()
    campaign = data / "campaigns" / "paper-toy"  # another engine, another campaign
    table = cube.analysis_table(cube.read_cube(campaign / "cube.nc"), backend="toy")
    assert sorted(table.index) == [f"rock_{k:03d}" for k in range(1, 5)]
    assert {"sa_v", "peak_force_kN_static", "peak_force_kN_dynamic"} <= set(table.columns)
    assert len(toy_backend.CALLS) == 8

    descriptors_written = (data / "descriptors.csv").stat().st_mtime_ns
    toy_backend.CALLS.clear()
    assert run_paper(tmp_path) == 0  # a rerun does nothing twice
    assert "(0 new run(s))" in capsys.readouterr().out
    assert toy_backend.CALLS == []
    assert (data / "descriptors.csv").stat().st_mtime_ns == descriptors_written

    # a changed specimen: its descriptors, packing and runs are redone, nothing else
    trimesh.creation.box((10.0, 9.5, 7.0)).export(data / "specimens" / "rock_002.stl")
    assert run_paper(tmp_path) == 0
    assert "(2 new run(s))" in capsys.readouterr().out
    assert sorted(toy_backend.CALLS) == [("rock_002", "dynamic"), ("rock_002", "static")]
    table = cube.analysis_table(cube.read_cube(campaign / "cube.nc"), backend="toy")
    descriptors = pd.read_csv(data / "descriptors.csv", index_col=0)
    assert table.loc["rock_002", "sa_v"] == pytest.approx(descriptors.loc["rock_002", "sa_v"])
    assert descriptors.loc["rock_002", "sa_v"] == pytest.approx(
        2 * (10 * 9.5 + 10 * 7 + 9.5 * 7) / (10 * 9.5 * 7), rel=1e-9)  # A / V of the new box


def test_report_command_needs_a_cube(tmp_path, capsys):
    assert main(["report", "--cube", str(tmp_path / "none.nc")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "shapematters paper" in err


def test_quick_and_replicates_together_are_one_line_and_write_nothing(tmp_path, capsys):
    status = main(["paper", "--data", str(tmp_path / "data"), "--backend", "toy", "--quick",
                   "--replicates", "2", "--skip-report"])
    err = capsys.readouterr().err.strip()
    assert status == 1 and len(err.splitlines()) == 1
    assert "--quick or --replicates, not both" in err
    assert not (tmp_path / "data" / "campaigns").exists()


def test_paper_defaults_to_the_studys_replicates_and_quick_to_one():
    from shapematters.cli import build_parser

    parser = build_parser()
    full = parser.parse_args(["paper"])
    quick = parser.parse_args(["paper", "--quick"])
    assert full.replicates is None and not full.quick  # None: the campaign's default
    assert quick.quick
    from shapematters.data import DEFAULT_REPLICATES
    from shapematters.pipelines.campaign import CampaignConfig

    assert CampaignConfig(specimen_dir="x").replicates == DEFAULT_REPLICATES > 1
    assert parser.parse_args(["run", "--out", "x"]).replicates == DEFAULT_REPLICATES
