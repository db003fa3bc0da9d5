"""Which definitions of roughness and roundness reproduce the paper's Table 1?

Builds the default library (or reads ``--library``), computes the seven
retained descriptors with every definition of RMS roughness and Wadell
roundness in ``catalogue.METHODS`` and, for roundness, the outline's corner
mean at a range of smoothing scales, and scores each against the paper's
Table 1 by the criteria of :mod:`shapematters.descriptors.table1`.  Writes
``benchmarks/results/table1_definitions.csv`` (every specimen, every variant)
and ``table1_definitions.md`` (the scores), the numbers the defaults were
chosen by.

Run: ``python benchmarks/table1_definitions.py [--library data/specimens]``.
"""

from __future__ import annotations

import argparse
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

RESULTS = Path(__file__).parent / "results"
#: roundness smoothing scales (sigma / D_o) scored besides the named methods
SCALES = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35)


def variants(path: str) -> dict[str, float]:
    """Every variant of the two descriptors for one specimen, and the other five."""
    import numpy as np
    from scipy.spatial import ConvexHull

    from shapematters.descriptors import form, geometry, outline, shape, surface
    from shapematters.descriptors.meshio import load_mesh

    mesh = load_mesh(path)
    values = shape.compute_validated(mesh)
    verts, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    moments = geometry.second_moments(mesh)
    d_eq = (6.0 * moments["volume"] / np.pi) ** (1.0 / 3.0)
    refined = shape._refine(verts, faces, d_eq / form.FORM_EDGE_DIVISOR)
    out = {key: values[key] for key in ("sa_v", "zingg_c_a", "moment_ratio",
                                        "concavity_depth", "angularity_index")}
    for reference in ("sphere", "ellipsoid"):
        out[f"rms_roughness[{reference}]"] = form.form_roughness(*refined, moments,
                                                                 reference)["sq"]
    texture = surface.roughness(mesh, shape.ROUGHNESS_SCALE * d_eq)
    out["rms_roughness[texture]"] = texture["sq"]
    box = geometry.minimum_volume_box(verts[ConvexHull(verts).vertices])
    _, r_ins = geometry.maximum_inscribed_sphere(mesh, frame=box.axes)
    out["roundness[crease]"] = surface.wadell_roundness(texture["reference_vertices"], faces,
                                                        r_ins)
    local = outline.projected_outline(mesh, moments["centroid"], box.axes)
    for scale in SCALES:
        out[f"roundness[outline, sigma={scale:g} D_o]"] = outline.outline_roundness(
            local, scale)["roundness"]
    return out


def score(table):
    """One row per variant: Table 1 statistics and the three criteria."""
    import pandas as pd

    from shapematters.descriptors import table1
    from shapematters.descriptors.outline import ROUNDNESS_SCALE

    rows = []
    # every variant is scored with the other descriptors at their defaults
    defaults = table.assign(rms_roughness=table["rms_roughness[sphere]"],
                            roundness=table[f"roundness[outline, sigma={ROUNDNESS_SCALE:g} D_o]"])
    for column in table.columns:
        key = column.split("[")[0]
        frame = defaults.assign(**{key: table[column]})
        row = table1.table1_against_paper(frame).loc[key]
        rows.append({"variant": column, "mean": row["mean"], "sd": row["sd"],
                     "min": row["min"], "max": row["max"],
                     "(mean - paper) / paper SD": row["mean_offset_sd"],
                     "SD / paper SD": row["sd_ratio"], "range coverage": row["coverage"],
                     "criteria met": int(row["mean_ok"]) + int(row["sd_ok"])
                     + int(row["range_ok"])})
    return pd.DataFrame(rows).set_index("variant")


def main(library_dir: str | None = None, workers: int = 2) -> None:
    import pandas as pd

    from shapematters.descriptors import library
    from shapematters.io import write_text_atomic

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(library_dir) if library_dir else Path(tmp) / "specimens"
        if library_dir is None:
            library.build_library(folder, progress=False)
        manifest = library.load_library(folder)
        with ProcessPoolExecutor(workers) as pool:
            rows = list(pool.map(variants, [str(p) for p in manifest.paths()]))
    table = pd.DataFrame(rows, index=manifest.names)
    table.index.name = "specimen"
    RESULTS.mkdir(exist_ok=True)
    with_csv = RESULTS / "table1_definitions.csv"
    table.to_csv(with_csv, float_format="%.6g")
    scores = score(table)
    text = ["# Definitions of roughness and roundness against the paper's Table 1", "",
            f"Library: seed {manifest.data['seed']}, preset {manifest.data['preset']}, "
            f"generator {manifest.data['generator_version']}, n = {len(table)} (the disk "
            "included). Criteria: mean within 0.5 paper SD, SD within a factor 1.5, range "
            "covering >= 80 % of the paper's. Per specimen: `table1_definitions.csv`. "
            "Written by `benchmarks/table1_definitions.py`.", "",
            scores.to_markdown(floatfmt=".3f"), ""]
    write_text_atomic(RESULTS / "table1_definitions.md", "\n".join(text))
    print("\n".join(text))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--library", default=None, help="a built library (default: build one)")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    main(args.library, args.workers)
