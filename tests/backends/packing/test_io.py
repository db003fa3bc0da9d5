"""Packings from other tools: .geo (GenGeo, ESyS-Particle) and sphere tables (packing_io)."""

from __future__ import annotations

import json
import subprocess
import textwrap

import numpy as np
import pytest
import trimesh
from needs import DEBIAN_PYTHON, esys_installed, gengeo_available

from shapematters.backends.bonds import find_bonds
from shapematters.backends.packing import pack_mesh
from shapematters.backends.packing_io import read_csv, read_geo, read_packing, write_csv, write_geo
from shapematters.backends.specimen import Specimen
from shapematters.errors import InputError


@pytest.fixture(scope="module")
def specimen():
    """One of our packings (a cube at 6 particles across), as a Specimen."""
    mesh = trimesh.creation.box([10.0, 10.0, 10.0])
    mesh.apply_translation([0.0, 0.0, 5.0])
    packing = pack_mesh(mesh, particles_across=6, seed=3)
    return Specimen(name="cube", mesh=mesh, h0_mm=10.0, centres_m=packing.centres_m,
                    radii_m=packing.radii_m, bonds=packing.bonds, packing_info=packing.info)


# ----------------------------------------------------------------------------- .geo
def test_geo_round_trip_is_bit_identical(specimen, tmp_path):
    path = write_geo(specimen, tmp_path / "cube.geo")
    back = read_packing(path, units="m", mesh=specimen.mesh)
    assert back.centres_m.tobytes() == specimen.centres_m.tobytes()
    assert back.radii_m.tobytes() == specimen.radii_m.tobytes()
    assert back.bonds.tobytes() == specimen.bonds.tobytes()
    assert back.fingerprint() == specimen.fingerprint()
    assert back.h0_mm == specimen.h0_mm
    assert back.packing_info["bonds"] == "given"


def test_geo_layout_is_what_gengeo_writes_and_yade_reads(specimen, tmp_path):
    lines = write_geo(specimen, tmp_path / "cube.geo", particle_tag=2,
                      bond_tag=7).read_text().splitlines()
    n, m = specimen.n_particles, specimen.n_bonds
    assert lines[0] == "LSMGeometry 1.2"
    assert lines[1].split()[0] == "BoundingBox" and len(lines[1].split()) == 7
    assert lines[2] == "PeriodicBoundaries 0 0 0"
    assert lines[3:6] == ["Dimension 3D", "BeginParticles", "Simple"]
    # YADE's ymport.gengeoFile: the count on line 7, then x y z r on the next n lines
    assert int(lines[6]) == n
    rows = [line.split() for line in lines[7:7 + n]]
    assert all(len(row) == 6 for row in rows)
    assert [int(row[4]) for row in rows] == list(range(n)) and {row[5] for row in rows} == {"2"}
    assert lines[7 + n:10 + n] == ["EndParticles", "BeginConnect", str(m)]
    assert lines[10 + n].split()[2] == "7" and lines[-1] == "EndConnect"
    lo = np.array(lines[1].split()[1:4], dtype=float)
    hi = np.array(lines[1].split()[4:7], dtype=float)
    assert (specimen.centres_m - specimen.radii_m[:, None] > lo).all()
    assert (specimen.centres_m + specimen.radii_m[:, None] < hi).all()


def test_geo_in_mm(specimen, tmp_path):
    back = read_packing(write_geo(specimen, tmp_path / "mm.geo", units="mm"), units="mm")
    np.testing.assert_allclose(back.centres_m, specimen.centres_m, rtol=1e-15, atol=1e-18)
    assert np.array_equal(back.bonds, specimen.bonds)


GENGEO_SCRIPT = textwrap.dedent("""
    import json, sys
    from gengeo import (BoxWithPlanes3D, InsertGenerator3D, MNTable3D, Plane, Vector3)
    lo, hi = Vector3(0, 0, 0), Vector3(4, 4, 4)
    box = BoxWithPlanes3D(lo, hi)
    for point, normal in ((lo, (1, 0, 0)), (lo, (0, 1, 0)), (lo, (0, 0, 1)),
                          (hi, (-1, 0, 0)), (hi, (0, -1, 0)), (hi, (0, 0, -1))):
        box.addPlane(Plane(point, Vector3(*normal)))
    table = MNTable3D(lo, hi, 2.5 * 0.5, 1)
    InsertGenerator3D(0.2, 0.5, 1000, 1000, 1.0e-6, False).generatePacking(box, table, 0, 1)
    table.generateBonds(0, 1.0e-5, 0)
    table.write(sys.argv[1], 1)
    spheres = table.getSphereListFromGroup(0)
    print(json.dumps({"n": len(spheres), "radius_sum": sum(s.Radius() for s in spheres)}))
""")



@pytest.mark.skipif(not gengeo_available(), reason="GenGeo (python3-gengeo) not installed")
def test_reads_a_gengeo_packing(tmp_path):
    script = tmp_path / "make.py"
    script.write_text(GENGEO_SCRIPT)
    geo = tmp_path / "gengeo.geo"
    run = subprocess.run([DEBIAN_PYTHON, str(script), str(geo)], capture_output=True, text=True,
                         timeout=300, check=True, cwd=tmp_path)
    made = json.loads(run.stdout.strip().splitlines()[-1])
    raw = read_geo(geo)
    assert len(raw.radii) == made["n"]
    assert raw.radii.sum() == pytest.approx(made["radius_sum"], rel=1e-8)  # 10 digits in file
    assert (raw.radii >= 0.2 - 1e-9).all() and (raw.radii <= 0.5 + 1e-9).all()
    specimen = read_packing(geo, units="mm")
    assert specimen.n_particles == made["n"]
    assert specimen.packing_info["bonds"] == "given" and specimen.n_bonds > specimen.n_particles
    # GenGeo's bonds join touching spheres (its tolerance 1e-5), all within our gap rule
    c, r = specimen.centres_m, specimen.radii_m
    gap = (np.linalg.norm(c[specimen.bonds[:, 0]] - c[specimen.bonds[:, 1]], axis=1)
           - r[specimen.bonds[:, 0]] - r[specimen.bonds[:, 1]])
    assert np.abs(gap).max() < 1e-5 * 1e-3 + 1e-12
    ours = {tuple(b) for b in find_bonds(c, r, 0.05).tolist()}
    assert {tuple(b) for b in specimen.bonds.tolist()} <= ours
    # the file's ids are GenGeo's, not row numbers: bonds were mapped through them
    assert not np.array_equal(raw.ids, np.arange(len(raw.ids)))


ESYS_SCRIPT = textwrap.dedent("""
    import os, sys
    from esys.lsm import LsmMpi, NRotBondPrms, InteractionScalarFieldSaverPrms
    sim = LsmMpi(numWorkerProcesses=1, mpiDimList=[1, 1, 1])
    sim.initNeighbourSearch(particleType="RotSphere", gridSpacing=float(sys.argv[2]),
                            verletDist=float(sys.argv[2]) / 20)
    sim.setTimeStepSize(1e-9)
    sim.setNumTimeSteps(1)
    sim.readGeometry(sys.argv[1])
    n = sim.getNumParticles()
    sim.createInteractionGroup(NRotBondPrms(name="bonds", normalK=1.0, breakDistance=10.0,
                                            tag=0, scaling=True))
    out = os.path.join(os.path.dirname(sys.argv[1]), "nbonds.dat")
    sim.createFieldSaver(InteractionScalarFieldSaverPrms(
        interactionName="bonds", fieldName="count", fileName=out, fileFormat="SUM",
        beginTimeStep=0, endTimeStep=1, timeStepIncr=1))
    sim.run()
    with open(os.path.join(os.path.dirname(sys.argv[1]), "result.txt"), "w") as f:
        f.write(f"{n} {open(out).read().split()[0]}")
""")


@pytest.mark.engines
@pytest.mark.skipif(not esys_installed(),
                    reason="ESyS-Particle not installed (apt-get install -y esys-particle)")
def test_esys_particle_reads_our_geo(specimen, tmp_path):
    geo = write_geo(specimen, tmp_path / "ours.geo")
    script = tmp_path / "read.py"
    script.write_text(ESYS_SCRIPT)
    spacing = 2.5 * float(specimen.radii_m.max())
    run = subprocess.run(["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", "2",
                          "esysparticle", str(script), str(geo), repr(spacing)],
                         capture_output=True, text=True, timeout=120, cwd=tmp_path, check=False)
    # the counts go to a file: MPI ranks share stdout, and a worker's line can land inside ours
    result = tmp_path / "result.txt"
    assert result.exists(), run.stderr[-2000:]
    n, n_bonds = result.read_text().split()
    assert int(n) == specimen.n_particles
    assert int(float(n_bonds)) == specimen.n_bonds


def test_geo_without_connections_gets_the_gap_rule(specimen, tmp_path):
    bare = Specimen.from_packing(specimen.centres_m, specimen.radii_m, bonds=np.zeros((0, 2)),
                                 units="m")
    back = read_packing(write_geo(bare, tmp_path / "bare.geo"), units="m")
    assert back.packing_info["bonds"] == "gap rule"
    assert np.array_equal(back.bonds, find_bonds(back.centres_m, back.radii_m, 0.05))
    ignored = read_packing(write_geo(specimen, tmp_path / "full.geo"), units="m", bonds="gap")
    assert ignored.packing_info["bonds"] == "gap rule"


GOOD_HEADER = ["LSMGeometry 1.2", "BoundingBox 0 0 0 1 1 1", "PeriodicBoundaries 0 0 0",
               "Dimension 3D", "BeginParticles", "Simple", "2",
               "0.2 0.5 0.5 0.1 10 0", "0.4 0.5 0.5 0.1 20 0", "EndParticles"]


@pytest.mark.parametrize(("lines", "message"), [
    (["Hello 1.2"], "not a .geo file"),
    (["LSMGeometry 2.0"], "version '2.0'"),
    (GOOD_HEADER[:7] + ["0.2 0.5"], "ends inside the particle list"),
    (GOOD_HEADER[:3] + ["Dimension 2D"] + GOOD_HEADER[4:], "needs a 3-D packing"),
    (GOOD_HEADER[:2] + ["PeriodicBoundaries 1 0 0"] + GOOD_HEADER[3:], "periodic boundaries"),
    (GOOD_HEADER + ["BeginConnect", "1", "10 30 0", "EndConnect"], "particle id 30"),
    (GOOD_HEADER + ["BeginConnect", "1", "10 10 0", "EndConnect"], "to itself"),
    (GOOD_HEADER[:5] + ["Sphere"] + GOOD_HEADER[6:], "particle type 'Sphere'"),
])
def test_bad_geo_files(tmp_path, lines, message):
    path = tmp_path / "bad.geo"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=message) as err:
        read_packing(path, units="mm")
    assert "\n" not in str(err.value)


def test_geo_ids_map_to_rows(tmp_path):
    path = tmp_path / "ids.geo"
    path.write_text("\n".join(GOOD_HEADER + ["BeginConnect", "1", "20 10 5", "EndConnect"]))
    raw = read_geo(path)
    assert raw.bonds.tolist() == [[0, 1]] and raw.bond_tags.tolist() == [5]
    specimen = read_packing(path, units="mm")
    np.testing.assert_allclose(specimen.centres_m[1], [0.4e-3, 0.5e-3, 0.5e-3])
    assert specimen.h0_mm == pytest.approx(0.2)  # the packing's z extent, no mesh given


def test_geo_needs_units(specimen, tmp_path):
    with pytest.raises(InputError, match="a .geo file has no units; give units="):
        read_packing(write_geo(specimen, tmp_path / "x.geo"))


# ----------------------------------------------------------------------------- CSV
def test_csv_with_unit_header_round_trip(specimen, tmp_path):
    path = write_csv(specimen, tmp_path / "spheres.csv", units="mm")
    assert path.read_text().splitlines()[0] == "x_mm,y_mm,z_mm,r_mm"
    back = read_packing(path)
    np.testing.assert_allclose(back.centres_m, specimen.centres_m, rtol=1e-15, atol=1e-18)
    np.testing.assert_allclose(back.radii_m, specimen.radii_m, rtol=1e-15)
    assert back.packing_info["bonds"] == "gap rule"
    assert np.array_equal(back.bonds, find_bonds(back.centres_m, back.radii_m, 0.05))


def test_csv_units_argument_and_yade_text_format(tmp_path):
    path = tmp_path / "yade.txt"
    path.write_text("#format x_y_z_r\n0.001 0.002 0.003 0.0005\n0.002 0.002 0.003 0.0005\n")
    centres, radii, units = read_csv(path, units="m")
    assert units == "m" and centres.shape == (2, 3)
    specimen = read_packing(path, units="m")
    np.testing.assert_allclose(specimen.radii_m, 5e-4)
    in_mm = read_packing(path, units="mm")
    np.testing.assert_allclose(in_mm.radii_m, 5e-7)
    assert specimen.n_bonds == 1  # the two spheres touch


def test_csv_header_in_any_order_with_bracket_units(tmp_path):
    path = tmp_path / "spheres.csv"
    path.write_text("id, radius [cm], z [cm], y [cm], x [cm]\n1, 0.1, 0.3, 0.2, 0.1\n")
    centres, radii, units = read_csv(path)
    assert units == "cm"
    np.testing.assert_array_equal(centres, [[0.1, 0.2, 0.3]])
    np.testing.assert_array_equal(radii, [0.1])


@pytest.mark.parametrize(("text", "kw", "message"), [
    ("1 2 3 0.5\n", {}, "does not say its length unit; give units="),
    ("x_mm,y_mm,z_mm,r_mm\n1,2,3,0.5\n", {"units": "m"}, "the header says 'mm'"),
    ("x_mm,y_mm,z_mm\n1,2,3\n", {}, "no column for r"),
    ("x_mm,y_m,z_mm,r_mm\n1,2,3,0.5\n", {}, "mixes units"),
    ("1 2 3\n", {"units": "mm"}, "row 1 has 3 values"),
    ("1 2 3 0.5\n1 2 three 0.5\n", {"units": "mm"}, "row 2 is not numeric"),
    ("1 2 3 0.5\n", {"units": "furlong"}, "unknown length unit 'furlong'"),
    ("# nothing\n", {"units": "mm"}, "no spheres"),
])
def test_bad_csv_files(tmp_path, text, kw, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=message) as err:
        read_packing(path, **kw)
    assert "\n" not in str(err.value)


def test_unknown_format_and_missing_file(tmp_path):
    with pytest.raises(InputError, match="unknown packing format '.xyz'"):
        read_packing(tmp_path / "a.xyz", units="mm")
    with pytest.raises(InputError, match="no such file"):
        read_packing(tmp_path / "missing.geo", units="mm")
