"""Regression tests of issue 15's defects that are not single command lines of the corpus,
and the check that every listed defect has its test.

The corpus cases name the defect they reproduce (``Case.defects``); the tests here and
elsewhere in the suite are listed in :data:`ELSEWHERE`.  Each fails on the code before
the fix and asserts the message text.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from faults.corpus import CASES
from faults.fixtures import box, toy_library
from shapematters import backends
from shapematters.errors import InputError
from shapematters.pipelines.campaign import Campaign, CampaignConfig

#: Defect -> the tests outside the corpus that reproduce it.
ELSEWHERE = {
    2: ["tests/descriptors/test_library.py::"
        "test_a_file_the_library_did_not_write_is_never_overwritten"],
    3: ["tests/backends/bpm/test_interrupt.py::"
        "test_sigint_inside_a_compiled_chunk_raises_keyboardinterrupt",
        "tests/faults/test_signals.py::"
        "test_a_signal_loses_nothing_and_the_rerun_finishes_identically"],
    4: ["tests/faults/test_defects.py::test_a_failed_table_write_leaves_the_old_pair_whole"],
    10: ["tests/faults/test_defects.py::test_a_campaign_directory_is_locked_and_released"],
    12: ["tests/report/test_escaping.py::test_strings_from_a_cube_reach_the_html_as_text",
         "tests/report/test_escaping.py::test_a_table_cell_is_literal_markdown"],
    13: ["tests/faults/test_defects.py::test_identical_campaigns_write_identical_cubes"],
}


def test_every_listed_defect_has_a_regression_test():
    covered = {d for case in CASES for d in case.defects} | set(ELSEWHERE)
    assert covered == set(range(1, 15))
    root = Path(__file__).resolve().parents[2]
    for tests in ELSEWHERE.values():
        for test in tests:
            path, name = test.split("::")
            assert f"def {name}(" in (root / path).read_text(), test


def test_identical_campaigns_write_identical_cubes(tmp_path, monkeypatch):
    """Defect 13: execution records (wall times, threads) were stored in the cube's
    provenance, so the same inputs gave other cubes.  Run files keep them (each is the
    record of one execution); the cube keeps none but its ``wall_time`` variable, the one
    variable outside the identity it promises (``shapematters.cube``)."""
    import xarray as xr

    from shapematters import cube

    monkeypatch.setitem(backends.REGISTRY, "jittertoy", "faults.slow_toy:JitterToyBackend")
    cubes, walls = [], []
    for name in ("first", "second"):
        root = tmp_path / name
        toy_library(root)
        monkeypatch.chdir(root)  # the same relative paths in both campaigns
        campaign = Campaign("camp", CampaignConfig(specimen_dir="specs", replicates=1,
                                                   backends=("jittertoy",)))
        campaign.run(scheduler="serial")
        cubes.append(cube.read_cube(campaign.build_cube()))
        walls.append(cube.read_run("camp/runs/jittertoy/static/rock_001.nc")
                     .provenance["wall_time_s"])
    assert walls[0] != walls[1]  # the run files record each execution
    xr.testing.assert_identical(cubes[0].drop_vars("wall_time"),
                                cubes[1].drop_vars("wall_time"))
    recorded = [json.loads(p) for p in cubes[1]["provenance"].values.ravel() if p]
    assert recorded and not any(cube.EXECUTION_KEYS & set(p) for p in recorded)


def test_a_failed_table_write_leaves_the_old_pair_whole(tmp_path, monkeypatch):
    """Defect 4: the sidecar was written before the table, so a failed table write left a
    fresh sidecar beside a stale table, and `paper` trusted the pair."""
    from shapematters.commands.paper import descriptors_up_to_date
    from shapematters.descriptors.table import write_descriptor_table
    from shapematters.pipelines.campaign import read_descriptor_table

    old = [box(tmp_path / "specs" / f"rock_00{k}.stl", (10.0, 9.0 + k, 8.0)) for k in (1, 2)]
    out = tmp_path / "d.csv"
    write_descriptor_table(old, out)
    before = (out.read_bytes(), out.with_name("d.csv.units.json").read_bytes())
    new = [*old, box(tmp_path / "specs" / "rock_003.stl", (7.0, 6.0, 5.0))]

    def disk_full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(pd.DataFrame, "to_csv", disk_full)
    with pytest.raises(OSError, match="No space left"):
        write_descriptor_table(new, out)
    monkeypatch.undo()
    assert (out.read_bytes(), out.with_name("d.csv.units.json").read_bytes()) == before
    assert descriptors_up_to_date(out, old) and not descriptors_up_to_date(out, new)
    table, _ = read_descriptor_table(out)
    assert sorted(table.index) == ["rock_001", "rock_002"]
    # a table cut short beside its sidecar is refused, never read as the smaller library
    out.write_text("".join(out.read_text().splitlines(keepends=True)[:2]))
    assert not descriptors_up_to_date(out, old)
    with pytest.raises(InputError, match="d.csv is not the table its sidecar d.csv.units.json"):
        read_descriptor_table(out)


def test_a_campaign_directory_is_locked_and_released(tmp_path, monkeypatch):
    """Two campaigns on one directory: the second is refused while the first holds it; a
    refused campaign in a new directory leaves no directory behind (defect 10)."""
    monkeypatch.setitem(backends.REGISTRY, "toy", "toy_backend:ToyBackend")
    toy_library(tmp_path)
    config = CampaignConfig(specimen_dir=str(tmp_path / "specs"), backends=("toy",), replicates=1)
    first, second = Campaign(tmp_path / "camp", config), Campaign(tmp_path / "camp", config)
    with first.locked():
        assert (tmp_path / "camp" / "campaign.lock").read_text().strip().isdigit()
        with pytest.raises(InputError, match=r"camp is in use by another shapematters process "
                                             r"\(pid \d+\); wait for it to finish"):
            second.run(scheduler="serial")
        with first.locked():  # re-entrant in the holder
            pass
    assert not (tmp_path / "camp" / "campaign.lock").exists()
    assert len(second.run(scheduler="serial")) == 6
    fresh = Campaign(tmp_path / "fresh", CampaignConfig(specimen_dir=str(tmp_path / "specs"),
                                                        backends=("toy",),
                                                        specimens=("rock_999",)))
    with pytest.raises(InputError, match="rock_999 not in"):
        fresh.run(scheduler="serial")
    assert not (tmp_path / "fresh").exists()
