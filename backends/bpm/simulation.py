"""The two loading scenes on the built-in engine: set-up, run, and the Result.

Static (:class:`~shapematters.backends.scenes.StaticScene`)
    Two rigid platens (Coulomb friction ``platen_friction``) touch the lowest and
    highest particle.  The
    bottom one is fixed, the top one moves down with its speed ramped linearly
    from 0 to ``platen_speed_m_s`` over ``ramp_time_fraction`` of the time needed
    to travel ``ramp_strain * h0``.  Local damping ``local_damping`` and density
    scaling ``density_scaling`` (masses and inertias times the factor) apply.
    The measured force is the mean of the two platen forces.  The run stops at
    failure (:func:`~shapematters.backends.reduction.failure_index`: the force
    below ``stop_fraction`` of the running peak for three consecutive records
    while at least ``stop_min_broken_fraction`` of the bonds broke after that
    peak; a drop without breakage is a fragment tipping or sliding between the
    platens), when the platens have closed by ``max_strain * h0``, or after
    ``max_steps``.

Dynamic (:class:`~shapematters.backends.scenes.DynamicScene`, SILC)
    A rigid steel sphere of diameter ``ball_diameter_m`` starts touching the
    highest particle from straight above, moving down at
    ``v0 = sqrt(2 g drop_height_m)``.  The specimen rests on the end of the
    rod, a frictionless wall at the lowest particle: rigid, or (default) a
    dashpot of impedance Z = rho c A, i.e. the rod end moves down at F / Z.  The
    rod force is the measured force.  The ball-particle contact is the linear
    spring of the walls (ESyS-Particle's sphere body), or Hertz with
    ``ball_contact="hertz"``; a ball reaching the rod meets it with a
    steel-steel Hertz contact.  No damping, no density scaling, no gravity (its
    work over the millisecond of an impact is negligible).  The run lasts
    ``duration_s`` or, when that is None, until the ball has touched and then
    left the specimen moving up, at most ``max_duration_s``.

Both scenes record a history row every ``record_every`` steps, the bond-break
events, and bond-strain snapshots at the scene's ``snapshot_labels``:
``"preNN"`` (the first record on the rising branch at which the force reached
NN % of F_f; taken from snapshots stored at every 2 % rise of the force, so
within 2 % of the level), ``"peak"``, ``"postNN"`` (first record after the
peak with the force down to NN % of it) and ``"end"``.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings

import numpy as np
import pandas as pd

from shapematters.backends.bpm import loop as L
from shapematters.backends.bpm import state as S
from shapematters.backends.bpm.bondlaw import (
    REST_LENGTHS,
    bond_break_strain,
    brittle_beam_constants,
    contact_stiffness,
    hertz_modulus,
    wall_stiffness,
)
from shapematters.backends.bpm.breaks import bond_strains
from shapematters.backends.bpm.contact import HERTZ, LINEAR, hertz_constant, hertz_impact
from shapematters.backends.bpm.neighbours import morton_order, rebuild
from shapematters.backends.bpm.timestep import critical_time_step
from shapematters.backends.reduction import failure_min_broken
from shapematters.backends.result import Result
from shapematters.errors import InputError, SetupError, StabilityError
from shapematters.interrupts import deferred_signals
from shapematters.units import KN, MM

#: Relative rise of the force between two stored "pre" snapshots.
SNAPSHOT_STEP = 0.02
#: Verlet skin as a fraction of the mean particle radius.
DEFAULT_SKIN_FRACTION = 0.3
#: Energy growth (system energy / energy put in) that counts as a blow-up.
RUNAWAY_RATIO = 2.0
#: A bonded pair's pre-strain above this fraction of the break strain is reported.
PRESTRAIN_WARNING = 0.1


class PrestressWarning(UserWarning):
    """Bonded pairs do not touch: with ESyS's rest length r1 + r2 the bonds start stressed."""


@dataclasses.dataclass(frozen=True)
class EngineOptions:
    """Options of the built-in engine that are not scene or material parameters.

    rest_length : "sum_of_radii" (ESyS-Particle's BrittleBeam: r0 = r1 + r2, so
        bonded pairs that do not touch start stressed) or "initial_distance"
        (r0 = |x2 - x1| at bond creation: stress free).
    ball_contact : "linear" (ESyS's sphere body: k = wall_stiffness) or "hertz".
    skin_fraction : Verlet skin / mean radius.
    chunk_steps : steps per call into the compiled loop.
    check_time_step : refuse a time step above the stability bound (default).  False
        only in the stability study (``shapematters study``), which maps where runs above
        the bound really go unstable.
    """

    rest_length: str = "sum_of_radii"
    ball_contact: str = "linear"
    skin_fraction: float = DEFAULT_SKIN_FRACTION
    chunk_steps: int = 50_000
    check_time_step: bool = True

    def __post_init__(self) -> None:
        if self.rest_length not in REST_LENGTHS:
            raise InputError(f"rest_length must be one of {', '.join(REST_LENGTHS)}, "
                             f"got {self.rest_length!r}")
        if self.ball_contact not in ("linear", "hertz"):
            raise InputError(f"ball_contact must be 'linear' or 'hertz', got {self.ball_contact!r}")
        if not (0.0 < self.skin_fraction <= 2.0):
            raise InputError(f"skin_fraction must be in (0, 2], got {self.skin_fraction!r}")
        if not (isinstance(self.chunk_steps, int) and self.chunk_steps > 0):
            raise InputError(f"chunk_steps must be a positive integer, got {self.chunk_steps!r}")


def parse_snapshot_labels(labels) -> tuple[list[float], list[float], bool, bool]:
    """(pre fractions, post fractions, wants peak, wants end) of snapshot labels."""
    pre, post, peak, end = [], [], False, False
    for label in labels:
        if label == "peak":
            peak = True
        elif label == "end":
            end = True
        elif label[:3] in ("pre", "pos") and label.removeprefix("pre").removeprefix(
                "post").isdigit():
            value = int(label.removeprefix("pre").removeprefix("post")) / 100.0
            if not 0.0 < value < 1.0:
                raise InputError(f"snapshot label {label!r}: the percentage must be 1-99")
            (pre if label.startswith("pre") else post).append(value)
        else:
            raise InputError(f"unknown snapshot label {label!r}; use 'preNN', 'peak', "
                             "'postNN' or 'end' (NN a percentage of the peak force)")
    return pre, post, peak, end


def choose_time_step(scene, dt_crit: float, info: dict, specimen_name: str,
                     enforce: bool = True) -> float:
    """The time step of a run, the one rule of every engine.

    ``scene.dt_s`` when given (refused above the stability limit ``dt_crit``), else
    ``scene.dt_safety * dt_crit`` (a safety factor above 1 is refused).  ``enforce=False``
    lifts the refusal: only the stability study does that, to map where the bound's
    safety margin really ends (``EngineOptions.check_time_step``).
    """
    if scene.dt_s is not None:
        if enforce and scene.dt_s > dt_crit:
            raise SetupError(
                f"dt_s = {scene.dt_s:.4g} s is above the stability limit {dt_crit:.4g} s "
                f"of specimen {specimen_name!r} (set by the stiffest particle, "
                f"{info.get('limiting_dof', '?')}); use dt_s <= {dt_crit:.4g} or leave "
                "dt_s unset to get dt_safety x the limit")
        return float(scene.dt_s)
    if enforce and scene.dt_safety > 1.0:
        raise SetupError(
            f"dt_safety = {scene.dt_safety} would step above the stability limit "
            f"{dt_crit:.4g} s; use dt_safety <= 1 (0.2-0.5 is usual)")
    return scene.dt_safety * dt_crit


def stable_time_step(specimen, material, mode: str, scene) -> tuple[float, float, dict]:
    """(dt, dt_crit, info) of a run of ``specimen`` in ``scene``, for every engine.

    ``dt_crit`` is the built-in engine's guaranteed bound
    (:mod:`~shapematters.backends.bpm.timestep`) on the packing's initial state: its
    bonds, the unbonded neighbours within the Verlet skin, and the platens or the ball and
    rod (linear ball contact, as ESyS-Particle's sphere body); masses carry the scene's
    density scaling (static only).  ``dt`` follows :func:`choose_time_step`.  The external
    adapters step with it too, so the time step has one definition across engines.
    """
    from shapematters.backends.material import load_steel

    scaling = scene.density_scaling if mode == "static" else 1.0
    sim = Simulation(specimen, material, EngineOptions(), density_scaling=scaling)
    if mode == "static":
        sim.setup_static(scene)
    else:
        sim.setup_dynamic(scene, load_steel())
    return float(sim.par[S.DT]), float(sim.dt_crit), dict(sim.dt_info)


class Simulation:
    """One run of one specimen on the built-in engine (internal; use NumbaBackend)."""

    def __init__(self, specimen, material, options: EngineOptions,
                 density_scaling: float = 1.0):
        self.specimen = specimen
        self.material = material
        self.options = options
        centres = specimen.centres_m
        radii = specimen.radii_m
        r_mean = float(radii.mean())
        self.order = morton_order(centres, 2.0 * r_mean)  # internal k <- specimen order[k]
        inverse = np.empty_like(self.order)
        inverse[self.order] = np.arange(len(self.order))
        pos = np.ascontiguousarray(centres[self.order])
        radius = np.ascontiguousarray(radii[self.order])
        n = len(radius)
        mass = material.density_kg_m3 * density_scaling * 4.0 / 3.0 * math.pi * radius**3
        inertia = 0.4 * mass * radius**2
        self.P = S.make_particles(pos, radius, 1.0 / mass, 1.0 / inertia)
        nblk = len(self.P.block_start) - 1
        self.mass = mass
        # bonds: particle 1 is the specimen's first column (ESyS's interaction order);
        # sorted by their lower internal index for locality
        first = inverse[specimen.bonds[:, 0]]
        second = inverse[specimen.bonds[:, 1]]
        self.bond_order = np.lexsort((np.maximum(first, second), np.minimum(first, second)))
        bi = np.ascontiguousarray(first[self.bond_order])
        bj = np.ascontiguousarray(second[self.bond_order])
        d0 = np.ascontiguousarray(pos[bj] - pos[bi])
        length = np.linalg.norm(d0, axis=1)
        touching = radius[bi] + radius[bj]
        rest = touching.copy() if options.rest_length == "sum_of_radii" else length.copy()
        self.B = S.make_bonds(self.P, bi, bj)
        self.initial_bonds = (bi, bj, d0, rest)  # key order, for the set-up's time step
        self.prestrain = (length - rest) / rest
        self.break_strain = bond_break_strain(material)
        self.body = np.zeros(S.N_BODY)
        self.par = np.zeros(S.N_PAR)
        self.flag = np.zeros(S.N_FLAG, dtype=np.int64)
        self.track = np.zeros(L.N_TRACK)
        self.track[L.T_E_START] = -1.0
        g = material.bond_shear_modulus_Pa
        self.par[S.E_BOND] = material.bond_youngs_modulus_Pa
        self.par[S.G_BOND] = g
        self.par[S.TENSILE] = material.bond_cohesion_Pa / material.bond_tan_friction_angle
        self.par[S.COHESION] = material.bond_cohesion_Pa
        kn1, ks1 = contact_stiffness(material, 0.5, 0.5)  # per unit r1 + r2
        self.par[S.KN_CONTACT] = kn1
        self.par[S.KS_CONTACT] = ks1
        self.par[S.MU] = material.contact_friction
        self.par[S.MU_STATIC] = material.static_friction
        self.par[S.WALL_K] = float(wall_stiffness(material, 1.0))
        self.par[S.SKIN] = options.skin_fraction * r_mean
        self.par[S.RUNAWAY] = RUNAWAY_RATIO
        self.par[S.SNAP_STEP] = SNAPSHOT_STEP
        self.flag[S.WALL_LAW] = LINEAR
        self.flag[S.STOP_RULES] = 1
        self.flag[S.REST_MODE] = REST_LENGTHS.index(options.rest_length)
        self.C = S.empty_contacts(n, nblk)
        self.step = 0
        self.n_rec = 0
        self.hist = np.zeros((0, L.N_HIST))
        self.dt_info: dict = {}
        self.snapshot_spec = ([], [], False, False)
        self.wall_time_s = 0.0
        self.status = S.STATUS_RUNNING

    # ------------------------------------------------------------------ set-up
    def _stiffness(self):
        return brittle_beam_constants(np.linalg.norm(self.initial_bonds[2], axis=1),
                                      self.material)

    def setup_static(self, scene):
        sp = self.specimen
        z = self.P.pos[:, 2]
        r = self.P.radius
        h0 = sp.h0_mm * MM
        self.flag[S.MODE] = 0
        self.flag[S.HAS_TOP] = 1
        self.flag[S.HAS_BOT] = 1
        self.flag[S.RECORD_EVERY] = scene.record_every
        self.body[S.TOP_Z] = float((z + r).max())
        self.body[S.BOT_Z] = float((z - r).min())
        self.track[L.T_TOP0] = self.body[S.TOP_Z]
        self.track[L.T_BOT0] = self.body[S.BOT_Z]
        self.par[S.DAMPING] = scene.local_damping
        self.par[S.PLATEN_SPEED] = scene.platen_speed_m_s
        self.par[S.WALL_MU] = scene.platen_friction
        self.par[S.RAMP_TIME] = (scene.ramp_time_fraction * scene.ramp_strain * h0
                                 / scene.platen_speed_m_s)
        self.par[S.STOP_FRACTION] = scene.stop_fraction
        self.par[S.STOP_MIN_BROKEN] = failure_min_broken(len(self.B.i),
                                                         scene.stop_min_broken_fraction)
        self.par[S.STOP_DISPLACEMENT] = scene.max_strain * h0
        self.par[S.H0] = h0
        self.par[S.DURATION] = math.inf
        self._finish_setup(scene)

    def setup_dynamic(self, scene, steel):
        sp = self.specimen
        z = self.P.pos[:, 2]
        r = self.P.radius
        self.flag[S.MODE] = 1
        self.flag[S.HAS_TOP] = 0
        self.flag[S.HAS_BOT] = 1
        self.flag[S.HAS_BALL] = 1
        self.flag[S.RECORD_EVERY] = scene.record_every
        self.flag[S.BALL_LAW] = HERTZ if self.options.ball_contact == "hertz" else LINEAR
        big = 0.5 * scene.ball_diameter_m
        top = int(np.argmax(z + r))
        self.body[S.BALL_X] = self.P.pos[top, 0]
        self.body[S.BALL_Y] = self.P.pos[top, 1]
        self.body[S.BALL_Z] = self.P.pos[top, 2] + r[top] + big
        self.body[S.BALL_VZ] = -scene.impact_velocity_m_s
        self.impact_velocity_m_s = scene.impact_velocity_m_s
        self.body[S.BOT_Z] = float((z - r).min())
        self.track[L.T_TOP0] = self.body[S.BALL_Z]
        self.track[L.T_BOT0] = self.body[S.BOT_Z]
        ball_mass = steel.density_kg_m3 * 4.0 / 3.0 * math.pi * big**3
        self.ball_mass = ball_mass
        self.par[S.BALL_R] = big
        self.par[S.BALL_INV_M] = 1.0 / ball_mass
        self.par[S.BALL_K] = self.par[S.WALL_K]
        m = self.material
        self.par[S.BALL_HERTZ] = hertz_modulus(steel.youngs_modulus_Pa, steel.poisson_ratio,
                                               m.contact_youngs_modulus_Pa,
                                               m.contact_poisson_ratio)
        e_ss = hertz_modulus(steel.youngs_modulus_Pa, steel.poisson_ratio,
                             steel.youngs_modulus_Pa, steel.poisson_ratio)
        self.par[S.BALL_ROD_HERTZ] = hertz_constant(e_ss, big)
        if scene.rod_model == "impedance":
            self.par[S.ROD_INV_Z] = 1.0 / scene.rod_impedance_N_s_m(steel)
        self.par[S.DAMPING] = 0.0
        self.par[S.H0] = sp.h0_mm * MM
        self.par[S.DURATION] = (scene.duration_s if scene.duration_s is not None
                                else scene.max_duration_s)
        self.track[L.T_REBOUND] = 1.0 if scene.duration_s is None else 0.0
        self.par[S.STOP_DISPLACEMENT] = math.inf
        self._finish_setup(scene)

    def _finish_setup(self, scene):
        with deferred_signals():  # a compiled call returning a namedtuple (shapematters.interrupts)
            self.C = rebuild(self.P, self.B, self.C, self.body, self.par, self.flag)
        self.dt_crit, self.dt_info = self.critical_time_step()
        self.par[S.DT] = choose_time_step(scene, self.dt_crit, self.dt_info, self.specimen.name,
                                          enforce=self.options.check_time_step)
        self.snapshot_spec = parse_snapshot_labels(scene.snapshot_labels)
        pre, post, peak, _ = self.snapshot_spec
        m = self.specimen.n_bonds
        if pre:
            keep = 0.9 * min(pre)
            self.par[S.SNAP_KEEP] = keep
            slots = int(math.ceil(math.log(1.0 / keep) / math.log1p(SNAPSHOT_STEP))) + 8
        else:
            slots = 0
        self.snaps = S.Snapshots(
            pre_strain=np.zeros((slots, m), dtype=np.float32), pre_meta=np.zeros((slots, 2)),
            peak_strain=np.full(m if peak else 0, np.nan, dtype=np.float32),
            post_frac=np.asarray(post, dtype=float),
            post_strain=np.full((len(post), m), np.nan, dtype=np.float32),
            post_meta=np.zeros((len(post), 3)))
        self.max_steps = int(scene.max_steps)
        self.hist = np.zeros((min(self.max_steps // scene.record_every + 2, 4096), L.N_HIST))
        self._check_prestress()

    def critical_time_step(self):
        """Stability limit of the current state (see :mod:`~shapematters.backends.bpm.timestep`)."""
        P, C = self.P, self.C
        bi, bj, d0, rest = self.initial_bonds
        intact = np.ones(len(bi), dtype=bool)
        intact[self.B.brk_key[: S.n_broken(self.B)]] = False
        pi, pj = C.i, C.j
        kn, ks = contact_stiffness(self.material, P.radius[pi], P.radius[pj])
        wall_p, wall_k = [], []
        for name, active in (("top", S.HAS_TOP), ("bottom", S.HAS_BOT)):
            if self.flag[active]:
                idx = getattr(C, name)
                wall_p.append(idx)
                wall_k.append(self.par[S.WALL_K] * P.radius[idx])
        if self.flag[S.HAS_BALL]:
            idx = C.ball
            wall_p.append(idx)
            if self.flag[S.BALL_LAW] == HERTZ:
                k = np.empty(len(idx))
                for n_, i in enumerate(idx):
                    big = self.par[S.BALL_R]
                    r_star = big * P.radius[i] / (big + P.radius[i])
                    hit = hertz_impact(self.par[S.BALL_HERTZ], r_star, 1.0 / self.par[
                        S.BALL_INV_M], abs(self.body[S.BALL_VZ]))
                    k[n_] = 1.5 * hertz_constant(self.par[S.BALL_HERTZ], r_star) * math.sqrt(
                        hit["delta_max"])
                wall_k.append(k)
            else:
                wall_k.append(self.par[S.BALL_K] * P.radius[idx])
        wall_p = np.concatenate(wall_p) if wall_p else None
        wall_k = np.concatenate(wall_k) if wall_k else None
        stiff = self._stiffness()
        dt, info = critical_time_step(P.pos, P.quat, P.radius, self.mass, bi[intact],
                                      bj[intact], d0[intact], rest[intact],
                                      stiff.subset(intact),
                                      contact_pairs=(pi, pj), contact_k=(kn, ks),
                                      wall_particles=wall_p, wall_k=wall_k)
        if self.flag[S.HAS_BOT] and self.par[S.ROD_INV_Z] > 0 and len(C.bottom):
            # explicit dashpot rod end: stable for dt < 2 Z / sum of the wall springs
            k_sum = float((self.par[S.WALL_K] * P.radius[C.bottom]).sum())
            dt_rod = 2.0 / (self.par[S.ROD_INV_Z] * k_sum)
            if dt_rod < dt:
                dt, info = dt_rod, {**info, "limiting_dof": "rod impedance"}
        return dt, info

    def _check_prestress(self):
        if not len(self.prestrain):
            return
        worst = float(np.abs(self.prestrain).max()) / self.break_strain
        self.prestrain_ratio = worst
        if worst > PRESTRAIN_WARNING and self.options.rest_length == "sum_of_radii":
            frac = float(np.mean(np.abs(self.prestrain) > PRESTRAIN_WARNING * self.break_strain))
            warnings.warn(
                f"specimen {self.specimen.name!r}: {100 * frac:.0f}% of the bonded pairs do not "
                f"touch (largest gap or overlap {worst:.2g} x the bond break strain); with "
                "ESyS's rest length r1 + r2 those bonds start stressed. Use a packing whose "
                "bonded pairs touch, or NumbaBackend(rest_length='initial_distance')",
                PrestressWarning, stacklevel=4)

    # ------------------------------------------------------------------ running
    def run(self, max_steps: int | None = None, stop_rules: bool = True):
        """Run until a stop rule fires (or ``max_steps``); raises StabilityError on a blow-up."""
        self.flag[S.STOP_RULES] = 1 if stop_rules else 0
        limit = self.max_steps if max_steps is None else int(max_steps)
        start = time.perf_counter()
        while self.step < limit:
            end = min(self.step + self.options.chunk_steps, limit)
            with deferred_signals():  # Ctrl-C raises after the chunk returns, never inside
                self.B, self.C, self.step, self.n_rec, status = L.run_chunk(
                    self.P, self.B, self.C, self.body, self.par, self.flag, self.track,
                    self.hist, self.n_rec, self.step, end, self.snaps)
            if status == S.STATUS_BUFFER:
                self.hist = np.concatenate([self.hist, np.zeros_like(self.hist)])
                continue
            if status in (S.STATUS_NAN, S.STATUS_RUNAWAY):
                self.wall_time_s += time.perf_counter() - start
                what = ("a NaN appeared" if status == S.STATUS_NAN else
                        f"the energy grew to more than {RUNAWAY_RATIO:g} x the work put in")
                raise StabilityError(
                    f"run of {self.specimen.name!r} went unstable at step {self.step} "
                    f"(t = {self.step * self.par[S.DT]:.4g} s): {what}; dt = "
                    f"{self.par[S.DT]:.4g} s (limit {self.dt_crit:.4g} s): lower dt_safety or "
                    "dt_s")
            if status == S.STATUS_DONE:
                self.status = status
                break
        self.wall_time_s += time.perf_counter() - start
        return self

    # ------------------------------------------------------------------ result
    def _to_specimen_bonds(self, internal: np.ndarray) -> np.ndarray:
        out = np.empty(len(internal), dtype=float)
        out[self.bond_order] = internal
        return out

    def history_frame(self) -> pd.DataFrame:
        h = self.hist[: self.n_rec]
        h0_mm = self.specimen.h0_mm
        displacement_mm = (h[:, L.H_TOP_TRAVEL] - h[:, L.H_BOTTOM_TRAVEL]) / MM
        top, bottom = h[:, L.H_FORCE_TOP] / KN, h[:, L.H_FORCE_BOTTOM] / KN
        measured = 0.5 * (top + bottom) if self.flag[S.MODE] == 0 else bottom
        return pd.DataFrame({
            "time_s": h[:, L.H_TIME], "displacement_mm": displacement_mm,
            "strain": displacement_mm / h0_mm, "force_kN": measured, "force_top_kN": top,
            "force_bottom_kN": bottom, "kinetic_energy_J": h[:, L.H_KINETIC],
            "stored_energy_J": h[:, L.H_STORED],
            "bonds_broken": h[:, L.H_BROKEN].astype(np.int64)})

    def events_frame(self) -> pd.DataFrame:
        B = self.B
        k = S.n_broken(B)
        at = B.brk_at[:k]
        frame = pd.DataFrame({
            "time_s": B.brk_step[:k] * self.par[S.DT],
            "x_mm": at[:, 0] / MM, "y_mm": at[:, 1] / MM, "z_mm": at[:, 2] / MM,
            "bond": self.bond_order[B.brk_key[:k]].astype(np.int64),
            "mode": np.where(B.brk_sigma[:k] >= B.brk_tau[:k], "tensile",
                             "shear").astype(object)})
        return frame.sort_values(["time_s", "bond"], kind="stable").reset_index(drop=True)

    def snapshots(self, peak_force_N: float) -> tuple[dict, dict]:
        """Bond-strain snapshots in specimen bond order, and their (time, force fraction)."""
        pre, post, want_peak, want_end = self.snapshot_spec
        dt = self.par[S.DT]
        out, meta = {}, {}
        peak_step = self.track[L.T_PEAK_STEP]
        ns = int(self.track[L.T_NSNAP])
        for frac in pre:
            label = f"pre{round(100 * frac)}"
            chosen = None
            for s in range(ns):
                if self.snaps.pre_meta[s, 1] <= peak_step and \
                        self.snaps.pre_meta[s, 0] >= frac * peak_force_N:
                    chosen = s
                    break
            if chosen is None and ns:
                chosen = ns - 1
            if chosen is None:
                continue
            out[label] = self._to_specimen_bonds(self.snaps.pre_strain[chosen])
            meta[label] = (self.snaps.pre_meta[chosen, 1] * dt,
                           self.snaps.pre_meta[chosen, 0] / peak_force_N)
        if want_peak and len(self.snaps.peak_strain):
            out["peak"] = self._to_specimen_bonds(self.snaps.peak_strain)
            meta["peak"] = (peak_step * dt, 1.0)
        end = np.empty(self.specimen.n_bonds, dtype=np.float32)
        bond_strains(self.P, self.B, self.flag, end)
        for q, frac in enumerate(post):
            label = f"post{round(100 * frac)}"
            post_meta = self.snaps.post_meta
            if post_meta[q, 2]:
                out[label] = self._to_specimen_bonds(self.snaps.post_strain[q])
                meta[label] = (post_meta[q, 1] * dt, post_meta[q, 0] / peak_force_N)
            else:  # the force never fell that far: the last state is the closest
                out[label] = self._to_specimen_bonds(end)
                meta[label] = (self.step * dt, float("nan"))
        if want_end:
            out["end"] = self._to_specimen_bonds(end)
            meta["end"] = (self.step * dt, float("nan"))
        return out, meta

    def result(self, mode: str, backend_name: str, backend_version: str, provenance: dict):
        impact = {}
        if mode == "dynamic":
            impact = {"impact_energy_J": 0.5 * self.ball_mass * self.impact_velocity_m_s**2,
                      "rod_impedance_N_s_m": (1.0 / self.par[S.ROD_INV_Z]
                                              if self.par[S.ROD_INV_Z] > 0 else None)}
        result = Result.from_history(specimen=self.specimen.name, mode=mode,
                                     backend=backend_name, h0_mm=self.specimen.h0_mm,
                                     history=self.history_frame(), events=self.events_frame(),
                                     quality=self.diagnostics(),
                                     min_broken=int(self.par[S.STOP_MIN_BROKEN]), **impact)
        peak_N = result.peak_force_kN * KN if math.isfinite(result.peak_force_kN) else 0.0
        snaps, meta = self.snapshots(peak_N)
        result.snapshots = snaps
        for label, (t, frac) in meta.items():
            result.quality[f"snapshot_{label}_time_s"] = float(t)
            result.quality[f"snapshot_{label}_force_fraction"] = float(frac)
        result.provenance = provenance
        return result

    def diagnostics(self) -> dict:
        """The engine's own diagnostics (the shared run quality is the Result's)."""
        q = {"dt_s": float(self.par[S.DT]), "dt_critical_s": float(self.dt_crit),
             "neighbour_rebuilds": float(self.track[L.T_REBUILDS]),
             "energy_growth_max": float(self.track[L.T_ENERGY_MAX]),
             "bond_prestrain_max_over_break_strain": float(getattr(self, "prestrain_ratio", 0.0))}
        if self.flag[S.MODE] == 1:
            h = self.hist[: self.n_rec]
            col = {name: k for k, name in enumerate(L.HIST_COLUMNS)}
            q["ball_speed_in_m_s"] = float(-h[0, col["ball_vz_m_s"]])
            q["ball_speed_out_m_s"] = float(h[-1, col["ball_vz_m_s"]])
        return q
