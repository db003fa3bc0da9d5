"""The report's calibration section: the material the cube ran on, how it was calibrated,
and the forces it gives beside the paper's.

The material is the cube's own (its ``material`` and ``material_values`` attributes, so
the section can never describe another material than the one the runs used).  Its
calibration is read from the directory ``shapematters calibrate`` wrote
(``data/calibration/<material>/``: ``design.csv``, ``validation.csv`` and
``<material>.toml`` with the ``[<material>.calibration]`` record); a cube on an
uncalibrated material gets a section that says so and names the command.  The report
cells only call these functions.
"""

from __future__ import annotations

import functools
import json
import os
from pathlib import Path

import numpy as np
import pandas as pd

from shapematters.report import artifacts as A
from shapematters.report.display import code_span, literal

#: Where ``shapematters calibrate`` writes by default (one folder per material), relative to
#: the directory the report runs in.
CALIBRATIONS = Path("data") / "calibration"
_chosen: dict[str, Path] = {}


def use(path: str | os.PathLike | None) -> None:
    """Read calibrations from ``path`` (the report's ``calibration`` parameter): a folder of
    calibration directories (``<path>/<material>/``) or one calibration directory; None:
    :data:`CALIBRATIONS`."""
    _chosen.clear()
    if path is not None:
        _chosen["path"] = Path(path)


def cube_material() -> tuple[str, dict]:
    """(name, parameter values in SI) of the material the cube's runs used."""
    attrs = A.load_cube().attrs
    config = json.loads(attrs.get("campaign_json", "{}"))
    return str(attrs.get("material", config.get("material", "?"))), \
        dict(config.get("material_values", {}))


def calibration_dir() -> Path:
    """The calibration directory of the cube's material (it may not exist)."""
    name = cube_material()[0]
    path = _chosen.get("path") or CALIBRATIONS
    return path if (path / f"{name}.toml").is_file() else path / name


@functools.lru_cache(maxsize=4)
def _read(directory: str, name: str):
    from shapematters.backends.material import calibration_record, load_material

    folder = Path(directory)
    toml = folder / f"{name}.toml"
    if not (toml.is_file() and (folder / "design.csv").is_file()):
        return None
    validation = folder / "validation.csv"
    return {"record": calibration_record(str(toml)), "material": load_material(str(toml)),
            "geometry": _geometry(folder / "calibration.json"),
            "design": pd.read_csv(folder / "design.csv"),
            "validation": pd.read_csv(validation) if validation.is_file() else pd.DataFrame()}


def _geometry(path: Path):
    """The lab specimens' sizes the calibration ran (its ``calibration.json``; the default
    :class:`~shapematters.backends.labtests.LabGeometry` when the file is absent)."""
    from shapematters.backends.labtests import LabGeometry

    if not path.is_file():
        return LabGeometry()
    stored = json.loads(path.read_text())["config"]["geometry"]
    return LabGeometry(**{k: float.fromhex(v) if isinstance(v, str) else float(v)
                          for k, v in stored.items()})


def calibration() -> dict | None:
    """The cube material's calibration (record, material, design, validation), or None."""
    name, _ = cube_material()
    return _read(str(calibration_dir().resolve()), name)


def _matches_cube(found: dict) -> bool:
    """True when the calibrated material's values are the ones the cube's runs used."""
    _, used = cube_material()
    values = found["material"].as_dict()
    return bool(used) and all(np.isclose(values[k], v, rtol=1e-12)
                              for k, v in used.items() if k in values and v is not None)


def summary_text() -> str:
    """The section's opening: which material, calibrated how, and how well."""
    name, _ = cube_material()
    found = calibration()
    if found is None:
        return (f"The cube's runs used the material {code_span(name)}, which has no "
                f"calibration at {code_span(calibration_dir())}: its forces are those of "
                "stated placeholder values, not of a rock. `shapematters calibrate` fits the "
                "bond parameters to a rock's UCS, Brazilian strength and Young's modulus.")
    record = found["record"]
    targets = record["targets"]
    achieved = record["achieved"]
    parts = [f"{_label(k)} {a['mean']:.3g} ± {a['std']:.2g} (target {targets[k]:g}, "
             f"{100 * a['relative_error']:+.1f} %)" for k, a in achieved.items()]
    g = found["geometry"]
    across = g.ucs_diameter_mm / (2 * record["mean_radius_mm"])
    met = ("every target is met within "
           if record["targets_met"] else "the targets are not all met within ")
    same = ("" if _matches_cube(found) else " **The cube's material values differ from "
            "this calibration's: the cube was run on another version of the material.**")
    return (f"The cube's runs used {code_span(name)}, calibrated by `shapematters calibrate` "
            f"on assumed targets ({literal(targets['source'])}). The design ran "
            f"{record['design_points']} points of UCS (D{g.ucs_diameter_mm:g} × "
            f"H{g.ucs_height_mm:g} mm cylinder) and Brazilian (D{g.disk_diameter_mm:g} × "
            f"t{g.disk_thickness_mm:g} mm disk) tests at {across:.0f} particles across the "
            f"{g.ucs_diameter_mm:g} mm diameter, "
            f"the main job's resolution, in {record['cpu_time_s'] / 3600:.2f} CPU h. On "
            f"{max(a['runs'] for a in achieved.values())} fresh packing seeds the calibrated "
            f"material gives {'; '.join(parts)}: {met}{100 * targets['tolerance']:.0f} %. "
            f"The largest UCS/BTS the design reached is "
            f"{record['achievable_ucs_over_bts_max']:.1f}; the target's is "
            f"{targets['ucs_MPa'] / targets['bts_MPa']:.1f}.{same}")


def _label(key: str) -> str:
    return {"ucs_MPa": "UCS (MPa)", "bts_MPa": "BTS (MPa)",
            "youngs_modulus_GPa": "E (GPa)"}.get(key, key)


def targets_table() -> pd.DataFrame:
    """Each target: its value, the validation runs' mean, SD, runs and relative error."""
    found = calibration()
    if found is None:
        return pd.DataFrame(columns=["target", "value", "achieved", "SD", "runs", "error %"])
    record = found["record"]
    rows = [(_label(k), record["targets"][k], a["mean"], a["std"], a["runs"],
             100 * a["relative_error"]) for k, a in record["achieved"].items()]
    return pd.DataFrame(rows, columns=["target", "value", "achieved", "SD", "runs", "error %"])


def material_table() -> pd.DataFrame:
    """The micro-parameters the cube's runs used, in the paper's units."""
    _, used = cube_material()
    scale = {"_Pa": (1e-9, "GPa"), "_kg_m3": (1.0, "kg/m³")}
    rows = []
    for key, value in used.items():
        if value is None:
            continue
        factor, unit = next(((f, u) for end, (f, u) in scale.items() if key.endswith(end)),
                            (1.0, "–"))
        if key == "bond_cohesion_Pa":
            factor, unit = 1e-6, "MPa"
        rows.append((key.removesuffix("_Pa").removesuffix("_kg_m3").replace("_", " "),
                     float(value) * factor, unit))
    return pd.DataFrame(rows, columns=["parameter", "value", "unit"])


def surrogate_table() -> pd.DataFrame:
    """Per response: the surrogate's LOO RMS error, its fitted noise SD and the value it
    predicts at the optimum (natural logarithms of ratios)."""
    found = calibration()
    if found is None:
        return pd.DataFrame(columns=["response", "LOO RMS", "noise SD", "predicted"])
    r = found["record"]
    return pd.DataFrame([(k, r["surrogate_loo_rms"][k], r["surrogate_noise_std"][k],
                          r["predicted"][k]) for k in r["surrogate_loo_rms"]],
                        columns=["response", "LOO RMS", "noise SD", "predicted"])


def design_figure():
    """The design against the targets and the achievable UCS/BTS front."""
    from shapematters.pipelines.calibration_figure import design_figure as figure

    found = calibration()
    if found is None:
        return A.no_figure(f"no calibration at {calibration_dir()}")
    r = found["record"]
    return figure(found["design"], found["validation"], r["targets"], r["targets"]["name"],
                  r["targets_met"], r["design_points"])


def surrogate_figure():
    """The surrogate's response surfaces at the calibrated point and its LOO fit."""
    from shapematters.pipelines.calibration_figure import surrogate_figure as figure

    found = calibration()
    if found is None:
        return A.no_figure(f"no calibration at {calibration_dir()}")
    return figure(found["design"], seed=0, parameters=found["record"]["parameters"])


def forces_table() -> pd.DataFrame:
    """Our F_f ranges (static, dynamic), the dynamic/static ratio and the disk's place in
    the static ranking, beside the paper's (section 4.1), from the report's claims."""
    from shapematters.report import checked

    claims = {c.key: c for c in checked.claims()}
    rows = []
    for key, label in (("forces.static_range", "static F_f range (kN)"),
                       ("forces.dynamic_range", "dynamic F_f range (kN)"),
                       ("forces.amplification", "F_f dynamic / static (median)")):
        claim = claims.get(key)
        if claim is not None:
            rows.append((label, _show(claim.paper), _show(claim.ours), claim.verdict))
    rank = disk_rank()
    if rank is not None:
        rows.append(("disk's static F_f rank (1 = strongest)", "mid-to-upper range",
                     f"{rank[0]} of {rank[1]}", "–"))
    return pd.DataFrame(rows, columns=["quantity", "paper", "ours", "verdict"])


def disk_rank(mode: str = "static") -> tuple[int, int] | None:
    """(rank of the reference disk's F_f among all specimens, 1 = strongest; specimens)."""
    from shapematters import schema

    table = A.analysis_table(A.load_cube())
    disk = A.reference_specimen()
    column = schema.table_column("peak_force", mode)
    if disk is None or column not in table or not np.isfinite(table.loc[disk, column]):
        return None
    values = table[column].dropna()
    return int((values > values[disk]).sum()) + 1, int(len(values))


def _show(value) -> str:
    if isinstance(value, (tuple, list)):
        return " – ".join(f"{v:.3g}" for v in value)
    return f"{value:.3g}" if isinstance(value, (int, float)) else str(value)
