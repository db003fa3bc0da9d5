"""The Numba engine against ESyS-Particle run by a plain user's script, on GenGeo's disk.

The packing is GenGeo's (the script ``GENGEO_DISK`` of ``tests/conftest.py``: the
D20 x H10 disk on its side, radii 0.75-1.5 mm, 386 particles, 859 bonds), read by both
engines from GenGeo's own ``.geo`` file.  Scene: frictionless platens, the default
ramp, 0.25 m/s, local damping 0.7, the placeholder siltstone with contact mu 0.4, the same
time step (half the
stability limit).  Numba
runs to its failure stop; the plain script (``backends.esys_plain``) runs the same
number of steps.  Printed and written to
``benchmarks/results/esys_plain_agreement.json``: F_f and K_a of both (the shared
reduction), the largest relative force difference before the first break, the broken
bonds of each and their records, the wall times (upper bounds on a shared machine), and
the spread of Numba's own F_f and K_a over rounding-level changes of its run (the run and
12 changed ones: the
time step times 1 + (2k - 1) 1e-9, k = 1..6, and the positions times 1 + 1e-12 N(0, 1),
seeds 1..6), the measurement the test's bounds are set against.
The test ``tests/backends/external/test_esys_plain.py`` holds the same comparison to
its bounds; ``benchmarks/results/esys_plain.md`` has the discussion.

Run: ``python benchmarks/esys_plain_agreement.py`` (needs Debian's ``python3-gengeo``
and ``esys-particle``; minutes on one core).
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT.parent / "tests"))
from _machine import cpu_model  # noqa: E402
from conftest import write_gengeo_disk  # noqa: E402

RESULTS = ROOT / "results"
#: The scene of the test (``test_esys_plain.SCENE``): 0.25 m/s, half the stability limit.
SCENE = {"platen_speed_m_s": 0.25, "dt_safety": 0.5}


def rounding_spread(specimen, material, scene) -> dict:
    """Numba's F_f and K_a over rounding-level changes of the same run (module docstring)."""
    import dataclasses

    from shapematters import backends

    runs = []
    changes = [("none", 0)] + [("dt", k) for k in range(1, 7)] + [
        ("positions", k) for k in range(1, 7)]
    for kind, k in changes:
        s, dt = specimen, scene.dt_s
        if kind == "dt":
            dt = scene.dt_s * (1 + (2 * k - 1) * 1e-9)
        elif kind == "positions":
            noise = np.random.default_rng(k).normal(size=specimen.centres_m.shape)
            s = dataclasses.replace(specimen, centres_m=specimen.centres_m * (1 + 1e-12 * noise))
        r = backends.get("numba", material=material, threads=1).run_static(
            s, scene=scene.replace(dt_s=dt))
        runs.append({"change": kind, "k": k, **r.outputs(),
                     "bonds_in_order": [int(b) for b in r.events.sort_values("time_s")["bond"]]})
    out = {"runs": runs}
    for key in ("peak_force_kN", "stiffness_kN"):
        x = np.array([r[key] for r in runs])
        out[key] = {"mean": float(x.mean()), "sd": float(x.std(ddof=1)),
                    "range_relative": float((x.max() - x.min()) / x.mean())}
    return out


def compare(geo: Path) -> dict:
    """Numba and the plain script on the packing of ``geo``: the numbers of the table."""
    from shapematters import backends
    from shapematters.backends import esys_plain, load_material
    from shapematters.backends.material import PLACEHOLDER_MATERIAL
    from shapematters.backends.packing_io import read_packing
    from shapematters.backends.scenes import StaticScene

    specimen = read_packing(geo, units="mm")
    material = load_material(PLACEHOLDER_MATERIAL).replace(contact_friction=0.4)
    scene = StaticScene(platen_friction=0.0, **SCENE)
    scene = scene.replace(dt_s=esys_plain.plain_time_step(specimen, material, scene))
    start = time.perf_counter()
    numba = backends.get("numba", material=material, threads=1).run_static(
        specimen, scene=scene)
    numba_s = time.perf_counter() - start
    plain = esys_plain.run_plain_static(
        specimen, numba.provenance["steps"], material=material, scene=scene, geo=geo,
        bond_list_every=scene.record_every, timeout_s=7200)
    ours, theirs = numba.history, plain.history
    first = int(np.argmax(ours["bonds_broken"].to_numpy() > 0))
    rising = (np.arange(len(ours)) < first) & (ours["force_kN"] > 0.05 * numba.peak_force_kN)
    curve = np.abs(theirs["force_kN"][rising] / ours["force_kN"][rising] - 1)
    record_dt = scene.record_every * scene.dt_s
    expected = numba.outputs()
    return {
        "n_particles": specimen.n_particles, "n_bonds": specimen.n_bonds,
        "dt_s": scene.dt_s, "steps": int(numba.provenance["steps"]),
        "stop_reason": numba.provenance["stop_reason"],
        "records": [len(ours), len(theirs)],
        "numba": expected, "plain": plain.outputs,
        "relative_difference": {k: plain.outputs[k] / expected[k] - 1 for k in expected},
        "curve_max_relative_difference_before_first_break": float(curve.max()),
        "curve_records_compared": int(rising.sum()),
        "breaks_numba": sorted((round(t / record_dt, 3), int(b)) for t, b in zip(
            numba.events["time_s"], numba.events["bond"], strict=True)),
        "breaks_plain": sorted((round(t / record_dt, 3), int(b)) for t, b in zip(
            plain.breaks["time_s"], plain.breaks["bond"], strict=True)),
        "numba_wall_s": numba_s, "plain_run_s": plain.run_s,
        "numba_rounding_spread": rounding_spread(specimen, material, scene),
    }


def main() -> dict:
    from shapematters.io import atomic_path

    with tempfile.TemporaryDirectory() as folder:
        out = compare(write_gengeo_disk(Path(folder)))
    out["machine"] = cpu_model()
    print(json.dumps(out, indent=1))
    path = RESULTS / "esys_plain_agreement.json"
    with atomic_path(path) as tmp:
        Path(tmp).write_text(json.dumps(out, indent=1) + "\n", encoding="utf-8")
    return out


if __name__ == "__main__":
    main()
