"""Fault cases of the commands that run campaigns: run and paper."""

from __future__ import annotations

import json
from pathlib import Path

from faults.fixtures import (
    MATERIAL_TOML,
    PAPER,
    TOY_RUN,
    box,
    descriptor_csv,
    template,
    toy_library,
)
from faults.harness import Case
from shapematters.data import DEFAULT_MATERIAL

#: What a toy campaign may (re)write.
CAMPAIGN_OUTPUTS = ("camp/*", "camp/*/*", "camp/*/*/*", "camp/*/*/*/*")
PAPER_OUTPUTS = ("data/descriptors.csv*", "data/campaigns/*")


def _run(*extra, out="camp") -> list[str]:
    argv = list(TOY_RUN)
    argv[argv.index("--out") + 1] = out
    return [*argv, *extra]


def _fresh(root: Path, *extra) -> list[str]:
    """A toy library without packings, run into a new folder ``fresh``."""
    toy_library(root, packed=False)
    return _run(*extra, out="fresh")


def _packed(root: Path, *extra) -> list[str]:
    toy_library(root)
    return _run(*extra)


def _done(root: Path, *extra) -> list[str]:
    template("toy_done", root)
    return _run(*extra)


def _cube_specimens(root: Path, cube: str = "camp/cube.nc") -> list[str]:
    from shapematters import cube as cube_io

    return [str(s) for s in cube_io.read_cube(root / cube)["specimen"].values]


def _cube_has(names, cube="camp/cube.nc", runs=None):
    def check(root: Path, run) -> str | None:
        from shapematters import cube as cube_io

        found = _cube_specimens(root, cube)
        if found != list(names):
            return f"cube specimens {found}, expected {list(names)}"
        if runs is not None:
            data = cube_io.read_cube(root / cube)
            count = int(data["peak_force"].notnull().sum())
            if count != runs:
                return f"cube holds {count} runs, expected {runs}"
        return None
    return check


ALL3 = ("rock_001", "rock_002", "rock_003")


def _hidden(root: Path) -> list[str]:
    toy_library(root)
    box(root / "specs" / "._rock_001.stl", (3.0, 3.0, 3.0))  # a macOS resource fork
    box(root / "specs" / ".rock_002.stl.k3j9x0ab.stl", (3.0, 3.0, 3.0))  # an atomic leftover
    return _run()


def _semicolon(root: Path) -> list[str]:
    toy_library(root)
    (root / "d.csv").write_text("specimen;sa_v;zingg_c_a\nrock_001;0.4;0.5\n")
    return _run("--descriptors", "d.csv")


def _truncated_table(root: Path) -> list[str]:
    specs = toy_library(root)
    descriptor_csv(root / "d.csv", sorted(specs.glob("*.stl")))
    lines = (root / "d.csv").read_text().splitlines(keepends=True)
    (root / "d.csv").write_text("".join(lines[:2]))  # the header and rock_001 only
    return _run("--descriptors", "d.csv")


def _corrupt(path_in_campaign: str, how: str):
    def setup(root: Path) -> list[str]:
        template("toy_done", root)
        path = root / "camp" / path_in_campaign
        data = path.read_bytes()
        if how == "truncate":
            path.write_bytes(data[: len(data) // 2])
        elif how == "garbage":
            path.write_bytes(b"not a netCDF file at all")
        elif how == "drop-variable":
            from shapematters import cube as cube_io

            ds = cube_io.read_netcdf(path).drop_vars("stiffness")
            path.unlink()
            cube_io.write_netcdf(ds, path)
        elif how == "other-key":
            from shapematters import cube as cube_io

            ds = cube_io.read_netcdf(path)
            prov = json.loads(ds.attrs["provenance_json"])
            prov["run_key"] = "0" * 64
            ds.attrs["provenance_json"] = json.dumps(prov)
            path.unlink()
            cube_io.write_netcdf(ds, path)
        return _run()
    return setup


def _recomputed(note: str, runs: int = 6):
    def check(root: Path, run) -> str | None:
        if note not in run.out:
            return f"no note {note!r} in {run.out[-300:]!r}"
        return _cube_has(ALL3, runs=runs)(root, run)
    return check


def _edited_material(root: Path) -> list[str]:
    toy_library(root)
    (root / "mine.toml").write_text(MATERIAL_TOML.format(name="mine", e=20e9))
    from faults.fixtures import run_cli, toy_registered

    with toy_registered():
        run_cli(_run("--material", "mine.toml"), root)
    (root / "mine.toml").write_text(MATERIAL_TOML.format(name="mine", e=40e9))
    return _run("--material", "mine.toml", "--specimens", "rock_001")


def _leftover(root: Path) -> list[str]:
    template("toy_done", root)
    (root / "camp" / "runs" / "toy" / "static" / ".rock_001.nc.a1b2c3d4.nc").write_bytes(b"x")
    return _run()


def _no_leftover(root: Path, run) -> str | None:
    left = list((root / "camp").rglob(".*.nc"))
    return f"temporary files kept: {left}" if left else _cube_has(ALL3, runs=6)(root, run)


RUN = [
    Case("run-workers-negative", "run", "option", lambda r: _packed(r, "--workers", "-1"), 2,
         r"--workers.*(positive|>= 1)", timeout_s=120, defects=(10,)),
    Case("run-workers-negative-local", "run", "option",
         lambda r: _packed(r, "--workers", "-1", "--scheduler", "local"), 2,
         r"--workers.*(positive|>= 1)", timeout_s=120, defects=(10,)),
    Case("run-seed-negative", "run", "option", lambda r: _packed(r, "--seed", "-1"), 2,
         r"--seed.*(non-negative|>= 0)", defects=(10,)),
    Case("run-particles-zero", "run", "option",
         lambda r: _fresh(r, "--particles-across", "0"), 2, r"--particles-across.*positive"),
    Case("run-particles-nan", "run", "option",
         lambda r: _fresh(r, "--particles-across", "nan"), 2, r"--particles-across.*positive"),
    Case("run-unknown-backend", "run", "option", lambda r: _fresh(r, "--backends", "nope"), 1,
         r"unknown backend.*nope"),
    Case("run-unknown-mode", "run", "option", lambda r: _fresh(r, "--modes", "sideways"), 1,
         r"unknown mode.*sideways"),
    Case("run-unknown-specimen", "run", "option",
         lambda r: _fresh(r, "--specimens", "rock_999"), 1, r"rock_999 not in specs",
         defects=(10,)),
    Case("run-no-library", "run", "path", lambda r: _run("--specimen-dir", "none"), 1,
         r"specimen directory none does not exist", defects=(10, 14)),
    Case("run-broken-stl", "run", "input",
         lambda r: (toy_library(r, packed=False), (r / "specs" / "rock_002.stl").write_bytes(
             b""), _run(out="fresh"))[2], 1, r"rock_002\.stl.*empty", defects=(10,)),
    Case("run-descriptors-semicolon", "run", "input", _semicolon, 1,
         r"d\.csv.*(comma|no descriptor columns)", defects=(5,)),
    Case("run-descriptors-truncated", "run", "input", _truncated_table, 1,
         r"d\.csv is not the table its sidecar d\.csv\.units\.json describes", defects=(4, 5)),
    Case("run-descriptors-lacks-specimens", "run", "input",
         lambda r: (_truncated_table(r), (r / "d.csv.units.json").unlink())[0], 1,
         r"d\.csv lacks the specimen\(s\) rock_002, rock_003 of specs", defects=(4, 5)),
    Case("run-descriptors-missing", "run", "input",
         lambda r: _packed(r, "--descriptors", "none.csv"), 1, r"none\.csv not found",
         defects=(5, 14)),
    Case("run-out-is-a-file", "run", "path",
         lambda r: (toy_library(r, packed=False), (r / "f").write_text("x"), _run(out="f"))[2],
         1, r"f.*not a folder", defects=(8,)),
    Case("run-out-under-a-file", "run", "path",
         lambda r: (toy_library(r, packed=False), (r / "f").write_text("x"),
                    _run(out="f/camp"))[2], 1, r"f.*is a file", defects=(8,)),
    Case("run-unknown-material", "run", "option",
         lambda r: _fresh(r, "--material", "nope"), 1, r"unknown material 'nope'"),
    Case("run-bad-material-file", "run", "input",
         lambda r: ((r / "bad.toml").write_text(MATERIAL_TOML.format(name="bad", e=-1.0)),
                    _fresh(r, "--material", "bad.toml"))[1], 1,
         r"bond_youngs_modulus_Pa must be > 0"),
    Case("run-hidden-files", "run", "library", _hidden, 0, outputs=CAMPAIGN_OUTPUTS,
         check=_cube_has(ALL3, runs=6), defects=(6,)),
    Case("run-corrupt-campaign-json", "run", "campaign",
         lambda r: (_done(r), (r / "camp" / "campaign.json").write_text("{not json"))[0], 1,
         r"campaign\.json.*corrupt.*delete it"),
    Case("run-truncated-packing", "run", "campaign", _corrupt("packings/rock_002.npz",
                                                              "truncate"), 0,
         outputs=CAMPAIGN_OUTPUTS, check=_recomputed("packings/rock_002.npz"), defects=(9,)),
    Case("run-garbage-run-file", "run", "campaign",
         _corrupt("runs/toy/static/rock_001.nc", "garbage"), 0, outputs=CAMPAIGN_OUTPUTS,
         check=_recomputed("runs/toy/static/rock_001.nc"), defects=(9,)),
    Case("run-truncated-run-file", "run", "campaign",
         _corrupt("runs/toy/dynamic/rock_003.nc", "truncate"), 0, outputs=CAMPAIGN_OUTPUTS,
         check=_recomputed("runs/toy/dynamic/rock_003.nc"), defects=(9,)),
    Case("run-run-file-missing-variable", "run", "campaign",
         _corrupt("runs/toy/static/rock_002.nc", "drop-variable"), 0,
         outputs=CAMPAIGN_OUTPUTS, check=_recomputed("runs/toy/static/rock_002.nc"), defects=(9,)),
    Case("run-run-file-other-key", "run", "campaign",
         _corrupt("runs/toy/static/rock_003.nc", "other-key"), 0, outputs=CAMPAIGN_OUTPUTS,
         check=_recomputed("runs/toy/static/rock_003.nc")),
    Case("run-corrupt-cube", "run", "campaign", _corrupt("cube.nc", "garbage"), 0,
         outputs=CAMPAIGN_OUTPUTS, check=_cube_has(ALL3, runs=6)),
    Case("run-atomic-leftover", "run", "campaign", _leftover, 0, outputs=CAMPAIGN_OUTPUTS,
         check=_no_leftover),
    Case("run-subset-keeps-the-cube", "run", "campaign",
         lambda r: _done(r, "--specimens", "rock_002"), 0, outputs=CAMPAIGN_OUTPUTS,
         check=_cube_has(ALL3, runs=6), defects=(11,)),
    Case("run-edited-material", "run", "campaign", _edited_material, 1,
         r"another configuration.*bond_youngs_modulus_Pa", defects=(1,)),
    Case("run-other-seed", "run", "campaign", lambda r: _done(r, "--seed", "5"), 1,
         r"another configuration.*seed"),
]


# ------------------------------------------------------------------------------ paper
def _paper(*extra) -> list[str]:
    return [*PAPER, *extra]


def _paper_user_stl(root: Path) -> list[str]:
    box(root / "data" / "specimens" / "rock_003.stl", (7.0, 6.0, 5.0))
    return _paper()


def _paper_truncated_table(root: Path) -> list[str]:
    template("paper_done", root)
    csv = root / "data" / "descriptors.csv"
    csv.write_text("".join(csv.read_text().splitlines(keepends=True)[:3]))
    return _paper()


def _paper_stale_table(root: Path) -> list[str]:
    """The sidecar is fresh but the table is an older one (a failed table write)."""
    template("paper_done", root)
    csv = root / "data" / "descriptors.csv"
    import pandas as pd

    table = pd.read_csv(csv, index_col=0)
    table["sa_v"] = 9.99
    table.to_csv(csv, float_format="%.10g")
    return _paper()


def _paper_descriptors_whole(root: Path, run) -> str | None:
    from shapematters import cube as cube_io

    data = cube_io.read_cube(root / "data" / "campaigns" / "paper-toy" / "cube.nc")
    values = data["descriptor_sa_v"].values
    if len(values) != 4 or not (values < 9).all() or not (values > 0).all():
        return f"cube descriptors sa_v = {values}"
    return None


def _paper_material(root: Path) -> list[str]:
    (root / "data").mkdir()
    (root / "data" / "materials.toml").write_text(MATERIAL_TOML.format(name="mine", e=33e9))
    return _paper("--material", "mine")


def _paper_material_used(root: Path, run) -> str | None:
    record = json.loads((root / "data" / "campaigns" / "paper-toy" / "campaign.json")
                        .read_text())
    e = record["material_values"]["bond_youngs_modulus_Pa"]
    return None if e == 33e9 else f"the campaign used E = {e}, not the data folder's 33e9"


def _paper_edited_material(root: Path) -> list[str]:
    template("paper_done", root)
    (root / "data" / "materials.toml").write_text(
        MATERIAL_TOML.format(name=DEFAULT_MATERIAL, e=40e9))  # the default, edited
    return _paper()


PAPER_CASES = [
    Case("paper-user-stl", "paper", "library", _paper_user_stl, 1,
         r"rock_003\.stl.*not .*this library", preludes=("toy",), defects=(2,)),
    Case("paper-truncated-descriptors", "paper", "campaign", _paper_truncated_table, 0,
         outputs=PAPER_OUTPUTS, check=_paper_descriptors_whole, preludes=("toy", "boxes"),
         defects=(4,)),
    Case("paper-stale-descriptors", "paper", "campaign", _paper_stale_table, 0,
         outputs=PAPER_OUTPUTS, check=_paper_descriptors_whole, preludes=("toy", "boxes"),
         defects=(4,)),
    Case("paper-material-in-data", "paper", "option", _paper_material, 0,
         outputs=("data/*", "data/*/*", "data/*/*/*", "data/*/*/*/*", "data/*/*/*/*/*"),
         check=_paper_material_used, preludes=("toy", "boxes"), defects=(1,)),
    Case("paper-edited-material", "paper", "campaign", _paper_edited_material, 1,
         r"another configuration.*bond_youngs_modulus_Pa", preludes=("toy", "boxes"), defects=(1,)),
    Case("paper-subset-keeps-the-cube", "paper", "campaign",
         lambda r: (template("paper_done", r), _paper("--specimens", "rock_002"))[1], 0,
         outputs=PAPER_OUTPUTS, preludes=("toy", "boxes"),
         check=_cube_has(("rock_001", "rock_002", "rock_003", "rock_004"),
                         cube="data/campaigns/paper-toy/cube.nc", runs=8), defects=(11,)),
    Case("paper-workers-negative", "paper", "option", lambda r: _paper("--workers", "-1"), 2,
         r"--workers.*(positive|>= 1)", preludes=("toy", "boxes"), timeout_s=120, defects=(10,)),
    Case("paper-particles-negative", "paper", "option",
         lambda r: _paper("--particles-across", "-1"), 2, r"--particles-across.*positive",
         preludes=("toy", "boxes")),
    Case("paper-data-is-a-file", "paper", "path",
         lambda r: ((r / "data").write_text("x"), _paper())[1], 1, r"data.*not a folder",
         preludes=("toy", "boxes"), defects=(8,)),
]

CASES = RUN + PAPER_CASES
