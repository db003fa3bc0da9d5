"""ESyS-Particle run as its users run it (``backends.esys_plain``) against the Numba engine.

The plain script is checked as text (units, the documented calls), then run on a
GenGeo packing of the disk, GenGeo's own ``.geo`` file read by ``readGeometry``
(Debian's ``python3-gengeo`` and ``esys-particle``; CI installs both, so nothing
here is skipped there).
"""

from __future__ import annotations

import numpy as np
import pytest
from needs import esys_installed

from shapematters.backends import esys_plain, load_material
from shapematters.backends.material import PLACEHOLDER_MATERIAL
from shapematters.backends.packing_io import read_packing
from shapematters.backends.scenes import StaticScene
from shapematters.errors import InputError

MAT = load_material(PLACEHOLDER_MATERIAL)  # the numbers below are its values


def _script(**changes):
    values = dict(material=MAT, scene=StaticScene(platen_friction=0.0), dt_s=2e-8,
                  n_steps=1000, ramp_steps=100, r_min_m=0.5e-3, r_max_m=1.0e-3,
                  particle_tags=[0, 3, 3], bond_tag=7, record_every=50, bond_list_every=None)
    values.update(changes)
    return esys_plain.plain_static_script(**values)


def test_plain_script_is_written_in_mm_ms_g_with_the_documented_calls():
    text = _script(material=MAT.replace(contact_static_friction=0.75))
    compile(text, esys_plain.SCRIPT_NAME, "exec")
    # SI -> mm, ms, g: 20 GPa = 20000 MPa, 40 MPa, 2650 kg/m^3 = 2.65e-3 g/mm^3, 2e-8 s
    for fragment in ("youngsModulus=20000.0", "cohesion=40.0", "tanAngle=0.6", "tag=7",
                     "dynamicMu=0.6", "staticMu=0.75", "setTimeStepSize(2e-05)",
                     "normalK=10000.0", "viscosity=0.7", "vPlate=Vec3(0.0, 0.0, -0.1)",
                     "rampTime=100", f'readGeometry("{esys_plain.GEO_NAME}")',
                     "gridSpacing=2.5", "verletDist=0.1", "setNumTimeSteps(1000)",
                     "createExclusion(interactionName1=\"bonds\"",
                     "sim.addPreTimeStepRunnable(wall_loader)"):
        assert fragment in text, fragment
    # one density per particle tag of the file, in g/mm^3
    assert text.count("setParticleDensity(") == 2
    assert "setParticleDensity(tag=3, mask=-1, Density=0.00265)" in text
    assert "WallVectorFieldSaverPrms" in text and "RAW_WITH_ID" not in text


def test_plain_script_without_savers_only_steps():
    text = _script(record_every=None, bond_list_every=10)
    assert "FieldSaver" not in text
    compile(text, esys_plain.SCRIPT_NAME, "exec")


def test_plain_script_refuses_non_finite_numbers():
    with pytest.raises(InputError, match="not finite"):
        _script(dt_s=float("nan"))


def test_plain_run_refuses_frictional_platens(tiny):
    with pytest.raises(InputError, match="platen_friction=0"):
        esys_plain.run_plain_static(tiny, 10, scene=StaticScene())


def test_plain_run_refuses_a_geo_file_of_another_packing(tiny, tmp_path):
    from shapematters.backends.packing_io import write_geo
    from shapematters.backends.specimen import Specimen

    other = Specimen.from_packing([[0, 0, 0.5], [0, 0, 1.5]], [0.5, 0.5], name="pair")
    geo = write_geo(other, tmp_path / "pair.geo", units="mm")
    if not esys_installed():
        pytest.skip("ESyS-Particle not installed")
    with pytest.raises(InputError, match="not the specimen's packing"):
        esys_plain.run_plain_static(tiny, 10, scene=StaticScene(platen_friction=0.0),
                                    geo=geo, workdir=tmp_path)


#: Bounds of the plain script against Numba on GenGeo's disk (``conftest.GENGEO_DISK``) in
#: the scene below, each from a measurement (benchmarks/results/esys_plain.md):
#:
#: * the force on the rising branch, before the first break: the laws, walls and damping
#:   are the same, so the curves differ by rounding and the tutorial's wall ramp (its speed
#:   at step n is n / n_ramp of the final one, the engine's (n + 1/2) / n_ramp: the plain
#:   platen trails by 0.44 of a step's travel).  Measured 3.5e-4 of F_f; bound 1e-3.
#: * K_a (25-75 % of F_f, on that branch): measured -1.2e-4; rounding-level changes of
#:   Numba's own run (dt x (1 + 1e-9 ... 1.1e-8), positions x (1 + 1e-12 N(0,1)); with the
#:   run itself 13 runs) spread it over 1.5e-4; a 1 % change of the bond modulus moves it
#:   by 1.1e-3.  Bound 5e-4.
#: * F_f: the first crack comes after two bonds broke (record 73 of 98), when the run has
#:   begun to amplify rounding: the same 13 Numba runs give F_f 274.42 N, sd 0.34
#:   N (0.12 %), range 0.36 %; the plain script's 274.70 N is 0.85 sd from their mean and
#:   -0.03 % from the unperturbed run.  Bound 0.4 %, three of those sd: tighter would test
#:   the rounding, not the law (the projected shear force of the contact law, which ESyS
#:   does not make, put F_f at +0.16 %, inside it: the contact test catches that, see
#:   tests/backends/bpm/test_contact.py).
#: * the broken bonds: all 10 the same, each in the bond list saved after Numba's break
#:   (within one record; 638 and 644 break 0.08 record apart and swap in some perturbed
#:   runs, so the order is compared by record, not by rank).
F_F_BOUND = 4e-3
K_A_BOUND = 5e-4
CURVE_BOUND = 1e-3


#: 0.25 m/s and half the stability limit (the defaults: 0.1 m/s, 0.2): 5x fewer steps, as
#: the tutorial's wall loader exchanges an MPI message every step, which costs most of a
#: plain run on a loaded machine.  Agreement of the laws needs the same scene in both
#: engines, not a quasi-static one (benchmarks/results/esys_plain.md).
SCENE = {"platen_speed_m_s": 0.25, "dt_safety": 0.5}


@pytest.mark.slow
@pytest.mark.engines
def test_numba_agrees_with_a_plain_esys_script_on_a_gengeo_disk(gengeo_disk):
    """GenGeo's file, GenGeo's bonds, ESyS run by the plain script: the curve to 1e-3, K_a to
    5e-4, F_f to 0.4 %, the same bonds breaking at the same records.

    Bounds and their measurement: :data:`F_F_BOUND`.

    Same packing, bonds, scene (frictionless platens, the default ramp, 0.25 m/s,
    local damping 0.7, contact mu 0.4) and time step (0.5 x the stability limit).
    The plain script differs from the engine in everything but the physics: mm-ms-g
    units, GenGeo's particle ids and order, readGeometry and setParticleDensity
    instead of per-particle masses, the tutorial's wall loader.  Both histories are
    read by the shared reduction (first crack, K_a on 25-75 % of F_f); the same bonds
    must break, each within a record of Numba's break.
    """
    from shapematters import backends

    if not esys_installed():
        pytest.skip("ESyS-Particle not installed")
    specimen = read_packing(gengeo_disk, units="mm")
    assert specimen.packing_info["bonds"] == "given"
    material = MAT.replace(contact_friction=0.4)
    scene = StaticScene(platen_friction=0.0, **SCENE)
    scene = scene.replace(dt_s=esys_plain.plain_time_step(specimen, material, scene))
    numba = backends.get("numba", material=material, threads=1).run_static(
        specimen, scene=scene)
    assert numba.provenance["stop_reason"] == "force_drop"
    plain = esys_plain.run_plain_static(
        specimen, numba.provenance["steps"], material=material, scene=scene, geo=gengeo_disk,
        bond_list_every=scene.record_every, timeout_s=7200)
    ours, theirs = numba.history, plain.history
    assert len(theirs) == len(ours)
    np.testing.assert_allclose(theirs["time_s"], ours["time_s"], rtol=1e-12)
    broken = ours["bonds_broken"].to_numpy()
    rising = (np.arange(len(ours)) < np.argmax(broken > 0)) & (
        ours["force_kN"] > 0.05 * numba.peak_force_kN)
    force, force_ref = theirs["force_kN"][rising], ours["force_kN"][rising]
    assert rising.sum() >= 10
    assert np.max(np.abs(force - force_ref)) < CURVE_BOUND * numba.peak_force_kN
    expected = numba.outputs()
    assert plain.outputs["peak_force_kN"] == pytest.approx(expected["peak_force_kN"],
                                                          rel=F_F_BOUND)
    assert plain.outputs["stiffness_kN"] == pytest.approx(expected["stiffness_kN"],
                                                         rel=K_A_BOUND)
    # the same bonds break, each within one record of Numba's break (a bond breaking at a
    # record's own step may be listed before or after that record's save)
    record_dt = scene.record_every * scene.dt_s
    ours_at = {int(b): t / record_dt for t, b in zip(numba.events["time_s"],
                                                     numba.events["bond"], strict=True)}
    theirs_at = {int(b): t / record_dt for t, b in zip(plain.breaks["time_s"],
                                                       plain.breaks["bond"], strict=True)}
    assert len(ours_at) >= 10 and set(theirs_at) == set(ours_at)  # 10 measured
    assert all(abs(theirs_at[b] - ours_at[b]) <= 1.0 for b in ours_at)
