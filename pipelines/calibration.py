"""Calibration of the bond micro-parameters on a rock's UCS, Brazilian strength and modulus.

The lab tests are :mod:`shapematters.backends.labtests` (a D10 x H20 cylinder and a
D10 x t5 disk on the packer and engine of the campaign); the surrogate and its inversion
are :mod:`shapematters.pipelines.surrogate`.

The scaling that makes the design small
---------------------------------------
Every force of the model is a stiffness times a displacement or a strength: bond
stiffnesses are proportional to the bond Young's modulus ``E`` (at fixed bond Poisson
ratio), bond strengths to the cohesion ``C`` (at fixed ``tan phi``), contact and wall
stiffnesses to the contact modulus and ``E``.  Multiply ``E``, ``C``, the contact modulus
and the density by one factor ``s`` and the equations of motion are unchanged (forces and
masses both times ``s``; the time step, set by ``sqrt(m / k)``, is unchanged; local damping
and friction are ratios): every trajectory is the same, every force and stress is ``s``
times larger and every strain the same (``tests/backends/test_labtests_engine.py`` checks it
on a packed disk: the same history to rounding, forces times ``s``).  The failure
criterion compares forces with strengths only, ``Fn / Fn_max + |Mb| / Mb_max``, but
``Fn`` is measured from the rest length ``r1 + r2``, and unbonded neighbours touch at
fixed *displacements*, so scaling the strengths alone at fixed ``E`` is not exact: the
break strain ``C / (tan phi E)`` is a parameter in its own right.  Hence the
dimensionless parameters are ``log10(C / E)``, ``tan phi`` and the bond Poisson ratio,
and the responses ``UCS / E_macro``, ``BTS / E_macro`` and ``E_macro / E``; the absolute
scale follows: ``E = E_target / (E_macro / E)``.  The design runs at the base material's
``E`` and density; the calibrated material keeps the base density, which departs from
the exact similarity only through inertia, i.e. through how quasi-static the loading is
(the validation runs, at the calibrated values themselves, measure the result).
So the Young's modulus target is met by construction (to the surrogate's error on
``E_macro / E``), and the inversion needs the other two only.

A calibration directory holds::

    calibration.json          configuration, targets, base material (a changed one is refused)
    packings/<test>-s<k>.npz  the lab specimens, packing seed k
    runs/<test>-<key>.nc      one run file per run, named by its run key (so a run with
                              other material values is never reused)
    design.csv                every design point: parameters, outputs, responses
    validation.csv            the runs at the optimum on fresh packing seeds
    <name>.toml               the calibrated material with its calibration record
    calibration.png           the design, the achievable front and the targets

Rerunning the same command resumes: finished runs are read back, only missing ones run.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path

import numpy as np
import pandas as pd

from shapematters.backends.labtests import LAB_TESTS, LabGeometry, lab_outputs, lab_specimen
from shapematters.errors import InputError
from shapematters.io import write_text_atomic
from shapematters.pipelines.execution import RunTask, execute
from shapematters.pipelines.surrogate import Surrogate, invert, latin_hypercube, refinement_points
from shapematters.pipelines.targets import Targets, load_targets

#: The design parameters and their box: name, lower, upper.
PARAMETERS = (("log10_cohesion_over_E", -3.7, -2.0),
              ("bond_tan_friction_angle", 0.2, 3.0),
              ("bond_poisson_ratio", 0.05, 0.45))
#: The surrogate's responses (natural logarithms of ratios).
RESPONSES = ("log_ucs_over_E", "log_bts_over_E", "log_E_over_bond_E")
#: Packing seeds of the validation runs start here (the design uses 0 .. packings-1).
VALIDATION_SEED0 = 1000


@dataclasses.dataclass(frozen=True)
class CalibrationConfig:
    """What a calibration runs; everything that changes a number is in here."""

    targets: str
    mean_radius_mm: float = 0.6
    design_points: int = 40
    design_seed: int = 0
    packings: int = 4
    refine_rounds: int = 2
    refine_points: int = 6
    validation_seeds: int = 3
    #: Validations at most; after a failed one its runs join the design and the fit is redone.
    validation_rounds: int = 2
    backend: str = "numba"
    geometry: LabGeometry = LabGeometry()

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mean_radius_mm) and self.mean_radius_mm > 0):
            raise InputError(f"mean radius must be > 0 mm, got {self.mean_radius_mm!r}")
        for name, low in (("design_points", 4), ("packings", 1), ("refine_rounds", 0),
                          ("refine_points", 1), ("validation_seeds", 1),
                          ("validation_rounds", 1)):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= low):
                raise InputError(f"calibration {name.replace('_', ' ')} must be an integer "
                                 f">= {low}, got {value!r}")


def box() -> tuple[np.ndarray, np.ndarray]:
    return (np.array([p[1] for p in PARAMETERS]), np.array([p[2] for p in PARAMETERS]))


def fit_surrogate(design: pd.DataFrame, seed: int) -> Surrogate:
    """The surrogate of a design table (``design.csv``): one GP per response over the
    parameters, on the rows whose three responses are finite."""
    ok = design[list(RESPONSES)].notna().all(axis=1)
    lower, upper = box()
    x = design.loc[ok, [p[0] for p in PARAMETERS]].to_numpy()
    y = design.loc[ok, list(RESPONSES)].to_numpy()
    return Surrogate(lower, upper, seed=seed).fit(x, y)


def material_at(base, x, youngs_Pa: float, name: str | None = None, description: str = ""):
    """The material of dimensionless parameters ``x`` at bond Young's modulus ``youngs_Pa``.

    Cohesion ``E 10**x[0]``, ``tan phi = x[1]``, bond Poisson ratio ``x[2]``; the contact
    modulus keeps its ratio to the bond modulus; density, contact Poisson ratio, friction
    and wall factor are the base material's.
    """
    return base.replace(name=name or base.name, description=description or base.description,
                        bond_youngs_modulus_Pa=float(youngs_Pa),
                        bond_cohesion_Pa=float(youngs_Pa * 10.0 ** float(x[0])),
                        bond_tan_friction_angle=float(x[1]), bond_poisson_ratio=float(x[2]),
                        contact_youngs_modulus_Pa=float(
                            youngs_Pa * base.contact_youngs_modulus_Pa
                            / base.bond_youngs_modulus_Pa))


def responses(outputs: dict, bond_youngs_Pa: float) -> np.ndarray:
    """The surrogate's three responses of one (UCS, BTS, E) triple (MPa, MPa, GPa)."""
    e_macro = outputs["youngs_modulus_GPa"] * 1e9
    return np.array([math.log(outputs["ucs_MPa"] * 1e6 / e_macro),
                     math.log(outputs["bts_MPa"] * 1e6 / e_macro),
                     math.log(e_macro / bond_youngs_Pa)])


def target_responses(targets: Targets) -> np.ndarray:
    v = targets.values
    e = v["youngs_modulus_GPa"] * 1e9
    return np.array([math.log(v["ucs_MPa"] * 1e6 / e), math.log(v["bts_MPa"] * 1e6 / e),
                     0.0])


def response_weights(targets: Targets) -> np.ndarray:
    """UCS and BTS by their priority; the modulus is met by the scale (weight 0)."""
    return np.array([targets.weight("ucs_MPa"), targets.weight("bts_MPa"), 0.0])


class Calibration:
    """A resumable calibration in ``directory`` (module docstring)."""

    def __init__(self, directory: str | os.PathLike, config: CalibrationConfig,
                 base_material=None, specimen_factory=lab_specimen) -> None:
        from shapematters import backends
        from shapematters.backends.material import load_material

        self.dir = Path(directory)
        self.config = config
        self.targets = load_targets(config.targets)
        self.base = base_material or load_material(self.targets.base_material)
        self.spec = backends.spec(config.backend) if ":" not in config.backend \
            else config.backend
        self.specimen_factory = specimen_factory
        self.notes: list[str] = []

    # ------------------------------------------------------------------ bookkeeping
    def record(self) -> dict:
        from shapematters.runkey import _canonical, material_values

        return {"config": _canonical({**dataclasses.asdict(self.config), "targets": None}),
                "targets": self.targets.as_dict(),
                "base_material": _canonical(material_values(self.base))}

    def _check_directory(self) -> None:
        from shapematters.io import check_output_folder

        check_output_folder(self.dir)
        path = self.dir / "calibration.json"
        record = self.record()
        if path.exists():
            stored = json.loads(path.read_text())
            if stored != json.loads(json.dumps(record)):
                raise InputError(f"{self.dir} holds a calibration with another configuration, "
                                 "targets or base material; use another --out directory")
            return
        self.dir.mkdir(parents=True, exist_ok=True)
        write_text_atomic(path, json.dumps(record, indent=1, sort_keys=True) + "\n")

    def specimen_path(self, test: str, seed: int) -> Path:
        path = self.dir / "packings" / f"{test}-s{seed}.npz"
        if not path.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
            specimen = self.specimen_factory(test, self.config.mean_radius_mm, seed,
                                             self.config.geometry)
            specimen.save(path)
        return path

    # ------------------------------------------------------------------ running
    def evaluate(self, materials: list, seeds: list[int], scheduler: str = "local",
                 n_workers: int | None = None, progress: bool | None = None,
                 desc: str = "runs", options: dict | None = None) -> pd.DataFrame:
        """UCS, BTS and E of each (material, packing seed); NaN where a run failed.

        ``options``: static scene options of every run (e.g. ``platen_friction=0`` to
        compare with an engine that has frictionless platens only); part of the run key.
        """
        from shapematters import backends, cube
        from shapematters.backends import Specimen

        cls = backends.load_class(self.spec)
        tasks, rows = [], []
        for material, seed in zip(materials, seeds, strict=True):
            row = {"seed": seed}
            for test in LAB_TESTS:
                packing = self.specimen_path(test, seed)
                specimen = Specimen.load(packing)
                key = cls(material=material, seed=seed).run_key(specimen, "static",
                                                                **(options or {}))
                out = self.dir / "runs" / f"{test}-{key[:24]}.nc"
                row[test] = out
                if not out.exists() and not out.with_name(out.stem + ".failed.json").exists():
                    tasks.append(RunTask(specimen.name, "static", cls.name, self.spec,
                                         str(packing), str(out), key, material, seed,
                                         dict(options or {}),
                                         cost=float(specimen.n_particles),
                                         record_failures=True))
            rows.append(row)
        if tasks:
            (self.dir / "runs").mkdir(parents=True, exist_ok=True)
            execute(tasks, scheduler=scheduler, n_workers=n_workers, progress=progress,
                    desc=desc)
        table = []
        for row in rows:
            values = {"seed": row["seed"]}
            for test in LAB_TESTS:
                path = row[test]
                if path.exists():
                    result = cube.read_run(path)
                    values.update(lab_outputs(test, result, self.config.geometry))
                    values[f"{test}_cpu_time_s"] = float(
                        result.provenance.get("cpu_time_s", np.nan))
                    values[f"{test}_gate"] = result.quality.get("gate", "")
                else:
                    self.notes.append(f"run failed: {path.stem} "
                                      f"({path.with_name(path.stem + '.failed.json')})")
            table.append(values)
        frame = pd.DataFrame(table)
        for column in ("ucs_MPa", "youngs_modulus_GPa", "bts_MPa"):
            if column not in frame:
                frame[column] = np.nan
        return frame

    def run_design(self, x: np.ndarray, round_: int, first_index: int, **kw) -> pd.DataFrame:
        youngs = self.base.bond_youngs_modulus_Pa
        materials = [material_at(self.base, xi, youngs) for xi in x]
        seeds = [(first_index + k) % self.config.packings for k in range(len(x))]
        frame = self.evaluate(materials, seeds, desc=f"design round {round_}", **kw)
        for k, (name, _, _) in enumerate(PARAMETERS):
            frame.insert(k, name, x[:, k])
        frame.insert(0, "round", round_)
        for k, name in enumerate(RESPONSES):
            frame[name] = [responses(r, youngs)[k] if _finite(r) else np.nan
                           for r in frame.to_dict("records")]
        return frame

    def fit(self, design: pd.DataFrame) -> tuple[Surrogate, dict]:
        surrogate = fit_surrogate(design, self.config.design_seed)
        found = invert(surrogate, target_responses(self.targets),
                       response_weights(self.targets), seed=self.config.design_seed)
        return surrogate, found

    def run(self, scheduler: str = "local", n_workers: int | None = None,
            progress: bool | None = None) -> dict:
        """Design, fit, refine, validate and write the material (resumable)."""
        cfg = self.config
        self._check_directory()
        kw = {"scheduler": scheduler, "n_workers": n_workers, "progress": progress}
        lower, upper = box()
        x0 = latin_hypercube(lower, upper, cfg.design_points, cfg.design_seed)
        design = self.run_design(x0, 0, 0, **kw)
        surrogate, found = self.fit(design)
        for round_ in range(1, cfg.refine_rounds + 1):
            x = refinement_points(found["x"], lower, upper, cfg.refine_points,
                                  width=0.3 / round_, seed=cfg.design_seed + round_)
            design = pd.concat([design, self.run_design(x, round_, len(design), **kw)],
                               ignore_index=True)
            surrogate, found = self.fit(design)
        validation = material = None
        for attempt in range(cfg.validation_rounds):
            if validation is not None:  # not met: the validation runs join the design
                design = pd.concat([design, self._as_design(validation, found["x"], material,
                                                            cfg.refine_rounds + attempt)],
                                   ignore_index=True)
                surrogate, found = self.fit(design)
            material = self.calibrated_material(found)
            seeds = [VALIDATION_SEED0 + 100 * attempt + k for k in range(cfg.validation_seeds)]
            validation = self.evaluate([material] * len(seeds), seeds,
                                       desc=f"validation {attempt + 1}", **kw)
            validation.insert(0, "attempt", attempt + 1)
            summary = self.summary(surrogate, found, design, validation, material)
            if summary["targets_met"]:
                break
        self._write_csv("design.csv", design)
        self._write_csv("validation.csv", validation)
        self.write_material(material, summary)
        from shapematters.pipelines.calibration_figure import calibration_figure

        calibration_figure(design, validation, self.targets, summary,
                           self.dir / "calibration.png")
        return summary

    def _as_design(self, validation: pd.DataFrame, x, material, round_: int) -> pd.DataFrame:
        """Validation runs as design points (the similarity law maps them to the design's E)."""
        frame = validation.drop(columns=["attempt"]).copy()
        for k, (name, _, _) in enumerate(PARAMETERS):
            frame.insert(k, name, float(x[k]))
        frame.insert(0, "round", round_)
        for k, name in enumerate(RESPONSES):
            frame[name] = [responses(r, material.bond_youngs_modulus_Pa)[k] if _finite(r)
                           else np.nan for r in frame.to_dict("records")]
        return frame

    # ------------------------------------------------------------------ results
    def calibrated_material(self, found: dict):
        e_bond = self.targets.values["youngs_modulus_GPa"] * 1e9 / math.exp(found["predicted"][2])
        return material_at(self.base, found["x"], e_bond, name=self.targets.name,
                           description=f"Calibrated on {self.targets.name} targets "
                           f"({self.targets.source}) by shapematters calibrate")

    def summary(self, surrogate, found, design, validation, material) -> dict:
        from shapematters import __version__

        achieved = {}
        for key in ("ucs_MPa", "bts_MPa", "youngs_modulus_GPa"):
            values = validation[key].to_numpy(dtype=float)
            target = self.targets.values[key]
            mean = float(np.nanmean(values))
            achieved[key] = {"mean": mean, "std": float(np.nanstd(values, ddof=1))
                             if np.isfinite(values).sum() > 1 else float("nan"),
                             "runs": int(np.isfinite(values).sum()),
                             "relative_error": (mean - target) / target}
        met = all(abs(a["relative_error"]) <= self.targets.tolerance
                  for a in achieved.values())
        loo = surrogate.loo_errors()
        cpu = float(np.nansum(pd.concat([design, validation])
                              .filter(like="_cpu_time_s").to_numpy(dtype=float)))
        return {
            "package_version": __version__, "targets": self.targets.as_dict(),
            "achieved": achieved, "targets_met": met,
            "design_points": int(len(design)),
            "design_points_used": int(design[list(RESPONSES)].notna().all(axis=1).sum()),
            "mean_radius_mm": self.config.mean_radius_mm,
            "parameters": _named([p[0] for p in PARAMETERS], found["x"]),
            "surrogate_loo_rms": _named(RESPONSES, loo),
            "surrogate_noise_std": _named(RESPONSES, surrogate.noise_std()),
            "predicted": _named(RESPONSES, found["predicted"]),
            "predicted_std": _named(RESPONSES, found["predicted_std"]),
            "achievable_ucs_over_bts_max": float(np.nanmax(design["ucs_MPa"]
                                                           / design["bts_MPa"])),
            "cpu_time_s": cpu, "notes": list(self.notes),
        }

    def _write_csv(self, name: str, frame: pd.DataFrame) -> None:
        write_text_atomic(self.dir / name, frame.to_csv(index=False, float_format="%.6g"))

    def write_material(self, material, summary: dict) -> Path:
        from shapematters.backends.material import material_toml

        path = self.dir / f"{material.name}.toml"
        write_text_atomic(path, material_toml(material, summary, comment=(
            f"Written by shapematters calibrate {summary['package_version']} from "
            f"{self.targets.path}.\nThe [{material.name}.calibration] record: targets, "
            "validation values (mean, std over fresh packing seeds), surrogate errors.")))
        return path


def _named(names, values) -> dict:
    return {name: float(value) for name, value in zip(names, values, strict=True)}


def _finite(row: dict) -> bool:
    return all(np.isfinite(row.get(k, np.nan)) and row.get(k, np.nan) > 0
               for k in ("ucs_MPa", "bts_MPa", "youngs_modulus_GPa"))
