"""Where a step of the built-in engine spends its time, kernel by kernel (one thread).

Runs the static throughput scene on a packing and times each kernel of the
engine list (:mod:`~shapematters.backends.bpm.loop`) called one by one from
Python, with the process CPU time (``time.process_time``: on a shared machine
it counts only the time this process ran), the best of ``--reps`` rounds of
``--steps`` steps.  Recorded steps are timed apart (``--record-every`` of the
scene: energies, the history row and the bond-strain snapshots).

``python benchmarks/profile_engine.py [--particles 15000] [--specimen FILE.npz]``
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _machine import cpu_model  # noqa: E402


def _specimen(args):
    from shapematters.backends.specimen import Specimen

    if args.specimen:
        return Specimen.load(args.specimen)
    from bench_engine import disk

    return disk(args.particles)


def profile(specimen, steps: int = 200, reps: int = 5) -> dict:
    """ns per particle-step of each kernel, best of ``reps`` rounds of ``steps`` steps."""
    import numba

    from shapematters import backends
    from shapematters.backends.bpm import bodies, breaks, forces, integrator, neighbours
    from shapematters.backends.bpm import state as S
    from shapematters.backends.scenes import StaticScene

    numba.set_num_threads(1)
    engine = backends.get("numba", threads=1)
    scene = StaticScene().replace(snapshot_labels=(), max_steps=10**9)
    sim = engine._simulation("static", specimen, scene, engine.material, 1)
    sim.run(max_steps=50, stop_rules=False)
    P, C, body, par, flag = sim.P, sim.C, sim.body, sim.par, sim.flag
    dt, gamma = par[S.DT], par[S.DAMPING]
    kernels = {
        "bonds and contacts": lambda rec: forces.interaction_forces(P, sim.B, C, par, flag, rec),
        "broken bonds": lambda rec: breaks.apply_breaks(P, sim.B, par, flag, sim.step),
        "walls": lambda rec: bodies.walls_and_ball(P, C, body, par, flag),
        "integrate": lambda rec: integrator.gather_and_integrate(P, sim.B, C, dt, gamma, rec),
    }
    best = {name: np.inf for name in kernels}
    for _ in range(reps):
        spent = dict.fromkeys(kernels, 0.0)
        for _ in range(steps):
            for name, kernel in kernels.items():
                t0 = time.process_time()
                kernel(False)
                spent[name] += time.process_time() - t0
            bodies.move_platen(body, par, sim.step, dt)
            sim.step += 1
        for name in kernels:
            best[name] = min(best[name], spent[name])
    n = specimen.n_particles
    out = {name: 1e9 * t / (steps * n) for name, t in best.items()}
    t0 = time.process_time()
    for _ in range(3):
        neighbours.rebuild(P, sim.B, C, body, par, flag)
    out["neighbour rebuild (each, ms)"] = 1e3 * (time.process_time() - t0) / 3
    # the whole loop, with and without recorded steps (history row every 50 steps)
    for label, every in (("whole step, no records", 10**9), ("whole step, record every 50", 50)):
        flag[S.RECORD_EVERY] = every
        times = []
        for _ in range(reps):
            s0 = sim.step
            t0 = time.process_time()
            sim.run(max_steps=s0 + steps, stop_rules=False)
            times.append(time.process_time() - t0)
        out[label] = 1e9 * min(times) / (steps * n)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=15_000,
                        help="particles of the bench's D20 x H10 disk")
    parser.add_argument("--specimen", help="a saved Specimen (.npz) instead of the disk")
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--reps", type=int, default=5)
    args = parser.parse_args()
    specimen = _specimen(args)
    print(f"{specimen.name}: {specimen.n_particles} particles, {specimen.n_bonds} bonds "
          f"({specimen.n_bonds / specimen.n_particles:.2f} per particle); {cpu_model()}; "
          f"process CPU time, best of {args.reps} x {args.steps} steps")
    for name, value in profile(specimen, args.steps, args.reps).items():
        unit = "" if "ms" in name else " ns/particle-step"
        print(f"  {name:32s} {value:8.2f}{unit}")


if __name__ == "__main__":
    main()
