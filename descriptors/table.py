"""The descriptor table of many meshes: one CSV row per specimen plus a JSON sidecar.

The CSV is a plain one-header table (``pd.read_csv(out, index_col="specimen")``)
in mm units; the sidecar ``<out>.units.json`` holds each column's unit and
name, the input unit, the angularity sampling, the definitions of roughness and
roundness used, the repairs done and each input file's SHA-256.  Every file is
read and validated before anything is computed, so one bad mesh stops the run
and nothing is written (unless ``skip_bad``).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from shapematters.errors import InputError, MeshError


def descriptor_table(files: Sequence[str | Path], units: str = "mm", repair: bool = False,
                     keep_largest_body: bool = False, sampling: str = "vertices",
                     skip_bad: bool = False, roughness: str | None = None,
                     roundness: str | None = None) -> tuple[pd.DataFrame, dict]:
    """(table indexed by specimen = file stem, sidecar dict) for the given mesh files.

    ``roughness`` and ``roundness`` pick a definition of Sq/Sa and of Wadell
    roundness (:data:`~shapematters.descriptors.catalogue.METHODS`; None: the
    defaults); the sidecar records which.
    """
    from shapematters.descriptors import DESCRIPTORS, load_mesh
    from shapematters.descriptors.catalogue import DEFINITIONS_VERSION, METHODS
    from shapematters.descriptors.shape import check_methods, compute_validated
    from shapematters.io import sha256_file
    from shapematters.progress import progress

    methods = check_methods(roughness=roughness, roundness=roundness)
    stems: dict[str, Path] = {}
    for path in map(Path, files):
        if path.stem in stems and stems[path.stem] != path:
            raise InputError(f"two files give the specimen name {path.stem!r} "
                             f"({stems[path.stem]} and {path}); rename one")
        stems[path.stem] = path
    meshes = {}
    skipped: list[str] = []
    # Read and validate every file before the (slow) descriptors, so a bad mesh stops the
    # run at once and nothing is written.
    for stem, path in progress(list(stems.items()), desc="reading meshes"):
        try:
            meshes[stem] = load_mesh(path, units=units, repair=repair,
                                     keep_largest_body=keep_largest_body)
        except MeshError as err:
            if not skip_bad:
                raise
            skipped.append(path.name)
            print(f"shapematters: skipped {err}", file=sys.stderr)
    if not meshes:
        raise MeshError(f"no usable mesh among the {len(stems)} file(s); nothing written")
    rows: dict[str, dict[str, float]] = {}
    provenance: dict[str, dict] = {}
    for stem, mesh in progress(list(meshes.items()), desc="descriptors"):
        repairs = mesh.metadata.get("repairs", [])
        if repairs:
            print(f"shapematters: repaired {stems[stem].name}: {'; '.join(repairs)}",
                  file=sys.stderr)
        rows[stem] = compute_validated(mesh, angularity_sampling=sampling,
                                       roughness=methods["rms_roughness"],
                                       roundness=methods["roundness"])
        provenance[stem] = {"file": str(stems[stem]), "sha256": sha256_file(stems[stem]),
                            "faces": int(len(mesh.faces)), "repairs": repairs}
    keys = [d.key for d in DESCRIPTORS]
    table = pd.DataFrame.from_dict(rows, orient="index")[keys]
    table.index.name = "specimen"
    sidecar = {"index": "specimen (file stem)", "definitions_version": DEFINITIONS_VERSION,
               "units": {d.key: d.unit for d in DESCRIPTORS},
               "names": {d.key: d.name for d in DESCRIPTORS},
               "input_units": units, "angularity_sampling": sampling,
               "methods": {key: {"method": name, "definition": METHODS[key][name][0]}
                           for key, name in methods.items()},
               "specimens": provenance, "skipped": skipped}
    return table, sidecar


def write_descriptor_table(files: Sequence[str | Path], out: str | Path, **options
                           ) -> tuple[pd.DataFrame, list[str]]:
    """Compute and write ``out`` (CSV) and ``out.units.json``; returns (table, skipped).

    The table is written first and the sidecar after it, with the table's SHA-256: a
    sidecar describes exactly one table, so a table cut short, replaced, or left stale
    by a failed write is never taken for the one the sidecar describes.
    """
    from shapematters.io import atomic_path, check_output_file, sha256_file, write_text_atomic

    out = Path(out)
    if out.suffix.lower() != ".csv":
        raise InputError(f"--out must name a .csv file, got {out.name!r}")
    check_output_file(out)
    table, sidecar = descriptor_table(files, **options)
    with atomic_path(out) as tmp:
        table.to_csv(tmp, float_format="%.10g")
    sidecar = {"table": out.name, "table_sha256": sha256_file(out), **sidecar}
    write_text_atomic(out.with_name(out.name + ".units.json"),
                      json.dumps(sidecar, indent=2) + "\n")
    return table, sidecar["skipped"]
