"""The default platen speed: the fastest at which F_f changes by less than 2 % when it is halved.

The paper loaded at 1 mm/s (~1e6 steps per test).  For a sequence of speeds
v, v/2, v/4, ... this script runs the static scene on the library's reference disk
rock_019 and two irregular rocks (rock_004, rock_011), packed at the campaign's
resolution (12 particles across by default) with the campaign's seed and reports F_f(v) and
``|F_f(v) - F_f(v/2)| / F_f(v/2)``; the default is the fastest speed whose
change is below 2 % on every specimen.  Table: ``benchmarks/results/platen_speed.csv``.

Run: ``python benchmarks/platen_speed.py [particles_across]`` (minutes on one core).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

SPEEDS_M_S = (0.2, 0.1, 0.05, 0.025)
#: The paper's damage-figure specimens: the reference disk and two irregular rocks.
SPECIMENS = ("rock_019", "rock_004", "rock_011")
TOLERANCE = 0.02
RESULTS = Path(__file__).parent / "results"


def specimens(particles_across: float, names=SPECIMENS):
    """The library's disk and two rocks, packed as a campaign packs them (same seed, rest=False)."""
    import tempfile

    from shapematters.backends.specimen import Specimen
    from shapematters.descriptors.library import build_library

    library = Path(tempfile.gettempdir()) / "shapematters-platen-speed-library"
    build_library(library, progress=None)  # reuses the STLs when they are already there
    return [Specimen.from_mesh(library / f"{name}.stl", particles_across=particles_across,
                               seed=0, rest=False, name=name) for name in names]


def main(particles_across: float = 12.0) -> pd.DataFrame:
    from shapematters import backends
    from shapematters.backends.reduction import peak_force
    from shapematters.io import atomic_path

    engine = backends.get("numba", threads=1)
    rows = []
    for specimen in specimens(particles_across):
        for speed in SPEEDS_M_S:
            result = engine.run_static(specimen, platen_speed_m_s=speed)
            rows.append({"specimen": specimen.name, "n_particles": specimen.n_particles,
                         "platen_speed_m_s": speed, "peak_force_kN": result.peak_force_kN,
                         "stiffness_kN": result.stiffness_kN, "steps": result.provenance["steps"],
                         "wall_time_s": result.provenance["wall_time_s"],
                         "force_imbalance": result.quality["force_imbalance"],
                         # F_f is the first crack (backends/reduction.py); also the largest force
                         "max_force_kN": peak_force(result.history["force_kN"].to_numpy())[0]})
            print(rows[-1], flush=True)
    table = pd.DataFrame(rows)
    for column, label in (("peak_force_kN", "change_when_halved"),
                          ("max_force_kN", "max_force_change_when_halved")):
        table[label] = np.nan
        for name, group in table.groupby("specimen"):
            f = group.set_index("platen_speed_m_s")[column]
            for speed in f.index:
                if speed / 2 in f.index:
                    table.loc[(table.specimen == name) & (table.platen_speed_m_s == speed),
                              label] = abs(f[speed] - f[speed / 2]) / f[speed / 2]
    ok = table.groupby("platen_speed_m_s")["change_when_halved"].max() < TOLERANCE
    fastest = max((s for s, good in ok.items() if good), default=None)
    print(table.to_string())
    print(f"fastest speed with F_f change < {TOLERANCE:.0%} on every specimen: {fastest} m/s")
    with atomic_path(RESULTS / "platen_speed.csv") as tmp:
        table.to_csv(tmp, index=False)
    return table


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 12.0)
