"""The report's calibration section describes the cube's own material and its calibration."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from shapematters.backends.material import load_material, material_toml
from shapematters.pipelines.calibration import PARAMETERS, RESPONSES, box, responses
from shapematters.report import artifacts as A
from shapematters.report import calibration as M
from shapematters.schema import table_column

EXAMPLE = Path(__file__).resolve().parents[2] / "data" / "example_cube.nc"
TARGETS = {"ucs_MPa": 120.0, "bts_MPa": 10.0, "youngs_modulus_GPa": 30.0}


def _cube_material():
    A.use(EXAMPLE)
    name, values = M.cube_material()
    return load_material(name), values


def write_calibration(folder: Path, material, achieved_error: float = 0.01) -> None:
    """A calibration directory as ``shapematters calibrate`` writes one, on a synthetic
    design whose responses are smooth functions of the parameters (no engine)."""
    rng = np.random.default_rng(3)
    lower, upper = box()
    x = lower + (upper - lower) * rng.random((24, len(PARAMETERS)))
    e_bond = material.bond_youngs_modulus_Pa
    rows = []
    for xi in x:
        e = 0.4 * e_bond * 1e-9 * (1 + 0.2 * xi[2])
        row = {"round": 0, **{p[0]: v for p, v in zip(PARAMETERS, xi, strict=True)},
               "seed": 0, "youngs_modulus_GPa": e, "ucs_MPa": 1e3 * e * 10 ** xi[0] * 4,
               "bts_MPa": 1e3 * e * 10 ** xi[0] * (0.5 + 0.1 * xi[1])}
        row.update(zip(RESPONSES, responses(row, e_bond), strict=True))
        rows.append(row)
    folder.mkdir(parents=True)
    pd.DataFrame(rows).to_csv(folder / "design.csv", index=False)
    validation = pd.DataFrame([{"attempt": 1, "seed": 1000 + k,
                                **{key: v * (1 + achieved_error) for key, v in TARGETS.items()}}
                               for k in range(3)])
    validation.to_csv(folder / "validation.csv", index=False)
    record = {"targets": {"name": material.name, "source": "assumed for the test", **TARGETS,
                          "tolerance": 0.05},
              "achieved": {k: {"mean": v * (1 + achieved_error), "std": 0.0, "runs": 3,
                               "relative_error": achieved_error} for k, v in TARGETS.items()},
              "targets_met": abs(achieved_error) <= 0.05, "design_points": len(rows),
              "mean_radius_mm": 10 / 24, "cpu_time_s": 3600.0,
              "parameters": {p[0]: float(v) for p, v in zip(PARAMETERS, x[0], strict=True)},
              "surrogate_loo_rms": dict.fromkeys(RESPONSES, 0.01),
              "surrogate_noise_std": dict.fromkeys(RESPONSES, 0.005),
              "predicted": dict.fromkeys(RESPONSES, -5.0),
              "achievable_ucs_over_bts_max": 7.5}
    (folder / f"{material.name}.toml").write_text(material_toml(material, record))


@pytest.fixture()
def section():
    yield M
    M.use(None)
    M._read.cache_clear()


def test_an_uncalibrated_material_is_said_to_be_one(section, tmp_path):
    material, _ = _cube_material()
    M.use(tmp_path / "nothing-here")
    text = M.summary_text()
    assert "no calibration" in text and "shapematters calibrate" in text
    assert material.name in text
    assert M.targets_table().empty and M.surrogate_table().empty
    assert M.design_figure().texts or M.design_figure().axes[0].texts
    assert len(M.material_table()) >= 9  # the cube's values are shown all the same


def test_the_calibration_of_the_cubes_material_is_shown(section, tmp_path):
    material, used = _cube_material()
    write_calibration(tmp_path / "cal", material)
    M.use(tmp_path / "cal")
    text = M.summary_text()
    assert "every target is met within 5 %" in text and "differ" not in text
    assert "12 particles across" in text and "1.00 CPU h" in text
    table = M.targets_table()
    assert list(table["target"]) == ["UCS (MPa)", "BTS (MPa)", "E (GPa)"]
    np.testing.assert_allclose(table["error %"], 1.0)
    shown = M.material_table().set_index("parameter")["value"]
    assert shown["bond youngs modulus"] == pytest.approx(used["bond_youngs_modulus_Pa"] / 1e9)
    assert shown["bond cohesion"] == pytest.approx(used["bond_cohesion_Pa"] / 1e6)
    assert len(M.surrogate_figure().axes) >= 6  # three surfaces (+ colour bars), three LOO
    assert len(M.design_figure().axes) >= 2


def test_a_calibration_of_other_values_is_flagged(section, tmp_path):
    material, _ = _cube_material()
    write_calibration(tmp_path / "cal", material.replace(bond_cohesion_Pa=77e6),
                      achieved_error=0.2)
    M.use(tmp_path / "cal")
    text = M.summary_text()
    assert "not all met" in text and "differ from this calibration" in text


def test_the_forces_row_reads_the_claims_and_ranks_the_disk():
    A.use(EXAMPLE)
    table = M.forces_table().set_index("quantity")
    assert table.loc["static F_f range (kN)", "paper"] == "1.6 – 16.1"
    rank, of = M.disk_rank()
    statics = A.analysis_table(A.load_cube())[table_column("peak_force", "static")]
    assert of == statics.notna().sum()
    assert rank == 1 + int((statics > statics[A.reference_specimen()]).sum())
    assert table.loc["disk's static F_f rank (1 = strongest)", "ours"] == f"{rank} of {of}"
    assert json.loads(A.load_cube().attrs["campaign_json"])["material"] in M.summary_text()
