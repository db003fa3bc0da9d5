"""Benchmark: specimen library generation and shape descriptors.

Times, against the targets of issues 2 and 12:

(a) generating the default library (18 rocks + disk) from scratch;
(b) computing all 21 descriptors (default definitions) for its 19 specimens;
    target: (a) + (b) under 60 s on 2 cores;
(c) the descriptors of one 100k-face "scan" (a rock generated at 98 304
    faces); target under 10 s.

Each time is also reported as a ratio to a reference measured in the same run
on the same meshes (trimesh's own area + volume + convex hull, the floor any
descriptor code pays), so the report does not depend on the machine's speed;
the load average at the start and end says how busy the shared machine was
(a time taken under load is an upper bound).

Run as a script (``python benchmarks/bench_descriptors.py``, or ``nox -s bench``);
results go to ``benchmarks/results/bench_descriptors.json``; ``main()`` returns
them as a dict.
"""

from __future__ import annotations

import json
import os
import platform
import tempfile
import time
from pathlib import Path

from _machine import cpu_model  # benchmarks/ is on sys.path when a script runs

TARGET_LIBRARY_S = 60.0
TARGET_SCAN_S = 10.0
RESULTS = Path(__file__).parent / "results"


def _reference_seconds(meshes) -> float:
    """trimesh area + volume + convex hull on copies (caches cleared)."""
    start = time.perf_counter()
    for mesh in meshes:
        fresh = mesh.copy()
        _ = fresh.area, fresh.volume, fresh.convex_hull.volume
    return time.perf_counter() - start


def _load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def main() -> dict:
    import trimesh

    from shapematters.descriptors import compute, generator, library

    machine = {"cpu": cpu_model(), "cores": os.cpu_count(), "python": platform.python_version(),
               "load_average_at_start": _load()}
    compute(library.reference_disk())  # compile the Numba kernels outside the timings
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "specimens"
        start = time.perf_counter()
        manifest = library.build_library(out, force=True, progress=False)
        generate_s = time.perf_counter() - start
        meshes = [trimesh.load(p, force="mesh") for p in manifest.paths()]
        start = time.perf_counter()
        for mesh in meshes:
            compute(mesh)
        descriptors_s = time.perf_counter() - start
        reference_s = _reference_seconds(meshes)

    # A 14-vertex cage has 24 faces; six Loop subdivisions give 24 * 4^6 = 98 304.
    scan_params = generator.RockParams(cage_vertices=14, flat_subdivisions=0,
                                       loop_subdivisions=6, scoop_count=2, scoop_depth_mm=5.0)
    scan = library.normalise(generator.generate_rock(scan_params, 1))[0]
    start = time.perf_counter()
    compute(scan)
    scan_s = time.perf_counter() - start
    scan_reference_s = _reference_seconds([scan])

    library_s = generate_s + descriptors_s
    machine["load_average_at_end"] = _load()
    return {
        "machine": machine,
        "library": {
            "specimens": len(meshes),
            "generate_s": round(generate_s, 2),
            "descriptors_s": round(descriptors_s, 2),
            "total_s": round(library_s, 2),
            "target_s": TARGET_LIBRARY_S,
            "meets_target": library_s < TARGET_LIBRARY_S,
            "reference_s": round(reference_s, 3),
            "descriptors_over_reference": round(descriptors_s / reference_s, 1),
        },
        "scan": {
            "faces": int(len(scan.faces)),
            "descriptors_s": round(scan_s, 2),
            "target_s": TARGET_SCAN_S,
            "meets_target": scan_s < TARGET_SCAN_S,
            "reference_s": round(scan_reference_s, 3),
            "descriptors_over_reference": round(scan_s / scan_reference_s, 1),
        },
    }


if __name__ == "__main__":
    from shapematters.io import write_text_atomic

    report = main()
    RESULTS.mkdir(exist_ok=True)
    write_text_atomic(RESULTS / "bench_descriptors.json", json.dumps(report, indent=2) + "\n")
    print(json.dumps(report, indent=2))
    lib, scan = report["library"], report["scan"]
    print(f"library: generate {lib['generate_s']} s + descriptors {lib['descriptors_s']} s "
          f"= {lib['total_s']} s (target {lib['target_s']} s, "
          f"{'met' if lib['meets_target'] else 'MISSED'}); "
          f"scan {scan['faces']} faces: {scan['descriptors_s']} s (target {scan['target_s']} s, "
          f"{'met' if scan['meets_target'] else 'MISSED'}) on {report['machine']['cpu']}, "
          f"{report['machine']['cores']} cores, load {report['machine']['load_average_at_start']}")
