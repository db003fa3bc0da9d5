"""Every table and figure of the report, each one function of the results cube.

The report's cells only call these (reproducible-paper practice: the
expensive simulation is cached in the cube; changing a colour never reruns a
simulation, and every number quoted in the text is computed here, not typed).

The document's parameters cell names the cube, the engine, the reference specimen, the
campaign directory and the other engines' results; :func:`use` resolves them once (the
engine: the cube's only one, else numba; the reference: the disk by the kind the cube
records; the campaign: the cube's folder) and every function below reads that context.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from shapematters import cube as cube_io
from shapematters import schema
from shapematters.errors import InputError
from shapematters.report.display import literal

#: Damage-figure specimens (the paper's Figures 5 and 6).
DAMAGE_SPECIMENS = ("rock_004", "rock_011", "rock_019")
OUTPUT_LABELS = {"peak_force_kN": "F_f (kN)", "strength_MPa": "sigma_f (MPa)",
                 "stiffness_kN": "K_a (kN)", "modulus_GPa": "E (GPa)"}
#: The cube of the paper job, relative to the repository root.
DEFAULT_CUBE = Path("data/campaigns/paper/cube.nc")


@dataclasses.dataclass(frozen=True)
class Context:
    """What the report shows: the parameters of the document, resolved."""

    cube: Path
    backend: str
    reference: str | None
    campaign: Path
    engine_cubes: tuple[Path, ...] = ()
    crossval: tuple[Path, ...] = ()
    resamples: int | None = None


_CONTEXT: Context | None = None


def use(cube: str | Path = DEFAULT_CUBE, backend: str | None = None,
        reference: str | None = None, campaign: str | Path | None = None,
        engine_cubes=(), crossval=(), resamples: int | None = None) -> Context:
    """Resolve the document's parameters (None: from the cube) and make them current.

    ``engine_cubes``: other engines' cubes; ``crossval``: tables of ``shapematters
    crossval`` (``pipelines.engine_comparison``), relative paths from the working directory
    (the report's folder when the document runs); ``resamples``: the claims' resamples
    (None: the analysis settings' count; fewer for a quick look)."""
    global _CONTEXT
    path = Path(cube).resolve()
    if not path.exists():
        raise InputError(f"results cube {path} not found; make it with `shapematters paper` or "
                         "`shapematters run`")
    ds = load_cube(str(path))
    held = [str(b) for b in ds["backend"].values]
    backend = backend or (held[0] if len(held) == 1 else "numba")
    if backend not in held:
        raise InputError(f"backend {backend!r} is not in the cube; it holds {', '.join(held)}")
    _CONTEXT = Context(cube=path, backend=backend,
                       reference=reference if reference is not None else
                       reference_specimen(ds),
                       campaign=Path(campaign).resolve() if campaign else path.parent,
                       engine_cubes=tuple(Path(c).resolve() for c in engine_cubes or ()),
                       crossval=tuple(Path(c).resolve() for c in crossval or ()),
                       resamples=None if resamples is None else int(resamples))
    return _CONTEXT


def context() -> Context:
    """The current parameters (:func:`use` with the defaults if nothing was set)."""
    return _CONTEXT if _CONTEXT is not None else use()


def cube_path() -> Path:
    return context().cube


def default_backend() -> str:
    return context().backend


def campaign_dir() -> Path:
    return context().campaign


@functools.lru_cache(maxsize=8)
def load_cube(path: str | None = None) -> xr.Dataset:
    return cube_io.read_cube(path or cube_path())


def analysis_table(cube: xr.Dataset, backend: str | None = None) -> pd.DataFrame:
    backend = backend or default_backend()
    return cube_io.analysis_table(cube, backend=backend)


def output_columns(table: pd.DataFrame) -> list[str]:
    """The ``{output}_{mode}`` columns present, in the paper's order (output-major)."""
    columns = []
    for attr in schema.OUTPUT_ATTRIBUTES.values():
        for mode in schema.MODES:
            name = f"{attr}_{mode}"
            if name in table.columns and table[name].notna().any():
                columns.append(name)
    return columns


def reference_specimen(cube: xr.Dataset | None = None) -> str | None:
    """The reference Brazilian disk of the cube, by the kind its library recorded."""
    from shapematters.descriptors.library import REFERENCE_KIND

    cube = cube if cube is not None else load_cube()
    if "specimen_kind" not in cube:
        return None
    disks = [str(s) for s, kind in zip(cube["specimen"].values, cube["specimen_kind"].values,
                                       strict=True) if kind == REFERENCE_KIND]
    return disks[0] if disks else None


@functools.lru_cache(maxsize=8)
def _analysis_cached(path: str, backend: str, reference: str | None, descriptor_set: str):
    from shapematters.analysis.settings import PAPER

    table = analysis_table(load_cube(path), backend)
    # resampling is the evidence's (every claim and the "beyond the paper" tables share it)
    return PAPER.replace(descriptor_set=descriptor_set).run(
        table, output_columns(table), reference=reference, n_bootstrap=0)


def analysis(backend: str | None = None, descriptor_set: str = "screen"):
    """The paper's analysis of the cube (cached: every table and figure below shares it)."""
    c = context()
    return _analysis_cached(str(c.cube), backend or c.backend, c.reference, descriptor_set)


def evidence_settings():
    """The paper's analysis settings with the document's count of resamples."""
    from shapematters.analysis.settings import PAPER

    n = context().resamples
    return PAPER if n is None else PAPER.replace(n_bootstrap=n)


@functools.lru_cache(maxsize=8)
def _evidence_cached(path: str, backend: str, descriptor_set: str, resamples: int | None):
    from shapematters.analysis.evidence import Evidence

    settings = evidence_settings()
    if descriptor_set == "screen":
        return Evidence.from_cube(load_cube(path), backend, settings, label="our screen")
    screened = _evidence_cached(path, backend, "screen", resamples)
    paper = settings.replace(descriptor_set="paper")
    return screened.with_candidates(paper.candidates(screened.descriptors), "paper",
                                    label="the paper's seven")


def evidence(backend: str | None = None, descriptor_set: str = "screen"):
    """The claims' evidence for the cube's ``backend`` under a descriptor set (cached; both
    sets share the resamples and every statistic that does not depend on the set)."""
    c = context()
    return _evidence_cached(str(c.cube), backend or c.backend, descriptor_set, c.resamples)


# ------------------------------------------------------------------ tables
def table1(backend: str | None = None) -> pd.DataFrame:
    from shapematters.analysis.tables import format_table1

    return format_table1(analysis(backend).summary)


def index_values(backend: str | None = None) -> pd.DataFrame:
    """The field's index values of every specimen beside the paper's sigma_f (static):
    :func:`shapematters.cube.index_table`, with its units in the column names; empty for a
    cube built without the specimens' loading geometry."""
    table = cube_io.index_table(load_cube(), backend=backend or default_backend(),
                                mode="static")
    units = table.attrs.get("units", {})
    table = table.rename(columns={c: f"{c} ({units[c]})" for c in table.columns if c in units})
    return table.astype(object).where(table.notna(), "–").reset_index()


def table2(backend: str | None = None, descriptor_set: str = "screen") -> pd.DataFrame:
    """Table 2 as printed: output, the predictors by step, R2, adj. R2, LOO-CV RMSE, SD, n;
    ``status`` and ``note`` columns only when some model is not ok."""
    raw = analysis(backend, descriptor_set).table2
    steps = [c for c in raw.columns if c.startswith("step_")]
    out = pd.DataFrame({"output": raw["response"]})
    for c in steps:
        out[f"step {c.split('_')[1]}"] = raw[c].replace("", "–")
    out["R2"], out["adj. R2"] = raw["r2"], raw["adj_r2"]
    out["LOO-CV RMSE"], out["SD"], out["n"] = raw["loo_rmse"], raw["sd"], raw["n"]
    failed = (raw["status"] != "ok") | (raw["loo_status"] != "ok")
    if failed.any():
        out["status"] = raw["status"]
        out["note"] = raw["message"]
    return out


def screen_table(backend: str | None = None) -> pd.DataFrame:
    """The |r| > 0.85 screen: every descriptor, kept or dropped, and the pair that dropped it."""
    screen = analysis(backend).screen
    rows = [{"descriptor": key, "kept": "yes", "dropped for": "", "r": np.nan, "rule": ""}
            for key in screen.retained]
    rows += [{"descriptor": d.key, "kept": "no", "dropped for": d.partner or "",
              "r": d.r, "rule": d.reason} for d in screen.dropped]
    return pd.DataFrame(rows)


def model_comparison_tables(backend: str | None = None) -> dict[str, pd.DataFrame]:
    from shapematters.analysis.tables import model_comparison_table

    return {out: model_comparison_table(comp)
            for out, comp in analysis(backend).comparisons.items()
            if out.startswith("peak_force_kN")}


def bootstrap_table(backend: str | None = None) -> pd.DataFrame:
    """Beyond the paper: our final models (Table 2) with 95 % intervals of R2, adj. R2 and
    each coefficient over the evidence's resamples (specimens and, when the cube has them,
    packing seeds: :mod:`~shapematters.analysis.evidence`)."""
    ev = evidence(backend)
    rows = []
    for out, result in analysis(backend).stepwise.items():
        model = ev.model(out, result.selected)
        names = ["intercept", *(f"slope[{p}]" for p in result.selected)]
        stats = [("R2", lambda s: s["r2"]), ("adj. R2", lambda s: s["adj_r2"])]
        stats += [(name, lambda s, k=k: float(s["coef"][k])) for k, name in enumerate(names)]
        for name, pick in stats:
            est = model.map(pick)
            lo, hi = est.interval
            rows.append({"output": out, "model": " + ".join(result.selected) or "(none)",
                         "statistic": name, "estimate": est.value, "lower": lo, "upper": hi})
    return pd.DataFrame(rows)


def selection_frequencies(backend: str | None = None) -> pd.DataFrame:
    """Beyond the paper: the share of resamples in which forward selection enters each
    candidate, per output (one row per output)."""
    ev = evidence(backend)
    rows = []
    for out in analysis(backend).stepwise:
        chosen = ev.stepwise(out).map(lambda s: s["selected"])
        rows.append({"output": out, **{c: chosen.share(lambda sel, c=c: c in sel)
                                        for c in ev.candidates}})
    return pd.DataFrame(rows)


def resampling_text(backend: str | None = None) -> str:
    """How the intervals were made, in numbers read from the evidence."""
    ev = evidence(backend)
    seeds = (f" and, for each, one of its {ev.n_replicates} packing seeds"
             if ev.n_replicates > 1 else " (one packing per specimen)")
    return (f"Every interval below comes from {ev.n_resamples} resamples (seed {ev.seed}): "
            f"{ev.n_specimens} specimens drawn with replacement{seeds}; intervals are 95 % "
            "percentile intervals.")


def quality_table(cube: xr.Dataset | None = None) -> pd.DataFrame:
    """Run quality per mode and backend: how many runs pass the gate, the worst values, cost.

    The gate is ``reduction.run_quality``'s, the same for every engine: static runs on the
    force imbalance and kinetic / stored energy between 25 % of F_f and F_f, impacts on
    their energy balance.  Particle counts are the median over the specimens of that row.
    """
    cube = cube if cube is not None else load_cube()
    rows = []
    for mode in cube["mode"].values:
        for backend in cube["backend"].values:
            sel = {"mode": mode, "backend": backend}
            ran = np.isfinite(cube["steps"].sel(sel).values)
            if not ran.any():
                continue
            gates = cube["quality_gate"].sel(sel).values[ran]
            row = {"mode": str(mode), "backend": str(backend), "runs": int(ran.sum()),
                   "pass the gate": int((gates == "ok").sum())}
            if mode == "static":
                row["worst force imbalance (RMS)"] = float(np.nanmax(
                    cube["force_imbalance"].sel(sel).values[ran]))
                row["worst kinetic/stored"] = float(np.nanmax(
                    cube["kinetic_ratio"].sel(sel).values[ran]))
            else:
                row["worst energy balance"] = float(np.nanmax(
                    cube["energy_balance_max"].sel(sel).values[ran]))
            row["median steps"] = float(np.median(cube["steps"].sel(sel).values[ran]))
            row["total wall time (s)"] = float(np.nansum(cube["wall_time"].sel(sel).values))
            row["particles (median)"] = float(np.median(cube["n_particles"].values[ran]))
            rows.append(row)
    return pd.DataFrame(rows)


def quality_gate_text() -> str:
    """The quality gate in words, its thresholds read from ``reduction``."""
    from shapematters.backends import reduction as R

    return (f"Every run passes through one quality gate, the same for every engine: a static "
            f"run is quasi-static when, between {R.QUALITY_WINDOW_START:.0%} of F_f and F_f, "
            f"its top and bottom platen forces differ by at most "
            f"{R.QUASI_STATIC_IMBALANCE:.0%} of their mean (root mean square over the "
            f"records) and its kinetic energy stays below "
            f"{R.QUASI_STATIC_KINETIC_RATIO:.0%} of the stored energy; an impact must not "
            f"create energy (kinetic + stored + rod energy at most "
            f"{1 + R.ENERGY_BALANCE_TOLERANCE:g} times the impact energy).  The cost of the "
            f"campaign:")


def quality_flags_table(cube: xr.Dataset | None = None) -> pd.DataFrame:
    """Every run that fails its quality gate, and why (empty when every run passes)."""
    cube = cube if cube is not None else load_cube()
    rows = []
    gates = cube["quality_gate"].to_series()
    reasons = cube["quality_reason"].to_series()
    for (specimen, mode, backend, replicate), gate in gates.items():
        if gate not in ("", "ok"):
            rows.append({"specimen": str(specimen), "mode": str(mode), "backend": str(backend),
                         "replicate": int(replicate), "gate": str(gate),
                         "reason": str(reasons[(specimen, mode, backend, replicate)])})
    return pd.DataFrame(rows, columns=["specimen", "mode", "backend", "replicate", "gate",
                                       "reason"])


def headline(backend: str | None = None) -> dict[str, float]:
    """Numbers quoted in the report's text."""
    backend = backend or default_backend()
    cube = load_cube()
    out = {}
    for mode in cube["mode"].values:
        force = cube["peak_force"].sel(mode=mode, backend=backend)
        out[f"F_f_{mode}_min"] = float(force.min())
        out[f"F_f_{mode}_max"] = float(force.max())
    if "static" in cube["mode"].values and "dynamic" in cube["mode"].values:
        ratio = (cube["peak_force"].sel(mode="dynamic", backend=backend)
                 / cube["peak_force"].sel(mode="static", backend=backend))
        out["dynamic_static_ratio_median"] = float(ratio.median())
    return out


# ------------------------------------------------------------------ figures
def figure2(backend: str | None = None):
    from shapematters.analysis.figures import correlation_figure

    return correlation_figure(analysis(backend).correlation)


def figure7(backend: str | None = None):
    from shapematters.analysis.figures import panels_by_mode, r2_heatmap_figure

    return r2_heatmap_figure(panels_by_mode(analysis(backend).regressions))


def figure8(backend: str | None = None):
    from shapematters.analysis.figures import model_comparison_figure

    comps = {out: comp for out, comp in analysis(backend).comparisons.items()
             if out.startswith("peak_force_kN")}
    return model_comparison_figure(comps)


def force_strain_figure(mode: str, backend: str | None = None, highlight=DAMAGE_SPECIMENS):
    """Figures 3 and 4: force vs axial strain of every specimen; the reference disk in red."""
    backend = backend or default_backend()
    import matplotlib.pyplot as plt

    cube = load_cube()
    fig, ax = plt.subplots(figsize=(6.4, 4.2), layout="constrained")
    colours = {"rock_004": "tab:blue", "rock_011": "tab:green",
               reference_specimen(cube): "tab:red"}
    for specimen in cube["specimen"].values:
        sel = {"specimen": specimen, "mode": mode, "backend": backend}
        strain = cube["strain"].sel(sel).isel(replicate=0).values  # the first packing seed
        force = cube["force"].sel(sel).isel(replicate=0).values
        keep = np.isfinite(strain) & np.isfinite(force)
        if not keep.any():
            continue
        name = str(specimen)
        if name in highlight:
            ax.plot(strain[keep] * 100, force[keep], color=colours.get(name, "k"), lw=1.8,
                    label=name, zorder=3)
        else:
            ax.plot(strain[keep] * 100, force[keep], color="0.7", lw=0.8, zorder=1)
    ax.set_xlabel("axial strain (%)")
    ax.set_ylabel("force (kN)")
    ax.set_title(f"{mode} loading ({backend}); grey: other specimens")
    ax.legend(frameon=False)
    return fig


def damage_runs(mode: str, backend: str | None = None, specimens=DAMAGE_SPECIMENS) -> list:
    """The damage specimens' snapshots (:class:`~shapematters.report.vtk.RunSnapshots`)
    whose run file and packing are in the campaign directory."""
    from shapematters.report.vtk import read_run_snapshots

    backend = backend or default_backend()
    runs = []
    for name in specimens:
        path = campaign_dir() / "runs" / backend / mode / f"{name}.nc"
        try:
            runs.append(read_run_snapshots(path))
        except InputError:
            continue
    return runs


def damage_figure(mode: str, backend: str | None = None, specimens=DAMAGE_SPECIMENS):
    """Figures 5 and 6: bond strain at each snapshot and the fragments at the end, in 3-D
    (:func:`~shapematters.report.pictures.damage_figure`)."""
    from shapematters.report.pictures import damage_figure as render

    runs = damage_runs(mode, backend, specimens)
    return render(runs) if runs else no_figure("no run files and packings for this figure")


def damage_text(mode: str, backend: str | None = None, specimens=DAMAGE_SPECIMENS) -> str:
    """What the damage figure shows: specimens, snapshots and their force fractions."""
    runs = damage_runs(mode, backend, specimens)
    if not runs:
        return f"No {mode} run files with snapshots are in the campaign directory."
    labels = ", ".join(runs[0].labels)
    moved = "their recorded positions" if runs[0].positions_mm is not None else \
        "the packing's initial positions (the run files store bond strains, not positions)"
    return (f"{mode.capitalize()} loading of {', '.join(literal(r.specimen) for r in runs)}: the "
            f"snapshots {labels}, drawn at {moved}; the last row colours each particle by "
            "the fragment it belongs to once the bonds broken at the end are removed.")


def gallery(backend: str | None = None):
    """The specimen library in 3-D, each with its SA/V."""
    from shapematters.report.pictures import gallery_figure, packings

    cube = load_cube()
    names = [str(s) for s in cube["specimen"].values]
    found = {n: s.mesh for n, s in packings(campaign_dir(), names).items() if s.mesh is not None}
    if not found:
        return no_figure("no packed specimens in the campaign directory")
    sa_v = dict(zip(names, cube["descriptor_sa_v"].values, strict=True)) \
        if "descriptor_sa_v" in cube else {}
    return gallery_figure(found, sa_v)


def no_figure(text: str):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4, 1))
    ax.axis("off")
    ax.text(0.5, 0.5, text, ha="center")
    return fig


def mechanical_summary_text(backend: str | None = None) -> str:
    """The paragraph of section 4.1 with this campaign's numbers."""
    n = headline(backend)
    parts = []
    for mode in ("static", "dynamic"):
        if f"F_f_{mode}_min" in n:
            parts.append(f"F_f under {mode} loading ranges from {n[f'F_f_{mode}_min']:.2f} to "
                         f"{n[f'F_f_{mode}_max']:.2f} kN")
    text = "; ".join(parts) + "."
    if "dynamic_static_ratio_median" in n:
        from shapematters.analysis.paper_values import paper_value

        text += (f" The median ratio of dynamic to static failure force is "
                 f"{n['dynamic_static_ratio_median']:.2f} (the paper: about "
                 f"{paper_value('forces.amplification'):g}).")
    return text


def specimens_text() -> str:
    """The library and the screen in numbers: specimens by kind, descriptors, threshold."""
    from shapematters.analysis.settings import PAPER

    cube = load_cube()
    kinds = pd.Series([str(k) for k in cube["specimen_kind"].values]) \
        if "specimen_kind" in cube else pd.Series(["unknown"] * cube.sizes["specimen"])
    counts = ", ".join(f"{n} {kind.replace('_', ' ')}{'s' if n > 1 else ''}"
                       for kind, n in kinds.value_counts().sort_index().items())
    ref = context().reference
    disk = f" (the reference disk is {literal(ref)})" if ref else ""
    n_desc = sum(1 for v in cube.data_vars if str(v).startswith("descriptor_"))
    kept = len(analysis().descriptors)
    return (f"{cube.sizes['specimen']} specimens: {counts}{disk}, each in its most stable "
            f"resting pose.  {n_desc} shape descriptors were computed for each; the "
            f"inter-correlation screen (Pearson |r| > {PAPER.screen_threshold:g}, the paper's "
            f"seven first in priority) keeps {kept}.")


def stars_text() -> str:
    """The significance stars of the R2 figure, read from the regression module."""
    from shapematters.analysis.regression import STAR_LEVELS

    escaped = {stars: stars.replace("*", "\\*") for _, stars in STAR_LEVELS}  # not emphasis
    legend = ", ".join(f"{escaped[stars]} p < {level:g}" for level, stars in STAR_LEVELS)
    return f"Stars mark permutation p-values: {legend}."


def stepwise_text() -> str:
    """The stepwise rule in words, with the settings' numbers."""
    from shapematters.analysis.settings import PAPER

    return (f"Forward stepwise selection enters the candidate with the smallest partial p "
            f"while p < {PAPER.alpha_in:g} and the adjusted R2 rises; LOO-CV RMSE of the "
            "final model and the population SD of the output.")


def quality_flags_text(cube: xr.Dataset | None = None) -> str:
    """The runs that fail their quality gate as a sentence and a table, or that none does."""
    from shapematters.report.display import table_markdown

    flags = quality_flags_table(cube)
    if flags.empty:
        return "Every run passes its quality gate."
    return (f"{len(flags)} run(s) fail their quality gate:\n\n" + table_markdown(flags))
