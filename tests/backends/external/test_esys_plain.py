"""ESyS-Particle run as its users run it (``backends.esys_plain``) against the Numba engine.

The plain script is checked as text (units, the documented calls), then run on a
GenGeo packing of the disk, GenGeo's own ``.geo`` file read by ``readGeometry``
(Debian's ``python3-gengeo`` and ``esys-particle``; CI installs both, so nothing
here is skipped there).
"""

from __future__ import annotations

import pytest
from needs import esys_installed

from shapematters.backends import esys_plain, load_material
from shapematters.backends.material import PLACEHOLDER_MATERIAL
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
