"""``NumbaBackend``: the built-in bonded-particle engine behind the backend protocol.

>>> from shapematters import backends
>>> engine = backends.get("numba", threads=2)
>>> result = engine.run_static(specimen)            # StaticScene defaults
>>> result = engine.run_dynamic(specimen, drop_height_m=1.0)

The engine implements ESyS-Particle's BrittleBeam bond exactly
(:mod:`~shapematters.backends.bpm.bondlaw`), frictional contacts
(:mod:`~shapematters.backends.bpm.contact`), a Verlet list
(:mod:`~shapematters.backends.bpm.neighbours`), leapfrog with rotations and
local damping (:mod:`~shapematters.backends.bpm.integrator`), a guaranteed
stability bound for the time step (:mod:`~shapematters.backends.bpm.timestep`)
and the two scenes (:mod:`~shapematters.backends.bpm.simulation`).  Particle and
bond loops run on ``threads`` threads with deterministic results (the same
bits with 1 or 2 threads).
"""

from __future__ import annotations

import dataclasses
import platform
import time
import warnings

import numba
import numpy as np

from shapematters.backends.bpm import loop as L
from shapematters.backends.bpm import state as S
from shapematters.backends.bpm.simulation import EngineOptions, Simulation
from shapematters.backends.capabilities import Capabilities
from shapematters.backends.material import load_steel
from shapematters.backends.protocol import BaseBackend
from shapematters.backends.scenes import StaticScene
from shapematters.errors import InputError

ENGINE_VERSION = "1.0"
#: With ``threads=None``, packings smaller than this run on one thread: the per-step parallel
#: region costs more than it saves there, and on a loaded machine every step waits for a
#: descheduled thread (measured: a 141-particle disk's static run took 352 s on 2 threads
#: under a load of 8 and 2.1 s on 1).  Larger packings use Numba's current thread count.
PARALLEL_MIN_PARTICLES = 10_000


class NumbaBackend(BaseBackend):
    """The built-in Numba bonded-particle engine.

    Parameters
    ----------
    material : Material or name, optional
        Default ``data/materials.toml``'s placeholder siltstone.
    seed : int
        Recorded in the provenance (the engine itself draws no random numbers).
    threads : int, optional
        Threads for the particle and bond loops (default: one below
        :data:`PARALLEL_MIN_PARTICLES` particles, else Numba's current setting).
        Results do not depend on it.
    rest_length : "sum_of_radii" or "initial_distance"
        Bond rest length: ESyS-Particle's r1 + r2 (default, the paper's law) or the
        initial distance (stress-free bonds for packings whose bonded pairs do not
        touch); see :class:`~shapematters.backends.bpm.simulation.EngineOptions`.
    ball_contact : "linear" or "hertz"
        SILC ball-particle law (default linear, as ESyS-Particle's sphere body).
    check_time_step : bool
        Refuse a time step above the stability bound (default); False only for the
        stability study.
    """

    name = "numba"
    version = f"{ENGINE_VERSION} (numba {numba.__version__})"
    capabilities = Capabilities(modes=("static", "dynamic"), bond_law="brittle_beam",
                                frictional_platens=True)

    def __init__(self, material=None, seed: int = 0, threads: int | None = None,
                 rest_length: str = "sum_of_radii", ball_contact: str = "linear",
                 skin_fraction: float | None = None, chunk_steps: int | None = None,
                 check_time_step: bool = True) -> None:
        super().__init__(material=material, seed=seed)
        if threads is not None:
            if not (isinstance(threads, (int, np.integer)) and
                    1 <= threads <= numba.config.NUMBA_NUM_THREADS):
                raise InputError(f"threads must be an integer from 1 to "
                                 f"{numba.config.NUMBA_NUM_THREADS} (this machine), got "
                                 f"{threads!r}")
            threads = int(threads)
        self.threads = threads
        kwargs = {"rest_length": rest_length, "ball_contact": ball_contact,
                  "check_time_step": bool(check_time_step)}
        if skin_fraction is not None:
            kwargs["skin_fraction"] = skin_fraction
        if chunk_steps is not None:
            kwargs["chunk_steps"] = chunk_steps
        self.options = EngineOptions(**kwargs)

    def numeric_options(self) -> dict:
        """The engine options that change numbers (``chunk_steps`` and ``threads`` do not)."""
        options = dataclasses.asdict(self.options)
        options.pop("chunk_steps")
        return options

    # ------------------------------------------------------------------ hooks
    def _run_static(self, specimen, scene, material, seed):
        return self._run("static", specimen, scene, material, seed)

    def _run_dynamic(self, specimen, scene, material, seed):
        return self._run("dynamic", specimen, scene, material, seed)

    def _run(self, mode, specimen, scene, material, seed):
        _check_packing(specimen)
        requested = self.threads
        if requested is None and specimen.n_particles < PARALLEL_MIN_PARTICLES:
            requested = 1
        with _threads(requested) as threads:
            sim = self._simulation(mode, specimen, scene, material, threads)
            sim.run()
        result = sim.result(mode, self.name, self.version,
                            self._provenance(mode, sim, specimen, scene, material, seed, threads))
        if result.provenance["stop_reason"] == "max_steps":
            warnings.warn(f"{mode} run of {specimen.name!r} stopped at max_steps={sim.max_steps} "
                          "before its stop rule: raise max_steps (or the platen speed)",
                          RuntimeLimitWarning, stacklevel=4)
        return result

    def _simulation(self, mode, specimen, scene, material, threads):
        scaling = scene.density_scaling if mode == "static" else 1.0
        sim = Simulation(specimen, material, self.options, density_scaling=scaling)
        if mode == "static":
            sim.setup_static(scene)
        else:
            sim.setup_dynamic(scene, load_steel())
        return sim

    def _provenance(self, mode, sim, specimen, scene, material, seed, threads) -> dict:
        prov = {"backend": self.name, "version": self.version, "mode": mode, "seed": int(seed),
                "steps": int(sim.step), "dt_s": float(sim.par[S.DT]),
                "dt_critical_s": float(sim.dt_crit),
                "dt_limited_by": sim.dt_info.get("limiting_dof", ""),
                "wall_time_s": float(sim.wall_time_s), "threads": int(threads),
                "stop_reason": _stop_reason(sim), "neighbour_rebuilds": int(
                    sim.track[L.T_REBUILDS]),
                "numba_version": numba.__version__, "numpy_version": np.__version__,
                "python": platform.python_version(), "machine": platform.machine()}
        prov.update({f"engine_{k}": v for k, v in dataclasses.asdict(self.options).items()})
        for key, value in dataclasses.asdict(scene).items():
            prov[f"scene_{key}"] = ",".join(value) if isinstance(value, tuple) else value
        for key, value in material.as_dict().items():
            prov[f"material_{key}"] = value
        if mode == "dynamic":
            steel = load_steel()
            prov.update({f"steel_{k}": v for k, v in dataclasses.asdict(steel).items()})
            prov["ball_mass_kg"] = float(sim.ball_mass)
            prov["impact_velocity_m_s"] = float(scene.impact_velocity_m_s)
        prov.update(specimen.describe())
        prov["n_particles"] = int(specimen.n_particles)
        prov["n_bonds"] = int(specimen.n_bonds)
        return prov

    # ------------------------------------------------------------------ benchmark
    def measure_throughput(self, specimen, n_steps: int = 2000, warmup_steps: int = 50,
                           scene: StaticScene | None = None) -> dict:
        """Particle-steps and bond-steps per second of the static scene on ``specimen``.

        Compiles and warms up with ``warmup_steps``, then times ``n_steps``
        steps of platen loading (no stop rule, one history row per 1000 steps,
        no snapshots).  The same method exists on the external adapters so the
        benchmark compares engines on the same packing.
        """
        specimen = self._check_specimen(specimen)
        _check_packing(specimen)
        scene = (scene or StaticScene()).replace(record_every=1000, snapshot_labels=(),
                                                 max_steps=n_steps + warmup_steps + 1)
        with _threads(self.threads) as threads:
            sim = self._simulation("static", specimen, scene, self.material, threads)
            sim.run(max_steps=warmup_steps, stop_rules=False)
            start = time.perf_counter()
            sim.run(max_steps=warmup_steps + n_steps, stop_rules=False)
            wall = time.perf_counter() - start
        n, m = specimen.n_particles, specimen.n_bonds
        memory = S.nbytes(sim.P, sim.B, sim.C)
        return {"backend": self.name, "version": self.version, "threads": threads,
                "n_particles": n, "n_bonds": m, "bonds_per_particle": m / n,
                "n_steps": n_steps, "wall_time_s": wall,
                "particle_steps_per_s": n * n_steps / wall, "bond_steps_per_s": m * n_steps / wall,
                "seconds_per_step": wall / n_steps, "memory_bytes": memory,
                "memory_bytes_per_particle": memory / n, "dt_s": float(sim.par[S.DT]),
                "contact_pairs": int(len(sim.C.i))}


class RuntimeLimitWarning(UserWarning):
    """A run hit max_steps before its stop rule: the result may miss the peak."""


def _check_packing(specimen) -> None:
    """One-line InputError for a packing that cannot be simulated (checked before any work)."""
    name = specimen.name
    if not (np.isfinite(specimen.centres_m).all() and np.isfinite(specimen.radii_m).all()):
        raise InputError(f"specimen {name!r}: the packing has NaN or infinite centres or radii; "
                         "rebuild it with Specimen.from_mesh or from_packing")
    if (specimen.radii_m <= 0).any():
        raise InputError(f"specimen {name!r}: every particle radius must be > 0")
    bonds = specimen.bonds
    if len(bonds) and (bonds.min() < 0 or bonds.max() >= specimen.n_particles):
        raise InputError(f"specimen {name!r}: bond list refers to particles outside the packing")
    d = np.linalg.norm(specimen.centres_m[bonds[:, 1]] - specimen.centres_m[bonds[:, 0]], axis=1)
    if len(d) and not (d > 0).all():
        raise InputError(f"specimen {name!r}: a bond joins two particles at the same centre")


def _stop_reason(sim) -> str:
    if sim.status == S.STATUS_DONE:
        if sim.flag[S.MODE] == 0:
            h = sim.hist[sim.n_rec - 1]
            closed = h[L.H_TOP_TRAVEL] - h[L.H_BOTTOM_TRAVEL]
            return "max_strain" if closed >= sim.par[S.STOP_DISPLACEMENT] else "force_drop"
        t = sim.step * sim.par[S.DT]
        return "duration" if t >= sim.par[S.DURATION] else "ball_rebound"
    return "max_steps"


class _threads:
    """Context manager: run with ``n`` Numba threads, restore the setting afterwards."""

    def __init__(self, n: int | None):
        self.n = n

    def __enter__(self) -> int:
        self.previous = numba.get_num_threads()
        if self.n is not None:
            numba.set_num_threads(self.n)
        return numba.get_num_threads()

    def __exit__(self, *exc) -> None:
        numba.set_num_threads(self.previous)
