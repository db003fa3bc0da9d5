"""The specimen library: determinism, closedness, normalisation, pose, manifest, CLI.

Small libraries (n = 3 rocks + the disk) keep these fast; one test builds the
full default library.  Tolerances are stated where each check is made.
"""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull, Delaunay

from shapematters.cli import main
from shapematters.descriptors import generator, library
from shapematters.descriptors.geometry import minimum_bounding_sphere
from shapematters.errors import InputError

SMALL = {"n": 3, "seed": 5}


@pytest.fixture(scope="module")
def small_library(tmp_path_factory):
    out = tmp_path_factory.mktemp("lib") / "specimens"
    return library.build_library(out, progress=False, **SMALL)


def _load(path):
    return trimesh.load(path, force="mesh")


def _tree_bytes(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


# --------------------------------------------------------------------------- #
# Determinism and resuming
# --------------------------------------------------------------------------- #


def test_same_seed_same_bytes(small_library, tmp_path):
    again = library.build_library(tmp_path / "again", progress=False, **SMALL)
    assert _tree_bytes(again.directory) == _tree_bytes(small_library.directory)


def test_different_seed_different_rocks(small_library, tmp_path):
    other = library.build_library(tmp_path / "other", n=3, seed=6, progress=False)
    for name in ("rock_001.stl", "rock_002.stl", "rock_003.stl"):
        assert (other.directory / name).read_bytes() != \
            (small_library.directory / name).read_bytes()
    # The disk does not depend on the seed.
    assert (other.directory / "rock_004.stl").read_bytes() == \
        (small_library.directory / "rock_004.stl").read_bytes()


def test_rebuild_reuses_matching_files_and_redoes_missing_ones(small_library, tmp_path):
    out = tmp_path / "resume"
    first = library.build_library(out, progress=False, **SMALL)
    assert first.generated == ("rock_001", "rock_002", "rock_003", "rock_004")
    before = _tree_bytes(out)
    (out / "rock_002.stl").unlink()
    second = library.build_library(out, progress=False, **SMALL)
    assert second.generated == ("rock_002",)
    assert _tree_bytes(out) == before
    third = library.build_library(out, progress=False, **SMALL)
    assert third.generated == ()


def test_smaller_rebuild_removes_only_stale_specimens(tmp_path):
    out = tmp_path / "shrink"
    library.build_library(out, n=3, seed=5, progress=False)
    (out / "notes.txt").write_text("mine")
    manifest = library.build_library(out, n=2, seed=5, progress=False)
    assert manifest.removed == ("rock_004.stl",)
    assert sorted(p.name for p in out.iterdir()) == [
        "manifest.json", "notes.txt", "rock_001.stl", "rock_002.stl", "rock_003.stl"]


# --------------------------------------------------------------------------- #
# Every specimen is a closed solid
# --------------------------------------------------------------------------- #


def test_every_specimen_is_a_closed_single_body(small_library):
    for path in small_library.paths():
        mesh = _load(path)
        assert mesh.is_watertight, path.name
        assert mesh.is_winding_consistent, path.name
        assert mesh.body_count == 1, path.name
        assert mesh.volume > 0, path.name
        assert generator.count_self_intersections(mesh.vertices, mesh.faces) == 0, path.name
        lo, hi = generator.FACE_COUNT_RANGE
        if path.name != "rock_004.stl":
            assert lo <= len(mesh.faces) <= hi


def test_self_intersection_count_finds_crossing_spheres():
    sphere = trimesh.creation.icosphere(subdivisions=3)
    other = sphere.copy()
    other.apply_transform(trimesh.transformations.random_rotation_matrix(
        np.random.default_rng(1).random(3)))
    other.apply_translation([1.0, 0.1, 0.05])
    both = trimesh.util.concatenate([sphere, other])
    assert generator.count_self_intersections(sphere.vertices, sphere.faces) == 0
    # The two unit spheres cross along a circle: many triangle pairs.
    assert generator.count_self_intersections(both.vertices, both.faces) > 50


def test_check_rock_names_the_defect():
    sphere = trimesh.creation.icosphere(subdivisions=2)
    assert generator.check_rock(sphere) is None
    open_mesh = trimesh.Trimesh(sphere.vertices, sphere.faces[1:], process=False)
    assert "not watertight" in generator.check_rock(open_mesh)
    inverted = trimesh.Trimesh(sphere.vertices, sphere.faces[:, ::-1], process=False)
    assert "non-positive volume" in generator.check_rock(inverted)
    two = trimesh.util.concatenate([sphere, sphere.copy().apply_translation([5.0, 0, 0])])
    assert "2 bodies" in generator.check_rock(two)


def test_rejected_draws_are_redrawn_with_a_derived_seed(monkeypatch):
    params = generator.RockParams()
    real_check = generator.check_rock
    calls = []

    def reject_first(mesh):
        calls.append(1)
        return "test rejection" if len(calls) == 1 else real_check(mesh)

    monkeypatch.setattr(generator, "check_rock", reject_first)
    rock = generator.generate_valid_rock(params, 123)
    assert rock.attempt == 1
    assert rock.rejected == ((123, "test rejection"),)
    assert rock.seed == generator.derive_seed(123, 1)
    # The accepted rock is exactly what that seed generates.
    again = generator.generate_rock(params, rock.seed)
    assert np.array_equal(again.vertices, rock.mesh.vertices)


def test_generator_gives_up_with_a_one_line_error(monkeypatch):
    monkeypatch.setattr(generator, "check_rock", lambda mesh: "always bad")
    with pytest.raises(generator.CalculationFailed, match="all rejected .*always bad"):
        generator.generate_valid_rock(generator.RockParams(), 1, max_attempts=2)


def test_designed_proportions_are_exact():
    # I3/I1 of the finished rock equals the ellipsoid relation of its design
    # ratios, (1 + b^2) / (b^2 + c^2), to 1e-6 relative (mass properties).
    params = generator.RockParams(axis_ratio_b=0.55, axis_ratio_c=0.45, scoop_count=2,
                                  scoop_depth_mm=6.0)
    mesh = generator.generate_rock(params, 3)
    moments = np.sort(mesh.principal_inertia_components)
    expected = (1 + 0.55**2) / (0.55**2 + 0.45**2)
    assert moments[2] / moments[0] == pytest.approx(expected, rel=1e-6)


def test_invalid_parameters_are_refused():
    with pytest.raises(InputError, match="axis ratios"):
        generator.RockParams(axis_ratio_b=0.5, axis_ratio_c=0.7)
    with pytest.raises(InputError, match="unknown preset 'nope'; choose one of"):
        generator.get_preset("nope")


@pytest.mark.parametrize("name", sorted(generator.PRESETS))
def test_every_preset_is_feasible_at_its_corners(name):
    preset = generator.PRESETS[name]
    rng = np.random.default_rng(0)
    for corner in itertools.product((0.0, 1.0), repeat=len(generator.DESIGN_FACTORS)):
        params = preset.params_at(np.array(corner), rng)
        assert params.axis_ratio_c <= params.axis_ratio_b <= 1.0


# --------------------------------------------------------------------------- #
# Normalisation and pose
# --------------------------------------------------------------------------- #


def test_normalise_gives_an_exact_10_mm_miniball():
    mesh = generator.generate_rock(generator.RockParams(axis_ratio_b=0.5, axis_ratio_c=0.42), 8)
    normalised, centre, scale = library.normalise(mesh)
    new_centre, radius = minimum_bounding_sphere(normalised.vertices)
    assert radius == pytest.approx(10.0, rel=1e-9)
    assert np.linalg.norm(new_centre) < 1e-9 * 10.0
    assert np.allclose((mesh.vertices - centre) * scale, normalised.vertices, rtol=0, atol=1e-12)


def test_stored_rocks_have_a_10_mm_miniball_and_the_disk_its_own(small_library):
    for record, path in zip(small_library.specimens, small_library.paths(), strict=True):
        _, radius = minimum_bounding_sphere(_load(path).vertices)
        if record["kind"] == "rock":
            # float32 STL coordinates: 1e-6 relative.
            assert radius == pytest.approx(10.0, rel=1e-6)
        else:
            circumradius = 10.0 / np.cos(np.pi / library.DISK_SIDES)
            assert radius == pytest.approx(np.hypot(circumradius, 5.0), rel=1e-6)
            assert radius == pytest.approx(np.hypot(10.0, 5.0), rel=5e-4)  # 11.18 mm


def test_rocks_rest_on_z0_with_the_centre_of_mass_over_the_support(small_library):
    for record, path in zip(small_library.specimens, small_library.paths(), strict=True):
        mesh = _load(path)
        z = mesh.vertices[:, 2]
        assert z.min() == pytest.approx(0.0, abs=1e-5)
        assert record["h0_mm"] == pytest.approx(z.max() - z.min(), abs=1e-5)
        if record["kind"] != "rock":
            continue
        assert record["pose"]["criterion"] == library.POSE_CRITERION
        assert 0.0 < record["pose"]["probability"] <= 1.0
        support = mesh.vertices[z < 1e-4][:, :2]
        com = mesh.center_mass[:2]
        assert np.abs(com).max() < 1e-4  # centred on the z axis
        assert len(support) >= 3
        # The centre of mass projects strictly inside the support polygon.
        assert Delaunay(support[ConvexHull(support).vertices]).find_simplex(com) >= 0


def test_stable_poses_match_trimesh():
    rock = library.normalise(generator.generate_rock(generator.RockParams(), 2))[0]
    for mesh in (rock, trimesh.creation.box([1.0, 2.0, 3.0])):
        ours_t, ours_p = library.stable_poses(mesh)
        ref_t, ref_p = trimesh.poses.compute_stable_poses(mesh, sigma=0.0, n_samples=1, seed=0)
        assert np.allclose(np.sort(ours_p), np.sort(ref_p), rtol=0, atol=1e-12)
        if mesh is rock:  # no ties: same order, same transforms
            assert np.allclose(ours_t, ref_t, rtol=0, atol=1e-9)


def test_disk_is_the_brazilian_reference(small_library):
    disk = _load(small_library.paths()[-1])
    record = small_library.specimens[-1]
    assert record["kind"] == "brazilian_disk" and record["name"] == "rock_004"
    extents = disk.bounds[1] - disk.bounds[0]
    # Axis along x (H = 10), standing on its rim: h0 = D = 20 mm (float32 STL).
    assert extents == pytest.approx([10.0, 20.0, 20.0], abs=1e-5)
    assert record["h0_mm"] == pytest.approx(20.0, abs=1e-9)
    # Circumscribed polygon: SA/V = 2/H + 4/D exactly; I3/I1 of the D20 x H10
    # cylinder is 1.5 (the 128-gon differs by 1e-4).
    exact = library.reference_disk()
    assert exact.area / exact.volume == pytest.approx(0.4, rel=1e-12)
    moments = np.sort(exact.principal_inertia_components)
    assert moments[2] / moments[0] == pytest.approx(1.5, rel=2e-4)
    axis = np.linalg.eigh(exact.moment_inertia)[1][:, 2]
    assert abs(axis[0]) == pytest.approx(1.0, abs=1e-12)


# --------------------------------------------------------------------------- #
# Manifest
# --------------------------------------------------------------------------- #


def test_manifest_records_the_recipe_and_checksums(small_library):
    data = json.loads((small_library.directory / "manifest.json").read_text())
    assert data["seed"] == 5 and data["n_rocks"] == 3 and data["preset"] == "paper"
    assert data["units"]["length"] == "mm"
    rock = data["specimens"][0]
    for key in ("seed", "requested_seed", "generator_version", "params", "design_point",
                "normalisation", "pose", "h0_mm", "sha256", "rejected"):
        assert key in rock
    assert set(rock["normalisation"]) >= {"centre_mm", "scale", "radius_mm"}
    # The recorded recipe rebuilds the stored rock.
    params = generator.RockParams(**rock["params"])
    mesh = library.rest(library.normalise(generator.generate_rock(params, rock["seed"]))[0])[0]
    assert library.stl_bytes(mesh, "rock_001") == \
        (small_library.directory / "rock_001.stl").read_bytes()
    loaded = library.load_library(small_library.directory)
    assert loaded.names == ["rock_001", "rock_002", "rock_003", "rock_004"]


def test_load_library_detects_altered_and_missing_files(small_library, tmp_path):
    out = tmp_path / "copy"
    out.mkdir()
    for name, data in _tree_bytes(small_library.directory).items():
        (out / name).write_bytes(data)
    stl = out / "rock_002.stl"
    data = bytearray(stl.read_bytes())
    data[100] ^= 1
    stl.write_bytes(bytes(data))
    with pytest.raises(InputError, match="rock_002.stl does not match its manifest checksum"):
        library.load_library(out)
    stl.unlink()
    with pytest.raises(InputError, match="rock_002.stl listed in the manifest is missing"):
        library.load_library(out)
    with pytest.raises(InputError, match="no manifest.json in"):
        library.load_library(tmp_path)


def test_stl_header_has_no_timestamp_and_reads_back():
    mesh = trimesh.creation.icosphere(subdivisions=1)
    data = library.stl_bytes(mesh, "x")
    assert data[:80].rstrip() == b"shapematters x binary STL, units mm"
    back = trimesh.load(trimesh.util.wrap_as_stream(data), file_type="stl")
    assert np.allclose(np.sort(back.vertices, axis=0), np.sort(mesh.vertices, axis=0), atol=1e-6)


# --------------------------------------------------------------------------- #
# Design
# --------------------------------------------------------------------------- #


def test_l18_is_orthogonal():
    for a, b in itertools.combinations(range(8), 2):
        counts = np.bincount(3 * library.L18[:, a] + library.L18[:, b], minlength=9)
        present = counts[counts > 0]
        assert len(present) == len(set(library.L18[:, a])) * len(set(library.L18[:, b]))
        assert np.all(present == 18 // len(present))


def test_design_is_a_lattice_hypercube_with_its_anchors():
    u, method = library.design(18, seed=3, candidates=50)
    assert "orthogonal-array" in method
    levels = np.arange(18) / 17.0
    for column in u.T:
        assert np.allclose(np.sort(column), levels)
    factors = list(generator.DESIGN_FACTORS)
    # the smoothest, most compact run is rock_011 (SMOOTH_ROCK), every factor lowest
    assert library.SMOOTH_ROCK == 11
    assert np.allclose(u[library.SMOOTH_ROCK - 1], 0.0)
    deep = u[:, factors.index("scoop_depth_mm")] == 1.0
    assert u[deep, factors.index("moment_ratio")] == pytest.approx(1 / 17)
    assert np.array_equal(u, library.design(18, seed=3, candidates=50)[0])


def test_library_ranges_table():
    import pandas as pd

    table = pd.DataFrame({"sa_v": [0.3, 0.8], "zingg_c_a": [0.5, 0.6]})
    ranges = library.library_ranges(table)
    assert list(ranges.index) == ["sa_v", "zingg_c_a"]
    assert bool(ranges.loc["sa_v", "covers"]) and not bool(ranges.loc["zingg_c_a", "covers"])
    assert ranges.loc["sa_v", "paper_min"] == 0.36


# --------------------------------------------------------------------------- #
# Command line
# --------------------------------------------------------------------------- #


def test_cli_builds_and_summarises(tmp_path, capsys):
    out = tmp_path / "cli"
    assert main(["specimens", "--out", str(out), "--n", "1", "--seed", "2"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("1 rocks + Brazilian disk in ")
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json", "rock_001.stl",
                                                     "rock_002.stl"]


@pytest.mark.parametrize(("argv", "status", "message"), [
    (["--preset", "granite"], 1, "unknown preset 'granite'; choose one of asteroid"),
    (["--n", "1000"], 1, "--n must be an integer in 1..999"),
    (["--n", "0"], 2, "argument --n: must be a positive integer (>= 1), got 0"),
    (["--seed", "-3"], 2, "argument --seed: must be a non-negative integer (>= 0), got -3"),
])
def test_cli_bad_options_fail_in_one_line_writing_nothing(tmp_path, capsys, argv, status,
                                                           message):
    out = tmp_path / "never"
    if status == 2:  # a usage error: argparse's usage lines, then one error line
        with pytest.raises(SystemExit) as exit_:
            main(["specimens", "--out", str(out), *argv])
        assert exit_.value.code == 2
        assert message in capsys.readouterr().err.strip().splitlines()[-1]
    else:
        assert main(["specimens", "--out", str(out), *argv]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("shapematters: error: ") and message in err[0]
    assert not out.exists()


def test_a_file_the_library_did_not_write_is_never_overwritten(small_library, tmp_path,
                                                               capsys):
    """Issue 15, defect 2: a user's rock_003.stl in the output folder was replaced."""
    out = tmp_path / "mine"
    out.mkdir()
    trimesh.creation.box((7.0, 6.0, 5.0)).export(out / "rock_003.stl")
    mine = (out / "rock_003.stl").read_bytes()
    assert main(["specimens", "--out", str(out), "--n", "3", "--seed", "5"]) == 1
    err = capsys.readouterr().err
    assert "rock_003.stl is not a file of this library" in err and "never overwritten" in err
    assert sorted(p.name for p in out.iterdir()) == ["rock_003.stl"]  # nothing written
    assert (out / "rock_003.stl").read_bytes() == mine
    # the library's own files, changed after it wrote them, are the user's too
    copy = tmp_path / "copy"
    copy.mkdir()
    for name, data in _tree_bytes(small_library.directory).items():
        (copy / name).write_bytes(data)
    (copy / "rock_001.stl").write_bytes(mine)
    with pytest.raises(InputError, match="rock_001.stl is not a file of this library"):
        library.build_library(copy, progress=False, force=True, **SMALL)
    assert (copy / "rock_001.stl").read_bytes() == mine
    # ... and a smaller rebuild removes only the stale files it wrote, unchanged
    (copy / "rock_001.stl").write_bytes((small_library.directory / "rock_001.stl").read_bytes())
    (copy / "rock_004.stl").write_bytes(mine)  # the user replaced the old disk
    manifest = library.build_library(copy, progress=False, n=2, seed=5, disk=False)
    assert manifest.removed == ("rock_003.stl",) and (copy / "rock_004.stl").read_bytes() == mine


def test_cli_defaults_match_the_library():
    from shapematters.cli import build_parser

    args = build_parser().parse_args(["specimens"])
    assert (args.n, args.seed, args.preset) == (library.LIBRARY_SIZE, library.LIBRARY_SEED,
                                                 library.LIBRARY_PRESET)


# --------------------------------------------------------------------------- #
# The full default library
# --------------------------------------------------------------------------- #


@pytest.fixture(scope="module")
def default_library(tmp_path_factory):
    """The default library (seed 7, preset paper) and its descriptor table."""
    import pandas as pd

    from shapematters.descriptors import compute

    manifest = library.build_library(tmp_path_factory.mktemp("default") / "specimens",
                                     progress=False)
    table = pd.DataFrame({path.stem: compute(path) for path in manifest.paths()}).T
    return manifest, table


def test_default_library_is_closed_single_bodies(default_library):
    manifest, _ = default_library
    assert len(manifest.specimens) == 19
    for path in manifest.paths():
        mesh = _load(path)
        assert mesh.is_watertight and mesh.is_winding_consistent
        assert mesh.body_count == 1 and mesh.volume > 0


def test_default_library_reproduces_the_papers_table1(default_library):
    """Each of the seven retained descriptors over the 19 specimens (the disk
    included, as the paper's n = 19): mean within 0.5 paper SD of the paper's,
    SD within a factor 1.5, range covering >= 80 % of the paper's range."""
    from shapematters.descriptors import table1

    comparison = table1.table1_against_paper(default_library[1])
    assert comparison["agrees"].all(), comparison[
        ["mean", "sd", "min", "max", "mean_offset_sd", "sd_ratio", "coverage"]].to_string()
    assert set(library.library_ranges(default_library[1]).index) == set(table1.PAPER_TABLE1)


def test_rock_011_is_the_smooth_convex_specimen(default_library):
    """As the paper's rock_011 (SA/V 0.362, Rnd 1.000, AI 0.018): convex, the
    least angular of the library, roundness within 0.05 of 1."""
    table = default_library[1]
    rock = table.loc["rock_011"]
    assert rock["concavity_depth"] < 0.05 and rock["convexity"] > 0.999
    rocks = table.drop(index="rock_019")
    assert rock["angularity_index"] == rocks["angularity_index"].min()
    assert rock["roundness"] > 0.95 and rock["sa_v"] < 0.4
