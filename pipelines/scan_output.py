"""Writing a :class:`~shapematters.pipelines.scan_report.ScanReport`: tables, JSON, figure.

An output directory receives ``predictions.csv`` (one row per scan, output and mode, with
its unit), ``descriptors.csv`` (the scans' descriptors, units in the JSON),
``index_values.csv`` (the point-load indices; units in the column names), ``report.json``
(everything, each quantity with its unit, and the notes on the cube) and ``report.png``
(the scans' descriptors against the library's ranges, and the predictions with their
intervals).  Everything is computed before the first file is written, every file is
written atomically, and existing files are never overwritten.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from shapematters.errors import InputError

OUTPUT_FILES = ("predictions.csv", "descriptors.csv", "index_values.csv", "report.json",
                "report.png")
OUTPUT_LABELS = {"peak_force": "F_f (kN)", "strength": "sigma_f (MPa)",
                 "stiffness": "K_a (kN)", "modulus": "E (GPa)"}


def _records(frame: pd.DataFrame | None) -> list[dict]:
    if frame is None:
        return []
    clean = frame.reset_index() if frame.index.name or frame.index.nlevels > 1 else frame
    return json.loads(clean.to_json(orient="records", double_precision=15))


def _finite_or_none(value: float) -> float | None:
    """JSON has no NaN: a value the cube does not record is null."""
    return value if math.isfinite(value) else None


def report_json(report) -> dict:
    """The whole report as JSON-ready data, units beside every quantity."""
    from shapematters.descriptors.pointload import INDEX_UNITS, UCS_FACTOR_SOURCES

    return {
        "cube": {"path": report.cube.path, "material": report.cube.material,
                 "material_is_placeholder": report.cube.placeholder,
                 "example_cube": report.cube.example, "engine": report.cube.backend,
                 "particles_across": _finite_or_none(report.cube.particles_across),
                 "shapematters_version": report.cube.package_version,
                 "specimens": report.cube.specimens},
        "notes": report.notes,
        "descriptors": {"units": report.units, "values": _records(report.descriptors)},
        "predictions": {"interval": "95 % prediction interval (statsmodels get_prediction)",
                        "rows": _records(report.predictions)},
        "descriptor_ranges": _records(report.ranges),
        "mahalanobis": _records(report.distances),
        "loading_geometry": {"units": {"loading_distance_mm": "mm",
                                       "section_area_mm2": "mm^2",
                                       "section_azimuth_deg": "degree",
                                       "equivalent_diameter_mm": "mm", "shape_ratio": "1"},
                             "rows": _records(report.geometry)},
        "index_values": {"units": INDEX_UNITS, "ucs_factor_sources": UCS_FACTOR_SOURCES,
                         "rows": _records(report.indices)},
        "simulated": _records(report.simulated),
    }


def figure(report):
    """Left: each scan's candidate descriptors within the library's range (0 = the library's
    minimum, 1 its maximum); right: each output's prediction and 95 % interval per mode,
    with the library's values in grey (and the simulated value when there is one)."""
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(11, 5.5), layout="constrained")
    grid = fig.add_gridspec(2, 3, width_ratios=[1.3, 1, 1])
    _descriptor_panel(fig.add_subplot(grid[:, 0]), report)
    for k, output in enumerate(OUTPUT_LABELS):
        _prediction_panel(fig.add_subplot(grid[k // 2, 1 + k % 2]), report, output)
    title = f"cube: {Path(report.cube.path).name}, material {report.cube.material}"
    if report.cube.example or report.cube.placeholder:
        title += " (" + ", ".join(w for w, on in (("example cube", report.cube.example),
                                                 ("placeholder material",
                                                  report.cube.placeholder)) if on) + ")"
    fig.suptitle(title, fontsize=10)
    return fig


def _descriptor_panel(ax, report) -> None:
    ranges = report.ranges.reset_index()
    keys = list(dict.fromkeys(ranges.descriptor))
    span = (ranges.library_max - ranges.library_min).replace(0, np.nan)
    ranges["position"] = (ranges.value - ranges.library_min) / span
    library = report.library
    for i, key in enumerate(keys):
        row = ranges[ranges.descriptor == key].iloc[0]
        width = row.library_max - row.library_min
        if width > 0:
            ax.plot((library[key] - row.library_min) / width, np.full(len(library), i), "|",
                    color="0.6", ms=6)
    ax.axvspan(0, 1, color="0.92", zorder=0)
    for scan, rows in ranges.groupby("scan", sort=False):
        y = [keys.index(k) for k in rows.descriptor]
        ax.scatter(np.clip(rows.position, -1.5, 2.5), y, s=22, zorder=3, label=str(scan),
                   edgecolors=np.where(rows.outside, "red", "none"), linewidths=1.2)
    ax.set_yticks(range(len(keys)), keys, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("position in the library's range (clipped to -1.5 .. 2.5)")
    ax.set_title("descriptors (red ring: outside the library)", fontsize=9)
    ax.legend(fontsize=7, frameon=False, loc="lower right")


def _prediction_panel(ax, report, output: str) -> None:
    rows = report.predictions[report.predictions.output == output]
    modes = list(dict.fromkeys(rows["mode"]))
    scans = list(dict.fromkeys(rows.scan))
    for m, mode in enumerate(modes):
        column = rows[rows["mode"] == mode].column.iloc[0]
        if column in report.library:
            ax.plot(np.full(len(report.library), m - 0.3), report.library[column], "_",
                    color="0.6", ms=8)
        for s, scan in enumerate(scans):
            row = rows[(rows["mode"] == mode) & (rows.scan == scan)].iloc[0]
            x = m + 0.25 * (s - (len(scans) - 1) / 2) / max(len(scans), 1)
            if math.isfinite(row.predicted):
                ax.errorbar(x, row.predicted, yerr=[[row.predicted - row.lower],
                            [row.upper - row.predicted]], fmt="o", ms=4, capsize=3,
                            color=f"C{s}")
            if report.simulated is not None:
                sim = report.simulated[(report.simulated.scan == scan)
                                       & (report.simulated.output == output)
                                       & (report.simulated["mode"] == mode)]
                if len(sim):
                    ax.plot(x + 0.08, sim.simulated.iloc[0], "x", color=f"C{s}", ms=7)
    ax.set_xticks(range(len(modes)), modes)
    ax.set_xlim(-0.6, len(modes) - 0.4)
    ax.set_title(OUTPUT_LABELS[output] + ("; x simulated" if report.simulated is not None
                                          else ""), fontsize=9)


def write_report(report, directory) -> list[Path]:
    """Write the report's files into ``directory`` (module docstring); returns their paths."""
    import matplotlib.pyplot as plt

    from shapematters.io import atomic_path, write_text_atomic

    directory = Path(directory)
    targets = [directory / name for name in OUTPUT_FILES]
    existing = [str(p) for p in targets if p.exists()]
    if existing:
        raise InputError(f"{', '.join(existing)} already exist(s); choose another --out "
                         "directory (shapematters never overwrites your files)")
    text = json.dumps(report_json(report), indent=1, allow_nan=False, default=str) + "\n"
    fig = figure(report)
    try:
        with atomic_path(directory / "report.png") as tmp:
            fig.savefig(tmp, dpi=120, format="png")
    finally:
        plt.close(fig)
    with atomic_path(directory / "predictions.csv") as tmp:
        report.predictions.to_csv(tmp, index=False, float_format="%.6g")
    with atomic_path(directory / "descriptors.csv") as tmp:
        report.descriptors.to_csv(tmp, float_format="%.10g")
    with atomic_path(directory / "index_values.csv") as tmp:
        report.indices.to_csv(tmp, index=False, float_format="%.6g")
    write_text_atomic(directory / "report.json", text)
    return targets


def summary_text(report) -> str:
    """What the command prints: predictions with intervals, checks, indices and notes."""
    table = report.predictions.copy()
    table["95% interval"] = [f"[{lo:.4g}, {hi:.4g}]" for lo, hi in zip(table.lower,
                                                                       table.upper,
                                                                       strict=True)]
    columns = ["scan", "output", "mode", "unit", "predicted", "95% interval", "predictors",
               "extrapolation"]
    if report.simulated is not None:
        table = table.merge(report.simulated[["scan", "output", "mode", "simulated"]],
                            on=["scan", "output", "mode"], how="left")
        columns.insert(5, "simulated")
    lines = [table[columns].to_string(index=False, float_format=lambda v: f"{v:.4g}"), ""]
    for row in table[table.predicted.isna()].itertuples():
        lines.append(f"{row.scan}: no prediction of {row.output} ({row.mode}): {row.status}")
    for scan, row in report.distances.iterrows():
        verdict = "OUTSIDE" if row.outside else "inside"
        lines.append(f"{scan}: Mahalanobis D^2 = {row.mahalanobis_d2:.3g} over {row.n} "
                     f"specimens ({verdict} the 95 % ellipsoid, limit {row.limit:.3g})")
    outside = report.ranges[report.ranges.outside].reset_index()
    for scan, rows in outside.groupby("scan", sort=False):
        lines.append(f"{scan}: outside the library's range: {', '.join(rows.descriptor)}")
    indices = report.indices[["scan", "basis", "equivalent_diameter_mm",
                              "point_load_index_MPa", "point_load_index_50_MPa",
                              "hiramatsu_oka_MPa", "ucs_low_MPa", "ucs_high_MPa"]]
    lines += ["", "point-load indices (mm, MPa; UCS = 14-24 x I_s(50)):",
              indices.to_string(index=False, float_format=lambda v: f"{v:.4g}"), ""]
    lines += [f"note: {note}" for note in report.notes]
    return "\n".join(lines)
