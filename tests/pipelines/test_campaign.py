"""Campaigns: every run once, resumable after an interruption, refusing mixed configurations."""

import numpy as np
import pandas as pd
import pytest
import toy_backend
import trimesh

from shapematters import backends, cube
from shapematters.backends import Specimen
from shapematters.cli import main
from shapematters.errors import InputError
from shapematters.pipelines.campaign import Campaign, CampaignConfig


@pytest.fixture
def library(tmp_path, monkeypatch):
    monkeypatch.setitem(backends.REGISTRY, "toy", "toy_backend:ToyBackend")
    toy_backend.CALLS.clear()
    toy_backend.FAIL_ON_CALL["n"] = None
    specimen_dir = tmp_path / "specimens"
    specimen_dir.mkdir()
    campaign_dir = tmp_path / "campaign"
    rng = np.random.default_rng(1)
    for k in range(3):
        name = f"rock_{k + 1:03d}"
        trimesh.creation.box((10, 10, 10 + k)).export(specimen_dir / f"{name}.stl")
        n = 20 + 5 * k
        specimen = Specimen.from_packing(rng.uniform(0, 10, (n, 3)), np.full(n, 1.5),
                                         name=name, h0_mm=10.0 + k)
        # pre-packed: the campaign reuses packings it finds (as after an earlier run)
        specimen.save(campaign_dir / "packings" / f"{name}.npz")
    return specimen_dir, campaign_dir


def config(specimen_dir, **kw):
    kw.setdefault("backends", ("toy",))
    kw.setdefault("replicates", 1)
    return CampaignConfig(specimen_dir=str(specimen_dir), **kw)


def test_interrupted_campaign_resumes_without_redoing_runs(library):
    specimen_dir, campaign_dir = library
    campaign = Campaign(campaign_dir, config(specimen_dir))
    toy_backend.FAIL_ON_CALL["n"] = 4
    with pytest.raises(KeyboardInterrupt):
        campaign.run(scheduler="serial")
    done = sorted(p.name for p in campaign_dir.glob("runs/toy/*/*.nc"))
    assert len(done) == 3  # the three runs before the interruption are kept
    assert not list(campaign_dir.rglob(".*.nc"))  # no half-written file
    toy_backend.FAIL_ON_CALL["n"] = None
    toy_backend.CALLS.clear()
    written = campaign.run(scheduler="serial")
    assert len(written) == 3 and len(toy_backend.CALLS) == 3  # only the missing runs
    assert campaign.run(scheduler="serial") == []  # nothing left to do
    path = campaign.build_cube()
    table = cube.analysis_table(cube.read_cube(path), backend="toy")
    assert table.shape[0] == 3
    specimen = Specimen.load(campaign_dir / "packings" / "rock_002.npz")
    expected_static = 100.0 * specimen.n_bonds
    assert table.loc["rock_002", "stiffness_kN_static"] == pytest.approx(expected_static)
    assert table.loc["rock_002", "stiffness_kN_dynamic"] == pytest.approx(3 * expected_static)
    assert table.loc["rock_002", "strength_MPa_static"] == pytest.approx(
        table.loc["rock_002", "peak_force_kN_static"] * 1e3 / 11.0**2)


def test_changed_configuration_is_refused(library):
    specimen_dir, campaign_dir = library
    Campaign(campaign_dir, config(specimen_dir)).run(scheduler="serial")
    with pytest.raises(InputError, match="another configuration"):
        Campaign(campaign_dir, config(specimen_dir, seed=5)).run(scheduler="serial")


def test_subset_and_bad_names(library):
    specimen_dir, campaign_dir = library
    campaign = Campaign(campaign_dir, config(specimen_dir, specimens=("rock_003",),
                                             modes=("static",)))
    campaign.run(scheduler="serial")
    assert [p.name for p in campaign_dir.glob("runs/toy/*/*.nc")] == ["rock_003.nc"]
    with pytest.raises(InputError, match="rock_999"):
        Campaign(campaign_dir, config(specimen_dir, specimens=("rock_999",))).tasks()
    with pytest.raises(InputError, match="unknown backend"):
        config(specimen_dir, backends=("nope",))


def test_dask_local_cluster_runs_the_same_numbers(library):
    specimen_dir, campaign_dir = library
    serial = Campaign(campaign_dir, config(specimen_dir, modes=("static",)))
    serial.run(scheduler="serial")
    serial_table = cube.analysis_table(cube.read_cube(serial.build_cube()), backend="toy")
    for path in campaign_dir.glob("runs/toy/static/*.nc"):
        path.unlink()
    parallel = Campaign(campaign_dir, config(specimen_dir, modes=("static",)))
    written = parallel.run(scheduler="local", n_workers=2)
    assert len(written) == 3
    table = cube.analysis_table(cube.read_cube(parallel.build_cube()), backend="toy")
    pd.testing.assert_frame_equal(serial_table, table)


def test_cli_missing_library_is_one_line_error(tmp_path, capsys):
    status = main(["run", "--specimen-dir", str(tmp_path / "nowhere"), "--out",
                   str(tmp_path / "c"), "--scheduler", "serial"])
    err = capsys.readouterr().err
    assert status == 1
    assert err.count("\n") == 1 and "does not exist" in err


def test_an_edited_material_is_a_new_campaign_never_a_reused_one(library, tmp_path):
    """Runs are identified by the material's values: the same name with another modulus is
    refused in the old directory (never mixed) and gets new run keys."""
    specimen_dir, campaign_dir = library
    first = tmp_path / "mine.toml"
    first.write_text(MATERIAL_TOML.format(e=20e9))
    Campaign(campaign_dir, config(specimen_dir, material=str(first))).run(scheduler="serial")
    edited = tmp_path / "edited.toml"
    edited.write_text(MATERIAL_TOML.format(e=40e9))  # same name "mine", another modulus
    with pytest.raises(InputError, match="another configuration.*bond_youngs_modulus_Pa"):
        Campaign(campaign_dir, config(specimen_dir, material=str(edited))).tasks()
    same_values = Campaign(campaign_dir, config(specimen_dir, material=str(first)))
    assert same_values.tasks() == []  # the same values: every run is reused
    moved = tmp_path / "moved"
    campaign_dir.rename(moved)  # the old runs, under a configuration with the new values
    (moved / "campaign.json").unlink()
    resumed = Campaign(moved, config(specimen_dir, material=str(edited)))
    todo = resumed.tasks()
    assert len(todo) == 6 and all("recomputed" in n for n in resumed.notes)
    assert resumed.results() == []  # the cube never takes a run of the old values


MATERIAL_TOML = """
[mine]
density_kg_m3 = 2650.0
bond_youngs_modulus_Pa = {e}
bond_poisson_ratio = 0.25
bond_cohesion_Pa = 40.0e6
bond_tan_friction_angle = 0.6
contact_youngs_modulus_Pa = 20.0e9
contact_poisson_ratio = 0.25
contact_friction = 0.6
"""


def test_a_material_file_with_bad_values_is_one_line(tmp_path):
    from shapematters.backends.material import load_material

    bad = tmp_path / "bad.toml"
    bad.write_text(MATERIAL_TOML.format(e=-1.0))
    with pytest.raises(InputError, match="bond_youngs_modulus_Pa must be > 0"):
        load_material(str(bad))
    bad.write_text(MATERIAL_TOML.format(e=1e9) + "typo_Pa = 3\n")
    with pytest.raises(InputError, match="unknown parameter.*typo_Pa"):
        load_material(str(bad))
    with pytest.raises(InputError, match="unknown material 'nope'"):
        load_material("nope")


def test_replicates_are_packings_with_their_own_seeds_and_a_cube_dimension(library):
    specimen_dir, campaign_dir = library
    for path in (campaign_dir / "packings").glob("*.npz"):
        path.unlink()  # pack from the meshes, so each replicate gets its own seed
    campaign = Campaign(campaign_dir, config(specimen_dir, replicates=2, modes=("static",)))
    written = campaign.run(scheduler="serial")
    assert len(written) == 6
    assert (campaign_dir / "packings" / "rock_001-r1.npz").exists()
    a = Specimen.load(campaign_dir / "packings" / "rock_001.npz")
    b = Specimen.load(campaign_dir / "packings" / "rock_001-r1.npz")
    assert (a.packing_info["seed"], b.packing_info["seed"]) == (0, 1)
    assert a.fingerprint() != b.fingerprint()
    data = cube.read_cube(campaign.build_cube())
    assert list(data["replicate"].values) == [0, 1]
    assert data["peak_force"].dims == ("specimen", "mode", "backend", "replicate")
    per = cube.replicate_table(data, backend="toy")
    mean = cube.analysis_table(data, backend="toy")
    expected = per.groupby("specimen")["stiffness_kN_static"].mean()
    assert mean["stiffness_kN_static"].to_dict() == pytest.approx(expected.to_dict())
    # one more replicate later: the first two are kept, only the new packings run
    more = Campaign(campaign_dir, config(specimen_dir, replicates=3, modes=("static",)))
    assert len(more.run(scheduler="serial")) == 3


def test_the_cube_holds_every_specimens_point_load_indices(library):
    """Boxes 10 x 10 x h resting on a face: A = 10 h, D_e^2 = 40 h / pi, P = each run's F_f."""
    from shapematters.descriptors.pointload import index_values

    specimen_dir, campaign_dir = library
    campaign = Campaign(campaign_dir, config(specimen_dir))
    campaign.run(scheduler="serial")
    data = cube.read_cube(campaign.build_cube())
    heights = np.array([10.0, 11.0, 12.0])
    np.testing.assert_allclose(data["section_area"].values, 10 * heights, rtol=1e-9)
    diameter = np.sqrt(40 * heights / np.pi)
    np.testing.assert_allclose(data["equivalent_diameter"].values, diameter, rtol=1e-9)
    force = data["peak_force"].sel(backend="toy", mode="static").isel(replicate=0).values
    expected = index_values(force, heights, diameter)
    table = cube.index_table(data, backend="toy")
    np.testing.assert_allclose(table["point_load_index_50"], expected["point_load_index_50_MPa"],
                               rtol=1e-12)
    np.testing.assert_allclose(table["hiramatsu_oka_strength"], 0.9 * table["strength"]
                               * (table["h0"] / heights) ** 2, rtol=1e-12)
    assert table.attrs["units"]["ucs_low"] == "MPa"
    assert data["point_load_index"].attrs["units"] == "MPa"
    assert (campaign_dir / "loading.json").exists()
    with pytest.raises(InputError, match="backend 'numba' is not in the cube"):
        cube.index_table(data, backend="numba")
