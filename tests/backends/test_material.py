"""Material: the static and sliding friction coefficients of contacts; the default rock is
the calibration's output."""

from pathlib import Path

import pytest

from shapematters.backends.material import PLACEHOLDER_MATERIAL, load_material
from shapematters.errors import InputError


def test_static_friction_left_out_is_the_sliding_one_and_follows_it():
    material = load_material(PLACEHOLDER_MATERIAL)  # it leaves the static coefficient out
    assert material.contact_static_friction is None
    assert material.static_friction == material.contact_friction
    assert material.replace(contact_friction=0.4).static_friction == 0.4
    assert material.as_dict()["contact_static_friction"] == material.contact_friction


def test_static_friction_given_is_kept():
    material = load_material().replace(contact_friction=0.4, contact_static_friction=0.6)
    assert (material.contact_friction, material.static_friction) == (0.4, 0.6)
    assert material.as_dict()["contact_static_friction"] == 0.6


def test_static_friction_below_the_sliding_one_is_refused():
    with pytest.raises(InputError, match=r"contact_static_friction \(0.3\) must be >= "
                                         r"contact_friction \(0.4\)"):
        load_material().replace(contact_friction=0.4, contact_static_friction=0.3)


CALIBRATED = Path(__file__).resolve().parents[2] / "data" / "calibration" / "siltstone"


def test_the_default_material_is_the_calibrations_output_exactly():
    """materials.toml's default rock is what `shapematters calibrate` wrote, value for value,
    with the same calibration record (so the package never runs another version of it)."""
    from shapematters.backends.material import DEFAULT_MATERIAL, calibration_record, load_material

    written = CALIBRATED / f"{DEFAULT_MATERIAL}.toml"
    assert load_material(DEFAULT_MATERIAL) == load_material(str(written))
    assert calibration_record(DEFAULT_MATERIAL) == calibration_record(str(written))
    record = calibration_record(DEFAULT_MATERIAL)
    assert record["targets"]["name"] == DEFAULT_MATERIAL
    assert set(record["achieved"]) == {"ucs_MPa", "bts_MPa", "youngs_modulus_GPa"}
    for name in ("design.csv", "validation.csv", "calibration.json", "calibration.png"):
        assert (CALIBRATED / name).is_file(), name
