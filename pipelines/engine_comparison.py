"""Engine comparison (the ``crossval`` command): one packing, several engines, the differences.

>>> from shapematters.pipelines import engine_comparison as ec
>>> results = ec.run(specimens, backends=("numba", "esys", "yade"), modes=("static",))
>>> table = ec.difference_table(results)          # one row per (specimen, mode, backend)
>>> ec.write_outputs(results, "crossval/")         # .nc + .csv + .png

Every engine breaks the *same* :class:`~shapematters.backends.Specimen`
(the packing is built once and its sha256 is checked in every result), with
the same scene and material, so the differences are those of the engines.

Measures of difference (``difference_table``), each against a reference
backend (the first one given, ``numba`` by default):

* ``peak_force_rel_diff`` = F_f / F_f,ref - 1 and ``stiffness_rel_diff`` =
  K_a / K_a,ref - 1;
* ``curve_l2_rel`` = sqrt(mean_eps (F(eps) - F_ref(eps))^2) / F_f,ref on 200
  strains evenly spread over [0, min(eps_max, eps_max,ref)], the force-strain
  curves being linearly interpolated: 0 for identical curves, ~0.1 for curves
  10 % of the peak apart on average.

Agreement targets (issue 4) that :func:`check_targets` reports: Numba vs
ESyS within 3 % on K_a and 10 % on F_f (same law), Numba vs YADE within 10 %
on K_a; YADE's peak force is compared, not required to agree (its moments
never break bonds, see :data:`~shapematters.backends.mapping.YADE_DIFFERENCES`).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from shapematters.errors import EngineNotInstalled, InputError

#: (reference, other, output) -> maximum |relative difference| required by issue 4.
TARGETS = {("numba", "esys", "stiffness_kN"): 0.03,
           ("numba", "esys", "peak_force_kN"): 0.10,
           ("numba", "yade", "stiffness_kN"): 0.10}


# --------------------------------------------------------------------------- specimens
def load_specimens(names: Sequence[str], specimen_dir: str | os.PathLike,
                   particles_across: float = 12.0, seed: int = 0,
                   rest: bool = False) -> list:
    """Build (or load) each named specimen once.

    ``specimen_dir/NAME.npz`` (a saved :class:`Specimen`, packing included) is
    used as it is; otherwise the specimen's mesh, as
    :func:`~shapematters.descriptors.library.list_specimens` finds it, is packed with
    ``particles_across`` and ``seed`` (``rest=False``: library meshes are already in
    their resting pose).
    """
    from shapematters.backends import Specimen
    from shapematters.descriptors.library import SPECIMEN_SUFFIXES, list_specimens

    folder = Path(specimen_dir)
    if not folder.is_dir():
        raise InputError(f"specimen directory {folder} does not exist; build the library with "
                         "`shapematters specimens` or pass --specimen-dir")
    saved = {name: folder / f"{name}.npz" for name in names if (folder / f"{name}.npz").exists()}
    try:
        meshes = list_specimens(folder) if len(saved) < len(names) else {}
    except InputError:  # a folder of saved packings only
        meshes = {}
    for name in names:
        if name not in saved and name not in meshes:
            raise InputError(f"no specimen {name!r} in {folder} (looked for {name}.npz and "
                             f"a mesh {name}{{{','.join(SPECIMEN_SUFFIXES)}}})")
    specimens = []
    for name in names:
        if name in saved:
            specimens.append(Specimen.load(saved[name]))
        else:
            specimens.append(Specimen.from_mesh(meshes[name].path,
                                                particles_across=particles_across, seed=seed,
                                                name=name, rest=rest))
    return specimens


# --------------------------------------------------------------------------- running
def check_available(backend_names: Sequence[str]) -> None:
    """Refuse, in one line, a backend that is unknown or not installed here."""
    from shapematters import backends

    for name in backend_names:
        if name not in backends.REGISTRY:
            raise InputError(f"unknown backend {name!r}; known backends: "
                             f"{', '.join(backends.REGISTRY)}")
    status = backends.available()
    for name in backend_names:
        ok, reason = status[name]
        if not ok:
            raise EngineNotInstalled(f"backend {name!r} is not usable: {reason}")


def check_max_steps_factor(factor: float | None) -> None:
    """Refuse a step cap that would stop the other engines before the reference's end."""
    if factor is not None and not factor >= 1:
        raise InputError(f"--max-steps-factor must be 0 (no cap) or >= 1, got {factor}")


def run(specimens: Iterable, backends: Sequence[str] = ("numba", "esys", "yade"),
        modes: Sequence[str] = ("static", "dynamic"), backend_options: dict | None = None,
        scene_options: dict | None = None, show_progress: bool | None = None,
        run_dir: str | os.PathLike | None = None, same_time_step: bool = True,
        max_steps_factor: float | None = 3.0) -> list:
    """Run every backend on every specimen and mode; the same packing for all engines.

    ``backend_options`` maps a backend name to keyword arguments of its
    constructor; ``scene_options`` maps a mode to scene overrides (e.g.
    ``{"static": {"platen_speed_m_s": 0.1}}``).  With ``same_time_step`` (the
    default) every engine steps with the time step of the reference run (the
    first backend's) of the same specimen and mode, so the time step is not one
    of the differences; each engine still checks it against its own critical
    time step, and one that refuses it runs with its own (``provenance
    ["time_step"]`` says which).  With ``max_steps_factor`` (default 3), the
    other engines of a static comparison stop at that many times the reference
    run's steps (at most the scene's ``max_steps``): an engine whose bonds hold
    where the reference's broke (YADE's moments never break a bond) would
    otherwise load on to the 15 % strain limit, hours of stepping that compare
    nothing; such a run ends with ``stop_reason`` "max_steps" and its F_f is
    a lower bound.  ``None`` leaves every engine to the scene's own limits.
    With ``run_dir``, each result is stored there as a run file
    ``SPECIMEN-MODE-BACKEND-KEY.nc`` (KEY from the backend's ``run_key``,
    :mod:`shapematters.runkey`) as soon as it is done, and a stored run with the same
    key is read instead of rerun: an interrupted comparison resumes, and engines or
    specimens can be added one invocation at a time.
    """
    from shapematters import backends as registry
    from shapematters.progress import progress

    check_max_steps_factor(max_steps_factor)
    specimens = list(specimens)
    backends = list(backends)
    _check_modes(modes)
    check_available(backends)
    engines = {name: registry.get(name, **(backend_options or {}).get(name, {}))
               for name in backends}
    jobs = [(s, m, b) for s in specimens for m in modes for b in backends]
    results = []
    folder = Path(run_dir) if run_dir is not None else None
    reference = backends[0]
    done = {}
    for specimen, mode, name in progress(jobs, desc="crossval", total=len(jobs),
                                         enabled=show_progress):
        ref = done.get((specimen.name, mode, reference))
        overrides, time_step = _scene_overrides(
            mode, name, reference, ref, engines, scene_options, same_time_step, max_steps_factor
        )
        result = _run_or_read(engines[name], name, specimen, mode, overrides, time_step,
                              reference, folder)
        results.append(result)
        done[(specimen.name, mode, name)] = result
    return results


def _check_modes(modes: Sequence[str]) -> None:
    """Refuse a mode other than static and dynamic."""
    for mode in modes:
        if mode not in ("static", "dynamic"):
            raise InputError(f"unknown mode {mode!r}; use static and/or dynamic")


def _scene_overrides(mode: str, name: str, reference: str, ref, engines: dict,
                    scene_options: dict | None, same_time_step: bool,
                    max_steps_factor: float | None) -> tuple[dict, str]:
    """The scene overrides of backend ``name``'s run, and how its time step was chosen.

    ``ref`` is the reference backend's result of the same specimen and mode (None until
    it has run).  Like for like: when one engine has frictionless platens only, every
    engine's static platens are frictionless.  The other engines take the reference's
    time step (``same_time_step``) and a step cap of ``max_steps_factor`` times its steps.
    """
    overrides = dict((scene_options or {}).get(mode, {}))
    if mode == "static" and not all(e.capabilities.frictional_platens
                                    for e in engines.values()):
        overrides.setdefault("platen_friction", 0.0)
    time_step = "given" if "dt_s" in overrides else "own"
    if same_time_step and name != reference and "dt_s" not in overrides and ref:
        overrides["dt_s"] = float(ref.provenance["dt_s"])
        time_step = f"reference ({reference})"
    if (mode == "static" and max_steps_factor is not None and name != reference and ref
            and "max_steps" not in overrides):
        from shapematters.backends.scenes import StaticScene

        default = StaticScene().replace(**overrides).max_steps
        cap = int(np.ceil(max_steps_factor * int(ref.provenance["steps"])))
        if cap < default:
            overrides["max_steps"] = cap
    return overrides, time_step


def _run_or_read(engine, name: str, specimen, mode: str, overrides: dict, time_step: str,
                 reference: str, folder: Path | None):
    """The stored run of ``folder`` with the same run key, or a new run stored there."""
    from shapematters.cube import read_run, write_run

    stored = None
    if folder is not None:
        key = engine.run_key(specimen, mode, **overrides)
        stored = folder / f"{specimen.name}-{mode}-{name}-{key[:16]}.nc"
        if stored.exists():
            return read_run(stored)
    result = _run_one(engine, name, specimen, mode, overrides, time_step, reference)
    if stored is not None:
        folder.mkdir(parents=True, exist_ok=True)
        write_run(stored, result, specimen)
    return result


def _run_one(engine, name: str, specimen, mode: str, overrides: dict, time_step: str,
             reference: str):
    """One engine's run; with the engine's own time step if it refuses the reference's.

    The result's provenance records how the time step was chosen and the packing's
    sha256, checked unchanged by the run.
    """
    from shapematters.errors import SetupError

    fingerprint = specimen.fingerprint()
    try:
        result = engine.run(specimen, mode, **overrides)
    except SetupError:  # refused before any work: above this engine's critical dt
        if not time_step.startswith("reference"):
            raise
        overrides.pop("dt_s")
        time_step = f"own ({reference}'s is above this engine's critical time step)"
        result = engine.run(specimen, mode, **overrides)
    result.provenance["time_step"] = time_step
    if specimen.fingerprint() != fingerprint:  # pragma: no cover - a backend bug
        raise RuntimeError(f"backend {name!r} modified specimen {specimen.name!r}")
    result.provenance.setdefault("packing_sha256", fingerprint)
    return result


def collect_runs(run_dirs: Sequence[str | os.PathLike], specimens: Sequence[str] | None = None,
                 modes: Sequence[str] | None = None,
                 backends: Sequence[str] | None = None) -> list:
    """The stored runs of several run directories, as one list of results (nothing is run).

    Engines of one comparison may run in separate invocations (one engine per
    machine, or capped differently); this gathers their run files
    ``SPECIMEN-MODE-BACKEND-KEY.nc``.  ``specimens``, ``modes`` and
    ``backends`` filter (``None``: all).  Two different runs of the same
    (specimen, mode, backend) are refused (which one is meant is ambiguous);
    the same run stored in two directories (equal key) is read once.
    """
    from shapematters.cube import read_run

    chosen: dict[tuple[str, str, str], Path] = {}
    for folder in map(Path, run_dirs):
        if not folder.is_dir():
            raise InputError(f"run directory {folder} does not exist; pass the runs/ folder of "
                             "an earlier `shapematters crossval --out DIR`")
        for path in sorted(folder.glob("*.nc")):
            parts = path.stem.rsplit("-", 3)
            if len(parts) != 4:
                continue  # not a run file of engine_comparison.run
            specimen, mode, backend, _ = parts
            if ((specimens is not None and specimen not in specimens)
                    or (modes is not None and mode not in modes)
                    or (backends is not None and backend not in backends)):
                continue
            seen = chosen.get((specimen, mode, backend))
            if seen is not None and seen.name != path.name:
                raise InputError(f"two different runs of {specimen}/{mode}/{backend}: {seen} and "
                                 f"{path}; collect from directories that hold one of them")
            chosen[(specimen, mode, backend)] = path
    if not chosen:
        raise InputError(f"no run files in {', '.join(map(str, run_dirs))} for the specimens, "
                         "modes and backends asked")
    return [read_run(chosen[key]) for key in sorted(chosen)]


# --------------------------------------------------------------------------- comparing
def curve_distance(strain_a, force_a, strain_b, force_b, n: int = 200) -> float:
    """RMS difference of two force-strain curves on a common strain grid, / peak of ``a``."""
    strain_a, force_a = np.asarray(strain_a, float), np.asarray(force_a, float)
    strain_b, force_b = np.asarray(strain_b, float), np.asarray(force_b, float)
    top = min(np.nanmax(strain_a), np.nanmax(strain_b))
    peak = np.nanmax(force_a)
    if not (np.isfinite(top) and top > 0 and peak > 0):
        return float("nan")
    grid = np.linspace(0.0, top, n)
    fa = np.interp(grid, *_monotone(strain_a, force_a))
    fb = np.interp(grid, *_monotone(strain_b, force_b))
    return float(np.sqrt(np.mean((fa - fb) ** 2)) / peak)


def _monotone(strain, force):
    """Points of a curve with strictly increasing strain (np.interp needs them)."""
    keep = np.isfinite(strain) & np.isfinite(force)
    strain, force = strain[keep], force[keep]
    order = np.argsort(strain, kind="stable")
    strain, force = strain[order], force[order]
    unique = np.concatenate([[True], np.diff(strain) > 0])
    return strain[unique], force[unique]


def stiffness_on_window_of(result, reference) -> float:
    """K_a of ``result`` read on the force window of ``reference`` (kN).

    The slope of ``result``'s rising branch between 0.25 and 0.75 of the
    reference's F_f (``reduction.STIFFNESS_WINDOW``), up to where it first reaches
    that F_f.  Each engine's own K_a uses its own F_f: when the peaks differ (YADE's
    moments never break bonds, so its peak comes later and higher) the two windows
    cover different parts of the curve and compare different things; on the
    reference's window they compare the same force range.
    """
    from shapematters.backends.reduction import stiffness_slope

    f_ref = reference.peak_force_kN
    force = result.history["force_kN"].to_numpy(dtype=float)
    if not (np.isfinite(f_ref) and f_ref > 0 and len(force)):
        return float("nan")
    reached = np.nonzero(force >= f_ref)[0]
    end = int(reached[0]) if len(reached) else int(np.nanargmax(force))
    return stiffness_slope(result.history["strain"].to_numpy(dtype=float), force,
                           peak=(f_ref, end))


def difference_table(results: Sequence, reference: str | None = None):
    """One row per (specimen, mode, backend): outputs and differences to the reference backend."""
    import pandas as pd

    results = list(results)
    if not results:
        raise InputError("no results to compare")
    names = [r.backend for r in results]
    if reference is None:
        reference = "numba" if "numba" in names else names[0]
    elif reference not in names:
        raise InputError(f"the reference backend {reference!r} has no results here (backends: "
                         f"{', '.join(sorted(set(names)))}); put it first in --backends")
    index = {(r.specimen, r.mode, r.backend): r for r in results}
    rows = []
    for (specimen, mode, backend), r in index.items():
        ref = index.get((specimen, mode, reference))
        row = {"specimen": specimen, "mode": mode, "backend": backend, "reference": reference,
               "peak_force_kN": r.peak_force_kN, "stiffness_kN": r.stiffness_kN,
               "strength_MPa": r.strength_MPa, "modulus_GPa": r.modulus_GPa,
               "packing_version": str(r.provenance.get("packing_algorithm_version", "")),
               "n_particles": r.provenance.get("n_particles"),
               "n_bonds": r.provenance.get("n_bonds"),
               "bonds_broken": len(r.events), "steps": r.provenance.get("steps"),
               "dt_s": r.provenance.get("dt_s"), "time_step": r.provenance.get("time_step", ""),
               "stop_reason": r.provenance.get("stop_reason", ""),
               "wall_time_s": r.provenance.get("wall_time_s"),
               "peak_force_rel_diff": np.nan, "stiffness_rel_diff": np.nan,
               "stiffness_on_reference_window_kN": np.nan,
               "stiffness_same_window_rel_diff": np.nan,
               "curve_l2_rel": np.nan, "target": "", "within_target": ""}
        if ref is not None:
            row["peak_force_rel_diff"] = r.peak_force_kN / ref.peak_force_kN - 1.0
            row["stiffness_rel_diff"] = r.stiffness_kN / ref.stiffness_kN - 1.0
            same = stiffness_on_window_of(r, ref)
            row["stiffness_on_reference_window_kN"] = same
            row["stiffness_same_window_rel_diff"] = same / ref.stiffness_kN - 1.0
            row["curve_l2_rel"] = curve_distance(ref.history["strain"], ref.history["force_kN"],
                                                 r.history["strain"], r.history["force_kN"])
            targets = {out: tol for (a, b, out), tol in TARGETS.items()
                       if a == reference and b == backend}
            if targets and mode == "static":
                checks = []
                for out, tol in targets.items():
                    diff = row["peak_force_rel_diff" if out == "peak_force_kN"
                               else "stiffness_rel_diff"]
                    checks.append(bool(abs(diff) <= tol))
                row["target"] = "; ".join(f"{out} within {tol:.0%}"
                                          for out, tol in targets.items())
                row["within_target"] = str(all(checks))
        rows.append(row)
    return pd.DataFrame(rows).sort_values(["specimen", "mode", "backend"]).reset_index(
        drop=True)


def check_targets(table) -> list[str]:
    """Human-readable lines for every target missed in a difference table (empty: all met)."""
    missed = []
    for _, row in table.iterrows():
        if row["within_target"] == "False":
            missed.append(f"{row['specimen']}/{row['mode']}: {row['backend']} vs "
                          f"{row['reference']}: F_f {row['peak_force_rel_diff']:+.1%}, "
                          f"K_a {row['stiffness_rel_diff']:+.1%} (target {row['target']})")
    return missed


# --------------------------------------------------------------------------- outputs
def plot_curves(results: Sequence, path: str | os.PathLike) -> Path:
    """Force-strain curves of every backend overlaid, one panel per (specimen, mode)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from shapematters.io import atomic_path

    panels = sorted({(r.specimen, r.mode) for r in results})
    # engines that agree draw on top of each other: a line style per backend keeps each visible,
    # and a colour per backend keeps it the same in every panel
    names = sorted({r.backend for r in results})
    styles = {name: (f"C{k % 10}", ("-", "--", ":", "-.")[k % 4]) for k, name in enumerate(names)}
    fig, axes = plt.subplots(1, len(panels), figsize=(4.5 * len(panels), 3.6), squeeze=False)
    for ax, (specimen, mode) in zip(axes[0], panels, strict=True):
        for r in results:
            if (r.specimen, r.mode) == (specimen, mode):
                ax.plot(r.history["strain"], r.history["force_kN"], label=r.backend, lw=1.2,
                        color=styles[r.backend][0], ls=styles[r.backend][1])
        ax.set_title(f"{specimen} ({mode})")
        ax.set_xlabel("axial strain (-)")
        ax.set_ylabel("force (kN)")
        ax.legend(frameon=False)
    fig.tight_layout()
    path = Path(path)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=150, format="png", metadata={"Software": None})
    plt.close(fig)
    return path


def write_outputs(results: Sequence, out_dir: str | os.PathLike,
                  reference: str | None = None) -> dict[str, Path]:
    """``crossval.nc`` (cube of all results), ``crossval_differences.csv``, ``crossval.png``.

    ``reference``: the backend the differences are taken to (see :func:`difference_table`).
    """
    from shapematters.cube import build_cube, write_cube
    from shapematters.io import write_text_atomic

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"cube": out / "crossval.nc", "table": out / "crossval_differences.csv",
             "figure": out / "crossval.png"}
    write_cube(paths["cube"], build_cube(results))
    write_text_atomic(paths["table"],
                      difference_table(results, reference).to_csv(index=False))
    plot_curves(results, paths["figure"])
    return paths
