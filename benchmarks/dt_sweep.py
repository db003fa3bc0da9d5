"""Time-step sweep: how conservative is the critical-step bound, and what dt_safety to use.

``timestep.critical_time_step`` is a block-Gershgorin upper bound on the largest
eigenfrequency of the packing (translation and rotation blocks of every bond,
contact and wall spring), so ``dt_crit = 2 / omega_bound`` is a guaranteed
stability limit and the true limit is larger.  For a sequence of factors
f = dt / dt_crit this script runs the static scene on the library's reference
disk rock_019 and an irregular rock rock_004 (the campaign's resolution, 12
particles across, seed 0) and reports whether the run stayed stable, F_f and
K_a, and their change relative to the smallest factor.  Factors above 1 are run
by setting the step directly on the simulation (the public API refuses them);
they locate the true limit.

Table: ``benchmarks/results/dt_sweep.csv``.  ``--elastic SPECIMEN_FILE`` runs only the
cheap probe of the true limit (:func:`elastic_limit`, ``dt_elastic_limit.json``).
Run: ``python benchmarks/dt_sweep.py [particles_across [specimen ...]]`` (minutes on one
core).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pandas as pd

FACTORS = (0.2, 0.5, 1.0, 1.4, 2.0, 0.35, 0.7)
SPECIMENS = ("rock_019", "rock_004")
RESULTS = Path(__file__).parent / "results"


def run(engine, specimen, factor: float) -> dict:
    """One static run at dt = factor * dt_crit; the row of the table."""
    from shapematters.backends.bpm import state as S
    from shapematters.backends.scenes import StaticScene
    from shapematters.errors import StabilityError

    scene = StaticScene()
    sim = engine._simulation("static", specimen, scene, engine.material, 1)
    sim.par[S.DT] = factor * sim.dt_crit
    start = time.perf_counter()
    row = {"specimen": specimen.name, "n_particles": specimen.n_particles,
           "dt_factor": factor, "dt_s": float(sim.par[S.DT]), "dt_crit_s": float(sim.dt_crit)}
    try:
        sim.run()
    except StabilityError as exc:
        row.update(stable=False, error=str(exc), wall_time_s=time.perf_counter() - start)
        return row
    result = sim.result("static", engine.name, engine.version,
                        engine._provenance("static", sim, specimen, scene, engine.material, 0, 1))
    row.update(stable=True, peak_force_kN=result.peak_force_kN,
               stiffness_kN=result.stiffness_kN, modulus_GPa=result.modulus_GPa,
               steps=int(sim.step), wall_time_s=time.perf_counter() - start,
               energy_ratio_max=float(sim.track[11]),
               force_imbalance=result.quality.get("force_imbalance"))
    return row


def elastic_limit(specimen, factors=(0.5, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0), steps=2000,
                  rest_length="initial_distance") -> list[dict]:
    """Undamped, randomly agitated bonded packing (no platens): is dt = f dt_crit stable?

    The cheap probe of the true limit: velocities and spins of 1e-3 m/s and
    1e-3 / r rad/s (seed 0), ``steps`` steps, stable when the run does not blow up
    (energy below twice its start, no bond broken).  ``energy_growth`` is reported
    too; below the limit it is the O((omega dt)^2) error of the synchronised-velocity
    energy estimate, not a growth (measured on a 2 400-particle disk: 1.18 at
    0.5 dt_crit, 1.53 at 1.0, 1.75 at 1.25, blow-up from 1.5 dt_crit on).
    """
    import numpy as np

    from shapematters import backends
    from shapematters.backends.bpm import loop as L
    from shapematters.backends.bpm import state as S
    from shapematters.backends.scenes import StaticScene
    from shapematters.errors import StabilityError

    engine = backends.get("numba", threads=1, rest_length=rest_length)
    rows = []
    for factor in factors:
        sim = engine._simulation("static", specimen, StaticScene(record_every=10,
                                 snapshot_labels=(), max_steps=10**7), engine.material, 1)
        sim.flag[S.HAS_TOP] = 0
        sim.flag[S.HAS_BOT] = 0
        sim.par[S.DAMPING] = 0.0
        sim.par[S.PLATEN_SPEED] = 0.0
        rng = np.random.default_rng(0)
        sim.P.vel[:] = 1e-3 * rng.normal(size=sim.P.vel.shape)
        sim.P.angvel[:] = 1e-3 / specimen.mean_radius_m * rng.normal(size=sim.P.angvel.shape)
        sim.par[S.DT] = factor * sim.dt_crit
        sim.hist = np.zeros((steps // 10 + 2, L.N_HIST))
        try:
            sim.run(max_steps=steps, stop_rules=False)
            h = sim.hist[: sim.n_rec]
            energy = h[:, 5] + h[:, 6]
            growth = float(energy.max() / energy[0])
            stable = bool(growth < 2.0 and h[:, 7].max() == 0)
        except StabilityError:
            growth, stable = float("inf"), False
        rows.append({"specimen": specimen.name, "n_particles": specimen.n_particles,
                     "dt_factor": factor, "energy_growth": growth, "stable": stable})
        print(rows[-1], flush=True)
    return rows


def main(particles_across: float = 12.0, names=SPECIMENS) -> pd.DataFrame:
    sys.path.insert(0, str(Path(__file__).parent))
    from platen_speed import specimens

    from shapematters import backends
    from shapematters.io import atomic_path

    engine = backends.get("numba", threads=1)
    rows = []
    for specimen in specimens(particles_across, names):
        for factor in FACTORS:
            rows.append(run(engine, specimen, factor))
            print({k: v for k, v in rows[-1].items() if k != "error"}, flush=True)
    table = pd.DataFrame(rows)
    for name, group in table.groupby("specimen"):
        ref = group.loc[group.dt_factor.idxmin()]
        sel = table.specimen == name
        for col in ("peak_force_kN", "stiffness_kN"):
            table.loc[sel, f"{col}_change"] = table.loc[sel, col] / ref[col] - 1.0
    print(table.drop(columns=["error"], errors="ignore").to_string())
    with atomic_path(RESULTS / "dt_sweep.csv") as tmp:
        table.to_csv(tmp, index=False)
    return table


if __name__ == "__main__":
    if len(sys.argv) > 2 and sys.argv[1] == "--elastic":
        import json

        from shapematters.backends.specimen import Specimen
        from shapematters.io import write_text_atomic

        probe = elastic_limit(Specimen.load(sys.argv[2]))
        write_text_atomic(RESULTS / "dt_elastic_limit.json", json.dumps(probe, indent=1))
        sys.exit(0)
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 12.0,
         tuple(sys.argv[2:]) if len(sys.argv) > 2 else SPECIMENS)
