"""The speed-accuracy study: convergence, packing-seed spread, shortcuts and stability.

A study runs the static and impact scenes on a *study set* (the reference disk and
library rocks spanning the SA/V range) over *sweeps*, each a Cartesian grid of
resolutions (particles across h0), packing seeds, scene fields and engine options.
Every point is one run, executed like a campaign's
(:func:`~shapematters.pipelines.execution.execute`: Dask, longest first, one run file
per run, written atomically), so a study resumes where it stopped and loses nothing.
A study directory holds::

    study.json                 the configuration
    packings/<specimen>-a<particles_across>-s<seed>.npz
    runs/<run key>.nc          one run file per point (or <run key>.failed.json)
    study.csv                  one row per point: both F_f readings, K_a, quality, cost

The run file is named by its run key (:mod:`shapematters.runkey`): a point whose
values did not change is never rerun, and two sweeps that meet at the same point
share its run.  A run that fails (a blow-up above the stability limit, an engine
refusing its inputs) is recorded as a failure of that point, not an error of the
study: the stability map needs it.

The analysis of the table (references, errors, the Pareto front, the stability
outcome classes, the defaults chosen by rules) is :mod:`shapematters.analysis.convergence`.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from shapematters.data import DEFAULT_MATERIAL
from shapematters.errors import InputError
from shapematters.io import write_text_atomic
from shapematters.pipelines.execution import RunTask, dask_client, execute

#: Scene fields a sweep may vary, per mode (a grid key not listed is refused).
STATIC_FIELDS = ("platen_speed_m_s", "density_scaling", "dt_safety", "local_damping",
                 "platen_friction", "stop_fraction", "max_steps")
DYNAMIC_FIELDS = ("drop_height_m", "ball_diameter_m", "rod_model", "rod_diameter_m",
                  "dt_safety", "max_duration_s", "max_steps")
#: Engine options a sweep may vary (NumbaBackend keyword arguments).
ENGINE_FIELDS = ("ball_contact", "check_time_step")


@dataclasses.dataclass(frozen=True)
class Sweep:
    """One grid of the study: every combination of its axes is one point per specimen.

    ``scene`` and ``engine`` map a field to the values it takes (tuples); an axis with
    one value fixes that field for the sweep.  ``specimens`` restricts the sweep to part
    of the study set (None: all of it).
    """

    name: str
    modes: tuple[str, ...]
    resolutions: tuple[float, ...]
    seeds: tuple[int, ...] = (0,)
    scene: tuple[tuple[str, tuple], ...] = ()
    engine: tuple[tuple[str, tuple], ...] = ()
    specimens: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        bad = [m for m in self.modes if m not in ("static", "dynamic")]
        if bad:
            raise InputError(f"sweep {self.name!r}: unknown mode(s) {', '.join(bad)}")
        allowed = set(STATIC_FIELDS if self.modes == ("static",) else
                      DYNAMIC_FIELDS if self.modes == ("dynamic",) else
                      set(STATIC_FIELDS) & set(DYNAMIC_FIELDS))
        unknown = sorted({k for k, _ in self.scene} - allowed)
        if unknown:
            raise InputError(f"sweep {self.name!r}: scene field(s) {', '.join(unknown)} cannot "
                             f"be swept in modes {', '.join(self.modes)}; allowed: "
                             f"{', '.join(sorted(allowed))}")
        unknown = sorted({k for k, _ in self.engine} - set(ENGINE_FIELDS))
        if unknown:
            raise InputError(f"sweep {self.name!r}: engine option(s) {', '.join(unknown)} "
                             f"cannot be swept; allowed: {', '.join(ENGINE_FIELDS)}")
        if not self.resolutions or min(self.resolutions) <= 0:
            raise InputError(f"sweep {self.name!r}: resolutions must be > 0")

    def combinations(self) -> list[tuple[dict, dict]]:
        """Every (scene overrides, engine options) of the grid."""
        def grid(axes):
            names = [k for k, _ in axes]
            return [dict(zip(names, values, strict=True))
                    for values in itertools.product(*(v for _, v in axes))]
        return [(s, e) for s in grid(self.scene) for e in grid(self.engine)]


@dataclasses.dataclass(frozen=True)
class StudyPoint:
    """One run of the study."""

    sweep: str
    specimen: str
    mode: str
    particles_across: float
    seed: int
    scene: tuple[tuple[str, object], ...]
    engine: tuple[tuple[str, object], ...]

    @property
    def packing_name(self) -> str:
        return f"{self.specimen}-a{self.particles_across:g}-s{self.seed}"


@dataclasses.dataclass(frozen=True)
class StudyConfig:
    """A study: its library, study set, material and sweeps."""

    specimen_dir: str
    specimens: tuple[str, ...]
    sweeps: tuple[Sweep, ...]
    material: str = DEFAULT_MATERIAL
    material_search: tuple[str, ...] = ()

    def points(self) -> list[StudyPoint]:
        out = []
        for sweep in self.sweeps:
            names = sweep.specimens or self.specimens
            unknown = [n for n in names if n not in self.specimens]
            if unknown:
                raise InputError(f"sweep {sweep.name!r} names specimen(s) {', '.join(unknown)} "
                                 "outside the study set")
            for name, mode, res, seed, (scene, engine) in itertools.product(
                    names, sweep.modes, sweep.resolutions, sweep.seeds, sweep.combinations()):
                out.append(StudyPoint(sweep.name, name, mode, float(res), int(seed),
                                      tuple(sorted(scene.items())),
                                      tuple(sorted(engine.items()))))
        return out

    def as_dict(self) -> dict:
        return json.loads(json.dumps(dataclasses.asdict(self)))


@dataclasses.dataclass(frozen=True)
class PackTask:
    stl: str
    name: str
    particles_across: float
    seed: int
    out_path: str


def pack_task(task: PackTask) -> str:
    """Pack one (specimen, resolution, seed) and save it (on a worker or in-process)."""
    from shapematters.backends import Specimen
    from shapematters.io import sha256_file

    start = time.process_time()
    specimen = Specimen.from_mesh(task.stl, particles_across=task.particles_across,
                                  seed=task.seed, name=task.name, rest=False)
    specimen.packing_info["source_sha256"] = sha256_file(task.stl)
    specimen.packing_info["cpu_time_s"] = time.process_time() - start
    specimen.save(task.out_path)
    return task.out_path


class Study:
    """A resumable speed-accuracy study in ``directory`` (see the module docstring)."""

    def __init__(self, directory: str | os.PathLike, config: StudyConfig) -> None:
        from shapematters.backends.material import load_material

        self.directory = Path(directory)
        self.config = config
        self.material = load_material(config.material, search=config.material_search)

    # ------------------------------------------------------------------ layout
    def packing_path(self, point: StudyPoint) -> Path:
        return self.directory / "packings" / f"{point.packing_name}.npz"

    def run_path(self, key: str) -> Path:
        return self.directory / "runs" / f"{key[:24]}.nc"

    @property
    def table_path(self) -> Path:
        return self.directory / "study.csv"

    # ------------------------------------------------------------------ stages
    def _library(self) -> dict:
        from shapematters.descriptors.library import list_specimens

        return list_specimens(self.config.specimen_dir, self.config.specimens)

    def pack(self, scheduler: str = "local", n_workers: int | None = None,
             progress: bool | None = None) -> None:
        """Pack every (specimen, resolution, seed) the points need, once each."""
        from shapematters.progress import progress as bar

        library = self._library()
        wanted = {}
        for point in self.config.points():
            path = self.packing_path(point)
            if not path.exists():
                wanted[str(path)] = PackTask(str(library[point.specimen].path), point.specimen,
                                             point.particles_across, point.seed, str(path))
        tasks = sorted(wanted.values(), key=lambda t: -t.particles_across)
        if not tasks:
            return
        if scheduler == "serial":
            for task in bar(tasks, desc="packing", total=len(tasks), enabled=progress):
                pack_task(task)
            return
        client, cluster = dask_client(scheduler, n_workers, None)
        try:
            from dask.distributed import as_completed

            futures = [client.submit(pack_task, t, pure=False) for t in tasks]
            for future in bar(as_completed(futures), desc="packing", total=len(futures),
                              enabled=progress):
                future.result()
        finally:
            client.close()
            cluster.close()

    def _point_runs(self, packed_only: bool = False):
        """(point, packed specimen, key) of every point (``packed_only``: of the points whose
        packing exists; otherwise every packing must exist)."""
        from shapematters import backends
        from shapematters.backends import Specimen

        specimens: dict[str, Specimen] = {}
        out = []
        for point in self.config.points():
            path = self.packing_path(point)
            if packed_only and not path.exists():
                continue
            if point.packing_name not in specimens:
                specimens[point.packing_name] = Specimen.load(path)
            specimen = specimens[point.packing_name]
            engine = backends.get("numba", material=self.material, seed=point.seed,
                                  **dict(point.engine))
            key = engine.run_key(specimen, point.mode, **dict(point.scene))
            out.append((point, specimen, key))
        return out

    def tasks(self) -> list[RunTask]:
        """The points that have neither a run file nor a failure record."""
        from shapematters.backends import spec

        todo, seen = [], set()
        for point, specimen, key in self._point_runs():
            path = self.run_path(key)
            if key in seen or path.exists() or failure_path(path).exists():
                continue
            seen.add(key)
            scale = dict(point.scene)
            cost = (specimen.n_particles ** (4.0 / 3.0)
                    / scale.get("platen_speed_m_s", 0.1)
                    / scale.get("density_scaling", 1.0) ** 0.5
                    / scale.get("dt_safety", 0.2)) if point.mode == "static" else \
                specimen.n_particles ** (4.0 / 3.0) * 2.0
            todo.append(RunTask(point.specimen, point.mode, "numba", spec("numba"),
                                str(self.packing_path(point)), str(path), key, self.material,
                                point.seed, dict(point.scene), cost,
                                tags=(("study_engine_options", json.dumps(dict(point.engine))),),
                                engine_options=dict(point.engine), record_failures=True))
        return todo

    def run(self, scheduler: str = "local", n_workers: int | None = None,
            progress: bool | None = None,
            on_done: Callable[[str], None] | None = None) -> list[str]:
        """Pack, run every missing point, then write ``study.csv``; returns the runs written.

        The output folder, the library and the sweeps are checked before anything is
        written, so a refused study leaves nothing behind."""
        from shapematters.io import check_output_folder

        check_output_folder(self.directory)
        self._library()
        self.config.points()
        self.directory.mkdir(parents=True, exist_ok=True)
        self._check_config()
        self.pack(scheduler, n_workers, progress)
        written = execute(self.tasks(), scheduler=scheduler, n_workers=n_workers,
                          progress=progress, on_done=on_done, desc="study runs")
        self.write_table()
        return written

    def _check_config(self) -> None:
        path = self.directory / "study.json"
        mine = self.config.as_dict()
        mine["material_values"] = _material_values(self.material)
        mine.pop("material_search")
        if path.exists():
            theirs = json.loads(path.read_text())
            if theirs.get("material_values") != mine["material_values"] or \
                    theirs.get("specimen_dir") != mine["specimen_dir"]:
                raise InputError(f"{self.directory} holds a study of another material or "
                                 "library; use a new --out directory")
        # sweeps may grow between reruns: the run keys keep every finished point valid
        write_text_atomic(path, json.dumps(mine, indent=2, sort_keys=True) + "\n")

    # ------------------------------------------------------------------ the table
    def table(self):
        """One row per point with a run file or a failure record (see :func:`point_row`)."""
        import pandas as pd

        rows = []
        for point, specimen, key in self._point_runs(packed_only=True):
            path = self.run_path(key)
            if path.exists() or failure_path(path).exists():
                rows.append(point_row(point, specimen, path))
        return pd.DataFrame(rows)

    def write_table(self) -> Path:
        table = self.table()
        write_text_atomic(self.table_path, table.to_csv(index=False))
        return self.table_path


def failure_path(run_path: Path) -> Path:
    return run_path.with_name(run_path.stem + ".failed.json")


def _material_values(material) -> dict:
    from shapematters.runkey import material_values

    return material_values(material)


def point_row(point: StudyPoint, specimen, run_path: Path) -> dict:
    """The study table's row of one point: both F_f readings, K_a, quality, cost, outcome."""
    from shapematters import cube
    from shapematters.backends.reduction import failure_min_broken, paper_outputs

    row = {"sweep": point.sweep, "specimen": point.specimen, "mode": point.mode,
           "particles_across": point.particles_across, "seed": point.seed,
           **{f"scene_{k}": v for k, v in point.scene},
           **{f"engine_{k}": v for k, v in point.engine},
           "n_particles": specimen.n_particles, "n_bonds": specimen.n_bonds,
           "packing_cpu_s": specimen.packing_info.get("cpu_time_s", float("nan")),
           "run_file": run_path.name}
    if not run_path.exists():
        failure = json.loads(failure_path(run_path).read_text())
        row.update(failed=True, error=failure.get("message", ""), gate="unstable"
                   if failure.get("kind") == "StabilityError" else "refused")
        return row
    result = cube.read_run(run_path)
    prov = result.provenance
    h = result.history
    fraction = float(prov.get("scene_stop_min_broken_fraction", 0.005))
    min_broken = failure_min_broken(specimen.n_bonds, fraction)
    peak = paper_outputs(h["strain"].to_numpy(), h["force_kN"].to_numpy(), result.h0_mm,
                         point.mode, h["bonds_broken"].to_numpy(), min_broken,
                         definition="peak")
    quality = current_quality(result, min_broken)
    row.update(failed=False, error="",
               peak_force_kN=result.peak_force_kN, stiffness_kN=result.stiffness_kN,
               strength_MPa=result.strength_MPa, modulus_GPa=result.modulus_GPa,
               largest_force_kN=peak["peak_force_kN"], stiffness_at_largest_kN=peak["stiffness_kN"],
               strength_at_largest_MPa=peak["strength_MPa"],
               modulus_at_largest_GPa=peak["modulus_GPa"],
               bonds_broken=len(result.events), steps=int(prov.get("steps", 0)),
               dt_s=float(prov.get("dt_s", float("nan"))),
               cpu_s=float(prov.get("cpu_time_s", prov.get("wall_time_s", float("nan")))),
               wall_s=float(prov.get("wall_time_s", float("nan"))),
               stop_reason=prov.get("stop_reason", ""),
               gate=quality["gate"], gate_reason=quality["gate_reason"],
               force_imbalance=quality.get("force_imbalance", float("nan")),
               force_imbalance_max=quality.get("force_imbalance_max", float("nan")),
               kinetic_ratio=quality.get("kinetic_ratio", float("nan")),
               energy_balance_max=quality.get("energy_balance_max", float("nan")))
    return row


def current_quality(result, min_broken: int) -> dict:
    """The run quality of a stored Numba run, recomputed from its history with today's
    definition (``reduction.run_quality``), so a study table never mixes definitions."""
    from shapematters.backends.reduction import failure_force, run_quality

    h = result.history
    _, index = failure_force(h["force_kN"].to_numpy(), result.mode,
                             h["bonds_broken"].to_numpy(), min_broken)
    if result.mode == "static":
        return run_quality(h, "static", index)
    prov = result.provenance
    energy = 0.5 * prov["ball_mass_kg"] * prov["impact_velocity_m_s"] ** 2
    rod = None
    if prov.get("scene_rod_model") == "impedance":
        from shapematters.backends.scenes import DynamicScene

        rod = DynamicScene(rod_diameter_m=prov["scene_rod_diameter_m"]).rod_impedance_N_s_m()
    return run_quality(h, "dynamic", index, energy, rod)


# --------------------------------------------------------------------------- presets
#: The scene every study point starts from, pinned (a later change of the package's
#: defaults must not move the study's points): the scenes' defaults when the study was
#: designed, with room for the finest resolutions' step counts.
BASE_STATIC = (("platen_speed_m_s", 0.1), ("density_scaling", 1.0), ("dt_safety", 0.2),
               ("local_damping", 0.7), ("platen_friction", 0.3), ("max_steps", 50_000_000))
BASE_DYNAMIC = (("drop_height_m", 0.5), ("ball_diameter_m", 0.0508), ("rod_model", "impedance"),
                ("dt_safety", 0.2), ("max_steps", 50_000_000))
#: Resolutions of the convergence sweep (particles across h0) and of the seed sweep.
RESOLUTIONS = (6.0, 8.0, 12.0, 16.0, 24.0)
SEED_RESOLUTIONS = (8.0, 12.0, 16.0)
SEEDS = (0, 1, 2, 3, 4)


def _with_base(sweep: Sweep) -> Sweep:
    """The sweep with the pinned base scene under its own axes."""
    base = dict(BASE_STATIC if sweep.modes == ("static",) else
                BASE_DYNAMIC if sweep.modes == ("dynamic",) else ())
    own = dict(sweep.scene)
    axes = {**{k: (v,) for k, v in base.items()}, **own}
    return dataclasses.replace(sweep, scene=tuple(sorted(axes.items())))


def paper_study(specimens: Sequence[str], fine: Sequence[str] = ()) -> tuple[Sweep, ...]:
    """The study of issue 17 on a study set (``fine``: specimens also run at 32 across, and
    with five seeds at 24)."""
    static = [
        Sweep("resolution", ("static",), RESOLUTIONS),
        Sweep("seeds", ("static",), SEED_RESOLUTIONS, SEEDS),
        Sweep("platen_speed_x_density", ("static",), (12.0,), (0, 1, 2),
              scene=(("platen_speed_m_s", (0.025, 0.05, 0.1, 0.2, 0.4)),
                     ("density_scaling", (1.0, 10.0, 100.0, 1000.0)))),
        Sweep("dt_x_damping", ("static",), (12.0,), (0,),
              scene=(("dt_safety", (0.1, 0.2, 0.4, 0.7, 1.0, 1.3, 1.6, 2.0)),
                     ("local_damping", (0.3, 0.5, 0.7, 0.9))),
              engine=(("check_time_step", (False,)),)),
        Sweep("dt_seeds", ("static",), (12.0,), SEEDS, scene=(("dt_safety", (0.2, 0.5)),)),
    ]
    dynamic = [
        Sweep("resolution", ("dynamic",), RESOLUTIONS),
        Sweep("seeds", ("dynamic",), SEED_RESOLUTIONS, SEEDS),
        Sweep("impact_scene", ("dynamic",), (12.0,), (0,),
              scene=(("rod_model", ("rigid", "impedance")),
                     ("drop_height_m", (0.125, 0.25, 0.5, 1.0, 2.0))),
              engine=(("ball_contact", ("linear", "hertz")),)),
        Sweep("ball_size", ("dynamic",), (12.0,), (0,),
              scene=(("ball_diameter_m", (0.0254, 0.0508, 0.0762)),)),
        Sweep("impact_dt", ("dynamic",), (12.0,), (0,),
              scene=(("dt_safety", (0.1, 0.2, 0.4, 0.7, 1.0, 1.3, 1.6, 2.0)),),
              engine=(("check_time_step", (False,)),)),
        Sweep("dt_seeds", ("dynamic",), (12.0,), SEEDS, scene=(("dt_safety", (0.2, 0.4)),)),
    ]
    sweeps = static + dynamic
    if fine:
        sweeps += [Sweep("resolution", ("static",), (32.0,), specimens=tuple(fine)),
                   Sweep("resolution", ("dynamic",), (32.0,), specimens=tuple(fine)),
                   Sweep("seeds", ("static",), (24.0,), SEEDS, specimens=tuple(fine)),
                   Sweep("seeds", ("dynamic",), (24.0,), SEEDS, specimens=tuple(fine))]
    return tuple(_with_base(s) for s in sweeps)


def tiny_study() -> tuple[Sweep, ...]:
    """A study small enough for the test suite: two coarse resolutions, two seeds, one
    shortcut and one step far above the stability bound (platens at 0.5 m/s)."""
    fast = (("platen_speed_m_s", (0.5,)),)
    return tuple(_with_base(s) for s in (
        Sweep("resolution", ("static",), (5.0, 6.0), (0, 1), scene=fast),
        Sweep("resolution", ("dynamic",), (5.0, 6.0), (0, 1),
              scene=(("max_duration_s", (1.0e-4,)),)),
        Sweep("density_scaling", ("static",), (5.0,), (0,),
              scene=(*fast, ("density_scaling", (1.0, 100.0)))),
        Sweep("dt_x_damping", ("static",), (5.0,), (0,),
              scene=(*fast, ("dt_safety", (0.2, 6.0))),
              engine=(("check_time_step", (False,)),))))


PRESETS = {"paper": paper_study, "tiny": lambda specimens, fine=(): tiny_study()}
#: The rocks the issue names for every study set.
NAMED_ROCKS = ("rock_004", "rock_011")


def default_study_set(specimen_dir: str | os.PathLike,
                      descriptors_csv: str | os.PathLike | None) -> tuple[str, ...]:
    """The reference disk, rock_004, rock_011 and the rocks of lowest, median and highest SA/V.

    The SA/V extremes come from the library's descriptor table; without one, the disk and
    the two named rocks only.
    """
    import pandas as pd

    from shapematters.descriptors.library import list_specimens, reference_specimen

    library = list_specimens(specimen_dir)
    chosen = [reference_specimen(library) or "rock_019"]
    chosen += [r for r in NAMED_ROCKS if r in library]
    if descriptors_csv is not None and Path(descriptors_csv).exists():
        sav = pd.read_csv(descriptors_csv, index_col=0)["sa_v"]
        rocks = sav[[n for n in sav.index if n in library and n != chosen[0]]].sort_values()
        for name in (rocks.index[0], rocks.index[len(rocks) // 2], rocks.index[-1]):
            if name not in chosen:
                chosen.append(str(name))
    return tuple(chosen)


# ------------------------------------------------------------------ the results
#: The stability map's grids (sweep or sweeps, x field, y field[, mode]): dt x damping,
#: platen speed x density scaling, and resolution x specimen over the base runs per mode.
STABILITY_MAPS = (("dt_x_damping", "scene_dt_safety", "scene_local_damping"),
                  ("platen_speed_x_density", "scene_platen_speed_m_s", "scene_density_scaling"),
                  (("resolution", "seeds"), "particles_across", "specimen", "static"),
                  (("resolution", "seeds"), "particles_across", "specimen", "dynamic"))


def default_configuration() -> dict:
    """The default numerical configuration as the study table's fields: the campaign's
    resolution and the static scene's shortcuts (the chart marks it)."""
    from shapematters.backends.scenes import StaticScene
    from shapematters.pipelines.campaign import CampaignConfig

    scene = StaticScene()
    return {"particles_across": CampaignConfig.__dataclass_fields__["particles_across"].default,
            "scene_dt_safety": scene.dt_safety, "scene_density_scaling": scene.density_scaling,
            "scene_platen_speed_m_s": scene.platen_speed_m_s,
            "scene_local_damping": scene.local_damping}


def _finite(value):
    """JSON-safe copy of ``value``: NaN and infinities become None, numpy scalars floats."""
    import math

    if isinstance(value, dict):
        return {str(k): _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_results(table, directory: str | os.PathLike, today: dict,
                  chosen: dict | None = None, between_sd: dict | None = None) -> list[Path]:
    """Write what the study decides into ``directory``, every file atomically.

    * ``speed_accuracy.png`` / ``.csv``: the chart (error against CPU s per run, Pareto
      front, ``today``'s and the ``chosen`` defaults marked) and its points;
    * ``stability_map.png`` / ``.csv``: the outcome of every cell of :data:`STABILITY_MAPS`;
    * ``resolution_errors.csv``: seed-mean errors, seed CV and cost per resolution, both
      F_f readings;
    * ``study_defaults.json``: every default with the rule that chose it.

    The same table gives the same files (PNG metadata carries no date).
    """
    import pandas as pd

    from shapematters.analysis import convergence as C
    from shapematters.analysis import convergence_figures as F
    from shapematters.io import atomic_path

    out = Path(directory)
    summary = C.summarise(table, between_sd)
    refs = summary["references"]
    written = []

    def save(fig, name):
        import matplotlib.pyplot as plt

        with atomic_path(out / name) as tmp:
            fig.savefig(tmp, dpi=130, format="png", metadata={"Software": None})
        plt.close(fig)
        written.append(out / name)

    def csv(frame, name):
        write_text_atomic(out / name, frame.to_csv(index=False, float_format="%.6g"))
        written.append(out / name)

    save(F.speed_accuracy_figure(table, refs, today, chosen), "speed_accuracy.png")
    points = [F.configurations(table, refs, column, mode).assign(output=label, mode=mode)
              for mode in ("static", "dynamic") for label, column, _ in F.PANELS]
    csv(pd.concat([p for p in points if len(p)], ignore_index=True), "speed_accuracy.csv")
    save(F.stability_map_figure(table, refs, STABILITY_MAPS), "stability_map.png")
    csv(F.stability_cells(table, refs, STABILITY_MAPS), "stability_map.csv")
    csv(pd.concat([summary[f"resolution_errors_{r}"].assign(reading=r) for r in C.READINGS],
                  ignore_index=True), "resolution_errors.csv")
    write_text_atomic(out / "study_defaults.json",
                      json.dumps(_finite(summary["defaults"]), indent=1, sort_keys=True) + "\n")
    written.append(out / "study_defaults.json")
    return written
