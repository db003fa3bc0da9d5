"""The compiled time loop: one call runs thousands of steps with no Python in between.

One step, in the order of YADE's engine list (:func:`run_chunk`)::

    1. bonds and contacts   forces.interaction_forces   per-bond / per-pair forces at x_n
       broken bonds         breaks.apply_breaks         bonds that broke become contacts
    2. walls and ball       bodies.walls_and_ball       particle-wall and ball-particle springs
    3. snapshots            take_snapshots              bond strains (recorded steps)
    4. integrate            gather_and_integrate        gather forces, damping, leapfrog
    5. bodies               move_bodies                 platen ramp, impedance rod, ball
    6. history              record                      history row, energy checks, stop rules
    7. neighbours           neighbours.rebuild          when something moved more than skin/2

History rows (``hist``, SI) have the columns of :data:`HIST_COLUMNS`, named by
the ``H_*`` indices.
"""

from __future__ import annotations

import math

from numba import njit

from shapematters.backends.bpm import state as S
from shapematters.backends.bpm.bodies import (
    move_ball,
    move_platen,
    move_rod,
    walls_and_ball,
)
from shapematters.backends.bpm.breaks import apply_breaks, bond_strains
from shapematters.backends.bpm.forces import interaction_forces
from shapematters.backends.bpm.integrator import gather_and_integrate
from shapematters.backends.bpm.neighbours import needs_rebuild, rebuild

HIST_COLUMNS = ("time_s", "top_travel_m", "bottom_travel_m", "force_top_N", "force_bottom_N",
                "kinetic_energy_J", "stored_energy_J", "bonds_broken", "work_in_J",
                "work_rod_J", "ball_vz_m_s", "contacts")
N_HIST = len(HIST_COLUMNS)
H_TIME = HIST_COLUMNS.index("time_s")
H_TOP_TRAVEL = HIST_COLUMNS.index("top_travel_m")        # top body's travel down, m
H_BOTTOM_TRAVEL = HIST_COLUMNS.index("bottom_travel_m")  # bottom body's travel down, m
H_FORCE_TOP = HIST_COLUMNS.index("force_top_N")
H_FORCE_BOTTOM = HIST_COLUMNS.index("force_bottom_N")
H_KINETIC = HIST_COLUMNS.index("kinetic_energy_J")
H_STORED = HIST_COLUMNS.index("stored_energy_J")
H_BROKEN = HIST_COLUMNS.index("bonds_broken")
H_WORK_IN = HIST_COLUMNS.index("work_in_J")
H_WORK_ROD = HIST_COLUMNS.index("work_rod_J")
H_BALL_VZ = HIST_COLUMNS.index("ball_vz_m_s")
H_CONTACTS = HIST_COLUMNS.index("contacts")

# track[] : running bookkeeping of the loop (kept between chunks)
T_PEAK = 0        # running peak of the measured force, N
T_PEAK_STEP = 1
T_LEVEL = 2       # force of the last "pre" snapshot
T_LOW = 3         # consecutive records below stop_fraction * peak
T_CONTACTED = 4   # the ball has touched the specimen
T_E_START = 5     # system energy at the first record (-1 before)
T_TOP0 = 6        # initial positions of the loading bodies
T_BOT0 = 7
T_NSNAP = 8       # number of stored "pre" snapshots
T_REBUILDS = 9
T_REBOUND = 10    # 1: dynamic runs stop when the ball rebounds clear
T_ENERGY_MAX = 11  # largest E_sys / E_in seen
T_PEAK_BROKEN = 12  # bonds broken at the record that set the running peak
N_TRACK = 13


@njit(cache=True)
def _store_pre(P, B, flag, snaps, track, par, step, force):
    """Store a "pre" snapshot, first making room by dropping (or thinning) old ones."""
    strain, meta = snaps.pre_strain, snaps.pre_meta
    ns = int(track[T_NSNAP])
    if ns == strain.shape[0]:
        keep = 0
        for s in range(ns):
            if meta[s, 0] >= par[S.SNAP_KEEP] * track[T_PEAK]:
                if keep != s:
                    strain[keep, :] = strain[s, :]
                    meta[keep, :] = meta[s, :]
                keep += 1
        if keep == ns:  # nothing to drop: thin out every other snapshot
            keep = 0
            for s in range(0, ns, 2):
                strain[keep, :] = strain[s, :]
                meta[keep, :] = meta[s, :]
                keep += 1
        ns = keep
    bond_strains(P, B, flag, strain[ns])
    meta[ns, 0] = force
    meta[ns, 1] = step
    track[T_NSNAP] = ns + 1
    track[T_LEVEL] = force


@njit(cache=True)
def take_snapshots(P, B, flag, snaps, track, par, step, force):
    """Recorded steps: the running peak, and bond strains at the peak, after it and before it."""
    if force > track[T_PEAK]:
        track[T_PEAK] = force
        track[T_PEAK_STEP] = step
        if snaps.peak_strain.shape[0] > 0:
            bond_strains(P, B, flag, snaps.peak_strain)
        for q in range(snaps.post_frac.shape[0]):
            snaps.post_meta[q, 2] = 0.0
    for q in range(snaps.post_frac.shape[0]):
        if snaps.post_meta[q, 2] == 0.0 and track[T_PEAK] > 0.0 and \
                force <= snaps.post_frac[q] * track[T_PEAK] and step > track[T_PEAK_STEP]:
            bond_strains(P, B, flag, snaps.post_strain[q])
            snaps.post_meta[q, 0] = force
            snaps.post_meta[q, 1] = step
            snaps.post_meta[q, 2] = 1.0
    if snaps.pre_strain.shape[0] > 0 and force > 0.0 and \
            force >= track[T_LEVEL] * (1.0 + par[S.SNAP_STEP]):
        _store_pre(P, B, flag, snaps, track, par, step, force)


@njit(cache=True)
def move_bodies(body, par, flag, track, step, dt, static):
    """Move the ball, the top platen and the rod end to t_{n+1}; returns the ball's energy."""
    ball_ke = 0.0
    if flag[S.HAS_BALL] != 0:
        ball_ke = move_ball(body, par, dt)
        if body[S.BALL_TOUCH] > 0:
            track[T_CONTACTED] = 1.0
    if static and flag[S.HAS_TOP] != 0:
        move_platen(body, par, step, dt)
    if not static and par[S.ROD_INV_Z] > 0.0:
        move_rod(body, par, dt)
    return ball_ke


@njit(cache=True)
def _sums(P, B, C, e_walls, ball_ke):
    """(kinetic, stored, bonds broken, contacts acting) of a recorded step."""
    kinetic = ball_ke
    for i in range(P.pos.shape[0]):
        kinetic += P.kinetic[i]
    stored = e_walls
    for k in range(B.energy.shape[0]):
        stored += B.energy[k]
    broken = B.brk_ptr[B.brk_ptr.shape[0] - 1]
    touching = 0
    for q in range(broken):
        if B.brk_touch[q] != 0:
            touching += 1
    for q in range(C.i.shape[0]):
        if C.touching[q] != 0:
            stored += C.energy[q]
            touching += 1
    return kinetic, stored, broken, touching


@njit(cache=True)
def _stop_rule(track, par, body, step, dt, static, force, closed, broken):
    """The scene's stop rule on a recorded step: DONE or RUNNING."""
    if static:
        # failure as in reduction.failure_index: the drop must break bonds
        if closed >= par[S.STOP_DISPLACEMENT]:
            return S.STATUS_DONE
        if track[T_PEAK] > 0.0 and force < par[S.STOP_FRACTION] * track[T_PEAK] and \
                broken - track[T_PEAK_BROKEN] >= par[S.STOP_MIN_BROKEN]:
            track[T_LOW] += 1.0
            return S.STATUS_DONE if track[T_LOW] >= 3.0 else S.STATUS_RUNNING
        track[T_LOW] = 0.0
        return S.STATUS_RUNNING
    if (step + 1) * dt >= par[S.DURATION]:
        return S.STATUS_DONE
    if track[T_REBOUND] != 0.0 and track[T_CONTACTED] != 0.0 and body[S.BALL_TOUCH] == 0 \
            and body[S.BALL_VZ] > 0.0:
        return S.STATUS_DONE
    return S.STATUS_RUNNING


@njit(cache=True)
def record(P, B, C, body, par, flag, track, row, step, dt, static, force, travel, e_walls,
           ball_ke):
    """Write the history row of a recorded step, check the energy, apply the stop rule."""
    kinetic, stored, broken, touching = _sums(P, B, C, e_walls, ball_ke)
    row[H_TIME] = step * dt
    row[H_TOP_TRAVEL] = travel[0]
    row[H_BOTTOM_TRAVEL] = travel[1]
    row[H_FORCE_TOP] = body[S.F_TOP]
    row[H_FORCE_BOTTOM] = body[S.F_BOT]
    row[H_KINETIC] = kinetic
    row[H_STORED] = stored
    row[H_BROKEN] = broken
    row[H_WORK_IN] = body[S.WORK_IN]
    row[H_WORK_ROD] = body[S.WORK_ROD]
    row[H_BALL_VZ] = body[S.BALL_VZ]
    row[H_CONTACTS] = touching
    e_sys = kinetic + stored
    if not (math.isfinite(e_sys) and math.isfinite(force)):
        return S.STATUS_NAN
    if track[T_E_START] < 0.0:
        track[T_E_START] = e_sys
    e_in = track[T_E_START] + body[S.WORK_IN]
    ratio = e_sys / max(e_in, 1e-300)
    if e_sys > 1e-15 and ratio > track[T_ENERGY_MAX]:
        track[T_ENERGY_MAX] = ratio
    if e_sys > 1e-12 and e_sys > par[S.RUNAWAY] * e_in:
        return S.STATUS_RUNAWAY
    if track[T_PEAK_STEP] == step:
        track[T_PEAK_BROKEN] = broken
    if flag[S.STOP_RULES] == 0:
        return S.STATUS_RUNNING
    return _stop_rule(track, par, body, step, dt, static, force, travel[0] - travel[1], broken)


@njit(cache=True)
def run_chunk(P, B, C, body, par, flag, track, hist, n_rec, step, step_end, snaps):
    """Advance from ``step`` to at most ``step_end``; returns (B, C, step, n_rec, status).

    Stops early when a stop rule fires (status DONE), the history buffer is
    full (BUFFER), or the run goes unstable (NAN, RUNAWAY: ``step`` is then the
    offending step).  ``snaps`` holds the bond-strain snapshots (see
    :mod:`~shapematters.backends.bpm.simulation`).
    """
    dt = par[S.DT]
    gamma = par[S.DAMPING]
    every = flag[S.RECORD_EVERY]
    static = flag[S.MODE] == 0
    status = S.STATUS_RUNNING
    while step < step_end:
        recorded = step % every == 0
        if recorded and n_rec >= hist.shape[0]:
            status = S.STATUS_BUFFER
            break
        interaction_forces(P, B, C, par, flag, recorded)                     # 1
        B = apply_breaks(P, B, par, flag, step)
        e_walls = walls_and_ball(P, C, body, par, flag)                      # 2
        force = 0.5 * (body[S.F_TOP] + body[S.F_BOT]) if static else body[S.F_BOT]
        if recorded:
            take_snapshots(P, B, flag, snaps, track, par, step, force)       # 3
        worst2 = gather_and_integrate(P, B, C, dt, gamma, recorded)          # 4
        travel = (track[T_TOP0] - (body[S.TOP_Z] if static else body[S.BALL_Z]),
                  track[T_BOT0] - body[S.BOT_Z])                            # bodies at t_n
        ball_ke = move_bodies(body, par, flag, track, step, dt, static)      # 5
        if recorded:                                                         # 6
            status = record(P, B, C, body, par, flag, track, hist[n_rec], step, dt, static,
                            force, travel, e_walls, ball_ke)
            n_rec += 1
            if status == S.STATUS_NAN or status == S.STATUS_RUNAWAY:
                break
        step += 1
        if needs_rebuild(worst2, body, par, flag):                           # 7
            C = rebuild(P, B, C, body, par, flag)
            track[T_REBUILDS] += 1.0
        if status != S.STATUS_RUNNING:
            break
    return B, C, step, n_rec, status
