"""Throughput of the built-in engine (``nox -s bench``): particle-steps and bond-steps per second.

Scenes
    * the D20 x H10 disk packed at about 15 000 particles (``Specimen.from_mesh``),
      bonded, under static platen loading, on 1 thread and on 2;
    * a 15 000-particle FCC block (6 bonds per particle; REFERENCE 4.1's
      "hexagonal block" anchor);
    * scaling: the disk packed at about 2 000, 15 000, 50 000 and 200 000
      particles, cost per particle-step and memory per particle.

When ``backends.available()`` says ESyS-Particle or YADE are usable, their
``measure_throughput(specimen, n_steps)`` runs on the same packing in the same
run and the ratios are printed; their start-up and file exchange are reported
apart from the stepping.  ESyS-Particle is also timed as its users run it, by
the plain script of :mod:`shapematters.backends.esys_plain` with no field
saver (``plain_throughput``: ``sim.run()`` alone), and the ratio against it is
the per-core figure of issue 18: the ESyS run has one worker process (``mpirun
-np 2``: a master and one worker), Numba one thread.  Every engine runs the
same static scene with frictionless platens (ESyS-Particle's walls have no
friction).  The built-in engine uses its defaults (rest length
r1 + r2, the packer's touching bonds); each of its timings is the best of
three (one with ``--quick``), since the machine is shared.  Memory per particle
is the bytes of the engine's state arrays; the process's peak RSS is given too.
Anchors measured on our 2-core machines (REFERENCE 4.1-4.2, one core): ESyS 1.5e6
and YADE 1.1e6 particle-steps/s on a 16 187-particle GenGeo disk;
2.5e5 and 2.1e5 on a 15 000-particle hexagonal block.

The per-core line printed after the external engines (stored as ``per_core``) is
issue 18's ratio: Numba on one thread over each engine on one thread or one worker
process (:data:`PER_CORE`), in the same run on the same packings, with the CPU, the
core count and the load average over the run.  ``--ratios`` stops there (the engines
on the disk and the block, 1 and 2 Numba threads; no scaling in N): it is what
``nox -s bench`` runs.

Results go to ``benchmarks/results/bench_engine.json`` (``bench_engine_quick.json``
with ``--quick``, ``bench_engine_ratios.json`` with ``--ratios``, or the file
``--out`` names).  Run:
``python benchmarks/bench_engine.py [--quick] [--ratios] [--out FILE.json]``.
"""

from __future__ import annotations

import json
import os
import platform
import resource
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _machine import cpu_model  # noqa: E402

ANCHORS = {"esys_disk_particle_steps_per_s": 1.5e6, "yade_disk_particle_steps_per_s": 1.1e6,
           "esys_block_particle_steps_per_s": 2.5e5, "yade_block_particle_steps_per_s": 2.1e5}
RESULTS = Path(__file__).parent / "results"
#: issue 18's targets: Numba on one thread over ESyS-Particle's plain script on one worker,
#: 2 threads over 1, and the engine's state in bytes per particle
TARGETS = {"ratio_over_esys_plain": 10.0, "speedup_2_threads": 1.8, "bytes_per_particle": 600.0}
#: what "per core" means in the ratios: each engine on one thread or one worker process
PER_CORE = ("Numba 1 thread; ESyS-Particle 1 worker process (mpirun -np 2: MPI's master and "
            "one worker), plain script and adapter; YADE 1 thread (-j 1)")


def scene():
    """The static scene every engine runs here: the default one with frictionless platens."""
    from shapematters.backends.scenes import StaticScene

    return StaticScene(platen_friction=0.0)


def disk(particles: int, seed: int = 0):
    """The D20 x H10 disk packed with about ``particles`` particles."""
    import trimesh

    from shapematters.backends.specimen import Specimen

    mesh = trimesh.creation.cylinder(radius=10.0, height=10.0, sections=64)
    across = 18.0 * (particles / 16_000) ** (1.0 / 3.0)  # 18 across gives ~16 000
    return Specimen.from_mesh(mesh, particles_across=across, seed=seed, rest=False,
                              name=f"disk_{particles}", max_particles=400_000)


def fcc_block(particles: int = 15_000, radius_mm: float = 0.25):
    from shapematters.backends.specimen import Specimen

    side = int(round((2 * particles) ** (1.0 / 3.0)))
    grid = np.stack(np.meshgrid(*(np.arange(side),) * 3, indexing="ij"), -1).reshape(-1, 3)
    grid = grid[grid.sum(axis=1) % 2 == 0]
    centres = grid * np.sqrt(2.0) * radius_mm
    return Specimen.from_packing(centres, np.full(len(centres), radius_mm), name="fcc_block")


def measure(engine, specimen, n_steps: int, repeats: int = 1) -> dict:
    """The fastest of ``repeats`` timings (the machine is shared: the best run is the least
    disturbed one)."""
    rows = [engine.measure_throughput(specimen, n_steps=n_steps, scene=scene())
            for _ in range(repeats)]
    row = max(rows, key=lambda r: r["particle_steps_per_s"])
    row["specimen"] = specimen.name
    row["repeats"] = repeats
    return row


def _load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def main(quick: bool = False, steps: int | None = None, repeats: int | None = None,
         sizes: tuple[int, ...] | None = None, scaling_only: bool = False,
         out_name: str | None = None, ratios_only: bool = False) -> dict:
    """Run the benchmark (module doc); ``ratios_only`` stops before the scaling in N."""
    from shapematters import backends

    steps = steps or (300 if quick else 2000)
    repeats = repeats or (1 if quick else 3)
    sizes = sizes or ((2_000, 15_000) if quick else (2_000, 15_000, 50_000, 200_000))
    out = _record(steps, repeats, sizes, quick)
    default = ("bench_engine_quick.json" if quick else
               "bench_engine_scaling.json" if scaling_only else
               "bench_engine_ratios.json" if ratios_only else "bench_engine.json")
    save = _saver(out, RESULTS / (out_name or default))
    reference = disk(15_000) if 15_000 in sizes or not scaling_only else None
    if not scaling_only:
        specimens = (reference, fcc_block())
        one = _numba_runs(out, specimens, steps, repeats, save)
        # external engines on the same packings, same run: ESyS-Particle's plain script first
        status = backends.available()
        out["ratio_numba_over_engine"] = {}
        if status.get("esys", (False, ""))[0]:
            _esys_plain(out, one, specimens, max(100, steps // 4), repeats, save)
        for name in ("esys", "yade"):
            ok, reason = status.get(name, (False, "not registered"))
            if not ok:
                print(f"{name}: not usable here ({reason})")
                continue
            # ESyS's adapter spends a minute starting (one MPI call per particle): one timing
            _adapter(out, one, name, specimens, max(100, steps // 4),
                     1 if name == "esys" else repeats, save)
        _per_core(out)
    if not ratios_only:
        _scaling(out, reference, sizes, steps, repeats, save)
    _summary(out)
    out["peak_rss_bytes"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    out["machine"]["load_average_at_end"] = _load()
    save("all")
    return out


def _record(steps: int, repeats: int, sizes: tuple[int, ...], quick: bool) -> dict:
    """The results record before any timing: settings, machine, anchors."""
    import numba

    from shapematters.backends.packing import PACKING_VERSION

    return {"settings": {"steps": steps, "repeats": repeats, "sizes": list(sizes)},
            "machine": {"cpu": cpu_model(), "cores": os.cpu_count(),
                        "numba_threads_max": numba.config.NUMBA_NUM_THREADS,
                        "python": platform.python_version(), "machine": platform.machine(),
                        "numba": numba.__version__, "packing_version": PACKING_VERSION,
                        "load_average_at_start": _load()},
            "anchors": ANCHORS, "runs": [], "quick": quick,
            "memory_note": "memory_bytes: bytes of the engine's state arrays (particles, bonds, "
                           "contacts); peak_rss_bytes: the benchmark process's peak resident "
                           "set (Python, Numba and every specimen built so far)"}


def _saver(out: dict, out_file: Path):
    """``save(stage)``: write what is measured so far (a long run on a shared machine may be
    cut short), with the stage reached and the wall time since the start."""
    from shapematters.io import write_text_atomic

    t0 = time.perf_counter()

    def save(stage: str) -> None:
        out["complete_up_to"] = stage
        out["wall_time_s"] = time.perf_counter() - t0
        write_text_atomic(out_file, json.dumps(out, indent=1, default=str))

    return save


def _numba_runs(out, specimens, steps: int, repeats: int, save) -> dict:
    """The built-in engine on 1 and 2 threads on each specimen; returns the 1-thread rows."""
    from shapematters import backends

    for threads in (1, 2):
        engine = backends.get("numba", threads=threads)
        for specimen in specimens:
            row = measure(engine, specimen, steps, repeats)
            row["load_average"] = _load()
            out["runs"].append(row)
            print(f"numba {threads} thread(s) {specimen.name}: {row['n_particles']} particles, "
                  f"{row['bonds_per_particle']:.2f} bonds/particle: "
                  f"{row['particle_steps_per_s']:.3g} particle-steps/s, "
                  f"{row['bond_steps_per_s']:.3g} bond-steps/s (load {row['load_average']})",
                  flush=True)
    one = {r["specimen"]: r for r in out["runs"] if r["threads"] == 1}
    two = {r["specimen"]: r for r in out["runs"] if r["threads"] == 2}
    out["speedup_2_threads"] = {k: two[k]["particle_steps_per_s"] / one[k]["particle_steps_per_s"]
                                for k in one}
    reference, block = specimens
    out["ratio_to_esys_anchor"] = {
        "disk": one[reference.name]["particle_steps_per_s"] / ANCHORS[
            "esys_disk_particle_steps_per_s"],
        "block": one[block.name]["particle_steps_per_s"] / ANCHORS[
            "esys_block_particle_steps_per_s"]}
    print("2-thread speed-up:", out["speedup_2_threads"])
    print("ratio to the ESyS anchors (1 core):", out["ratio_to_esys_anchor"])
    save("numba")
    return one


def _adapter(out, one, name: str, specimens, n_steps: int, repeats: int, save) -> None:
    """An external engine through its adapter (``measure_throughput``) on each specimen."""
    from shapematters import backends

    other = backends.get(name)
    for specimen in specimens:
        row = measure(other, specimen, n_steps, repeats)
        row["load_average"] = _load()
        ratio = one[specimen.name]["particle_steps_per_s"] / row["particle_steps_per_s"]
        row["ratio_numba_over_engine"] = ratio
        out["ratio_numba_over_engine"][f"{name}_{specimen.name}"] = ratio
        out["runs"].append(row)
        print(f"{name} {specimen.name}: {row['particle_steps_per_s']:.3g} particle-steps/s "
              f"stepping; start-up {row['startup_s']:.2f} s, file exchange "
              f"{row['file_exchange_s']:.2f} s; numba / {name} = {ratio:.2f}", flush=True)
        save(f"{name}_{specimen.name}")


def _per_core(out) -> None:
    """Issue 18's per-core line: Numba on one thread over each engine on one process, this run."""
    machine = out["machine"]
    load = [r["load_average"][0] for r in out["runs"]]
    ratios = out["ratio_numba_over_engine"]
    out["per_core"] = {"engines": PER_CORE, "cpu": machine["cpu"], "cores": machine["cores"],
                       "load_average_1min": [min(load), max(load)], "ratios": dict(ratios)}
    if not ratios:
        print("per core: no external engine usable here (backends.available())", flush=True)
        return
    split = sorted((key.split("_", 1)[::-1], value) for key, value in ratios.items())
    text = "; ".join(f"{specimen} numba / {engine} {value:.1f}x"
                     for (specimen, engine), value in split)
    print(f"per core ({PER_CORE}), same run, same packings, on {machine['cpu']}, "
          f"{machine['cores']} cores, 1-min load {min(load):.2f}-{max(load):.2f}: {text}",
          flush=True)


def _esys_plain(out, one, specimens, n_steps, repeats, save) -> None:
    """ESyS-Particle by the plain script, no field saver, on the same packings (module doc);
    the fastest of ``repeats`` timings, as for Numba."""
    from shapematters.backends.esys_plain import plain_throughput

    for specimen in specimens:
        rows = [plain_throughput(specimen, n_steps=n_steps, scene=scene())
                for _ in range(repeats)]
        row = max(rows, key=lambda r: r["particle_steps_per_s"])
        row["specimen"] = specimen.name
        row["repeats"] = repeats
        row["load_average"] = _load()
        ratio = one[specimen.name]["particle_steps_per_s"] / row["particle_steps_per_s"]
        row["ratio_numba_over_engine"] = ratio
        out["ratio_numba_over_engine"][f"esys-plain_{specimen.name}"] = ratio
        out["runs"].append(row)
        print(f"esys plain script {specimen.name}: {row['particle_steps_per_s']:.3g} "
              f"particle-steps/s (sim.run() alone); numba / esys plain = {ratio:.2f}", flush=True)
        save(f"esys-plain_{specimen.name}")


def _summary(out) -> None:
    """Issue 18's targets against this run's figures, printed and stored."""
    ratios = out.get("ratio_numba_over_engine", {})
    memory = [r["memory_bytes_per_particle"] for r in out.get("scaling", [])]
    ns = [r["ns_per_particle_step"] for r in out.get("scaling", [])]
    rows = {f"numba 1 thread / esys plain script, {k.split('_', 1)[1]}": (
        v, TARGETS["ratio_over_esys_plain"]) for k, v in ratios.items()
        if k.startswith("esys-plain_")}
    rows.update({f"2 threads / 1, {k}": (v, TARGETS["speedup_2_threads"])
                 for k, v in out.get("speedup_2_threads", {}).items()})
    if memory:
        rows["bytes per particle (largest)"] = (max(memory), TARGETS["bytes_per_particle"])
    out["targets"] = {k: {"measured": v, "target": t,
                          "met": v <= t if k.startswith("bytes") else v >= t}
                      for k, (v, t) in rows.items()}
    if len(ns) > 1:
        out["targets"]["cost per particle-step, largest N / smallest N"] = {
            "measured": ns[-1] / ns[0], "target": None, "met": None}
    for k, v in out["targets"].items():
        verdict = "" if v["met"] is None else ("met" if v["met"] else "NOT met")
        target = "" if v["target"] is None else f" (target {v['target']:g})"
        print(f"target: {k}: {v['measured']:.3g}{target} {verdict}", flush=True)


def _scaling(out, reference, sizes, steps, repeats, save) -> None:
    """Cost per particle-step against N on one thread, and memory per particle."""
    from shapematters import backends

    engine = backends.get("numba", threads=1)
    out["scaling"] = []
    for n in sizes:
        specimen = reference if n == 15_000 else disk(n)
        row = measure(engine, specimen, max(100, steps * 15_000 // max(n, 1) // 2), repeats)
        row["ns_per_particle_step"] = 1e9 / row["particle_steps_per_s"]
        row["ns_per_bond_step"] = 1e9 / row["bond_steps_per_s"]
        row["load_average"] = _load()
        out["scaling"].append(row)
        print(f"scaling {row['n_particles']} particles: "
              f"{row['ns_per_particle_step']:.1f} ns per particle-step, "
              f"{row['ns_per_bond_step']:.1f} ns per bond-step, "
              f"{row['memory_bytes_per_particle']:.0f} bytes per particle", flush=True)
        del specimen
        save(f"scaling_{n}")


def _cli() -> None:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="300 steps, one timing, 2k/15k")
    parser.add_argument("--steps", type=int, help="timed steps per 15 000-particle run")
    parser.add_argument("--repeats", type=int, help="timings per run (the best is kept)")
    parser.add_argument("--sizes", type=int, nargs="+", help="particle counts of the scaling")
    parser.add_argument("--scaling-only", action="store_true",
                        help="only the scaling in N (to bench_engine_scaling.json)")
    parser.add_argument("--ratios", action="store_true",
                        help="only the engines on the disk and the block, with the per-core "
                             "ratios (no scaling in N; to bench_engine_ratios.json)")
    parser.add_argument("--out", help="results file name in benchmarks/results/")
    args = parser.parse_args()
    main(args.quick, args.steps, args.repeats, tuple(args.sizes) if args.sizes else None,
         args.scaling_only, args.out, args.ratios)


if __name__ == "__main__":
    _cli()
