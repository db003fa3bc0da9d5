"""Pass 1 of a step: the forces of every bond and of every unbonded candidate contact.

The particles (in Morton order) are cut into ``nblk`` contiguous blocks
(:func:`~shapematters.backends.bpm.state.block_count`).  Task t of the parallel
loop (i) zeroes the loads of block t and adds to them, directly, the
interactions whose two particles are both in block t, bonds first, then
contacts in pair order; and (ii) computes its share of the cross-block
interactions and writes their action into per-particle CSR entries, which the
integrator adds after the load.  No two tasks write the same memory, and every
particle's sum runs in an order fixed by the packing alone, so the result has
the same bits on any number of threads.

Intact bonds go through the SIMD kernel
(:func:`~shapematters.backends.bpm.bondlaw.brittle_beam_lanes`) in groups of
LANES consecutive bonds of their segment (see :mod:`~shapematters.backends.bpm.state`);
a lane whose angles are too large for the series is recomputed with the scalar
kernel.  A block's broken bonds act as the frictional contacts of their pairs,
each just before the group that holds the intact bonds following it in key
order (``brk_lane // LANES``), so that every particle's load is summed in key
order, group by group.  A bond that meets the ESyS break criterion still acts
in the step it breaks (as in ESyS, which checks bonds after the force
calculation): the pass flags it, and
:func:`~shapematters.backends.bpm.breaks.apply_breaks` moves it to the broken
list after the pass.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from shapematters.backends.bpm import state as S
from shapematters.backends.bpm.bondlaw import (
    LANE_ROWS,
    LANES,
    brittle_beam,
    brittle_beam_lanes,
)
from shapematters.backends.bpm.contact import frictional_contact

# Rows of the group buffer: brittle_beam_lanes' rows (its 24 arguments, then its 13
# results, then the series flag), then four rows of this module.
ROW_R1 = 17
ROW_R2 = 18
ROW_REST = 19
ROW_KR = 20
ROW_KS = 21
ROW_KB = 22
ROW_KT = 23
ROW_F1 = 24        # f1x f1y f1z m1x m1y m1z m2x m2y m2z at 24-32
ROW_FN = 33
ROW_FS = 34
ROW_MB = 35
ROW_MT = 36
ROW_SERIES = 37
ROW_LENGTH = LANE_ROWS
ROW_SIGMA = LANE_ROWS + 1
ROW_TAU = LANE_ROWS + 2
ROW_ENERGY = LANE_ROWS + 3
GROUP_ROWS = LANE_ROWS + 4


@njit(cache=True, inline="always", error_model="numpy")
def bond_constants(par):
    """(c_kr, c_ks, c_kb, c_kt, c_fn, c_fs, c_mb, c_mt): per-bond stiffness and strength factors.

    ``kr = c_kr d0``, ``kb = c_kb d0^3`` (bondlaw's module docstring) and the
    utilisations ``sigma* = (fn c_fn + mb c_mb / d0) / d0^2``, ``tau*`` alike.
    """
    youngs = par[S.E_BOND]
    shear_mod = par[S.G_BOND]
    return (0.25 * math.pi * youngs, 0.25 * math.pi * shear_mod, math.pi * youngs / 64.0,
            math.pi * shear_mod / 32.0, 4.0 / (math.pi * par[S.TENSILE]),
            4.0 / (math.pi * par[S.COHESION]), 32.0 / (math.pi * par[S.TENSILE]),
            16.0 / (math.pi * par[S.COHESION]))


@njit(cache=True, inline="always", error_model="numpy")
def _write(entry, slot, k, f1x, f1y, f1z, m1x, m1y, m1z, m2x, m2y, m2z):
    """Store a cross-block interaction's action on its two particles in their CSR entries."""
    a = slot[k, 0]
    entry[a, 0] = f1x
    entry[a, 1] = f1y
    entry[a, 2] = f1z
    entry[a, 3] = m1x
    entry[a, 4] = m1y
    entry[a, 5] = m1z
    b = slot[k, 1]
    entry[b, 0] = -f1x
    entry[b, 1] = -f1y
    entry[b, 2] = -f1z
    entry[b, 3] = m2x
    entry[b, 4] = m2y
    entry[b, 5] = m2z


@njit(cache=True, inline="always", error_model="numpy")
def _add(load, i, j, f1x, f1y, f1z, m1x, m1y, m1z, m2x, m2y, m2z):
    """Add a block-internal interaction's action to the loads of its two particles."""
    load[i, 0] += f1x
    load[i, 1] += f1y
    load[i, 2] += f1z
    load[i, 3] += m1x
    load[i, 4] += m1y
    load[i, 5] += m1z
    load[j, 0] -= f1x
    load[j, 1] -= f1y
    load[j, 2] -= f1z
    load[j, 3] += m2x
    load[j, 4] += m2y
    load[j, 5] += m2z


@njit(cache=True, error_model="numpy")
def _touching(P, i, j, shear, touching, k, energy, ke, direct, entry, slot, s, kn_c, ks_c,
              mu_d, mu_s, dt, want_energy):
    """The frictional contact of an overlapping pair (see :func:`_contact`)."""
    pos, vel, angvel, radius = P.pos, P.vel, P.angvel, P.radius
    res = frictional_contact(
        pos[i, 0], pos[i, 1], pos[i, 2], pos[j, 0], pos[j, 1], pos[j, 2], radius[i], radius[j],
        vel[i, 0], vel[i, 1], vel[i, 2], vel[j, 0], vel[j, 1], vel[j, 2],
        angvel[i, 0], angvel[i, 1], angvel[i, 2], angvel[j, 0], angvel[j, 1], angvel[j, 2],
        shear[k, 0], shear[k, 1], shear[k, 2], touching[k] == S.TOUCH_SLIP, kn_c, ks_c, mu_d,
        mu_s, dt)
    touching[k] = S.TOUCH_SLIP if res[13] else S.TOUCH_STICK
    if direct:
        _add(P.load, i, j, res[1], res[2], res[3], res[4], res[5], res[6], res[7], res[8],
             res[9])
    else:
        _write(entry, slot, s, res[1], res[2], res[3], res[4], res[5], res[6], res[7], res[8],
               res[9])
    shear[k, 0] = res[10]
    shear[k, 1] = res[11]
    shear[k, 2] = res[12]
    if want_energy:
        energy[ke] = res[14]


@njit(cache=True, inline="always", error_model="numpy")
def _contact(P, i, j, shear, touching, k, energy, ke, direct, entry, slot, s, kn_c, ks_c,
             mu_d, mu_s, dt, want_energy):
    """Frictional contact of pair (i, j) whose state is row k of shear/touching.

    ``touching[k]`` is 0 (apart), TOUCH_STICK or TOUCH_SLIP (the contact's slip
    state, ESyS's ``m_is_slipping``); ``mu_d`` and ``mu_s`` are the sliding and
    static friction coefficients.

    ``direct``: add its action to the loads; else write it to the cross entries
    ``slot[s]`` of ``entry``.  On recorded steps its elastic energy goes to
    ``energy[ke]``.  The test for overlap is the one of
    :func:`~shapematters.backends.bpm.contact.frictional_contact`, made here so
    that only overlapping pairs call the contact law.
    """
    pos = P.pos
    dx = pos[i, 0] - pos[j, 0]
    dy = pos[i, 1] - pos[j, 1]
    dz = pos[i, 2] - pos[j, 2]
    r0 = P.radius[i] + P.radius[j]
    if dx * dx + dy * dy + dz * dz < r0 * r0:
        _touching(P, i, j, shear, touching, k, energy, ke, direct, entry, slot, s, kn_c, ks_c,
                  mu_d, mu_s, dt, want_energy)
        return
    if touching[k] != 0:  # it just separated: clear once (cross entries stay zero)
        if not direct:
            _write(entry, slot, s, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        shear[k, 0] = 0.0
        shear[k, 1] = 0.0
        shear[k, 2] = 0.0
        touching[k] = 0
    if want_energy:
        energy[ke] = 0.0


@njit(cache=True, inline="always", error_model="numpy")
def load_group(P, B, base, nl, buf, initial, c):
    """Fill lanes 0:nl of the group buffer with bonds base:base + nl, pad, derive the constants.

    Lanes nl:LANES copy lane 0 (their results are not used).  ``c`` is
    :func:`bond_constants`; ``initial``: the rest length is the initial
    distance, else r1 + r2.
    """
    pos, quat, radius = P.pos, P.quat, P.radius
    b_i, b_j, d0, length0 = B.i, B.j, B.d0, B.length0
    for lane in range(nl):
        e = base + lane
        i = b_i[e]
        j = b_j[e]
        buf[0 * LANES + lane] = pos[i, 0]
        buf[1 * LANES + lane] = pos[i, 1]
        buf[2 * LANES + lane] = pos[i, 2]
        buf[3 * LANES + lane] = pos[j, 0]
        buf[4 * LANES + lane] = pos[j, 1]
        buf[5 * LANES + lane] = pos[j, 2]
        buf[6 * LANES + lane] = quat[i, 0]
        buf[7 * LANES + lane] = quat[i, 1]
        buf[8 * LANES + lane] = quat[i, 2]
        buf[9 * LANES + lane] = quat[i, 3]
        buf[10 * LANES + lane] = quat[j, 0]
        buf[11 * LANES + lane] = quat[j, 1]
        buf[12 * LANES + lane] = quat[j, 2]
        buf[13 * LANES + lane] = quat[j, 3]
        buf[14 * LANES + lane] = d0[0, e]
        buf[15 * LANES + lane] = d0[1, e]
        buf[16 * LANES + lane] = d0[2, e]
        buf[ROW_R1 * LANES + lane] = radius[i]
        buf[ROW_R2 * LANES + lane] = radius[j]
        buf[ROW_LENGTH * LANES + lane] = length0[e]
    for lane in range(nl, LANES):
        for r in range(ROW_REST):
            buf[r * LANES + lane] = buf[r * LANES]
        buf[ROW_LENGTH * LANES + lane] = buf[ROW_LENGTH * LANES]
    for lane in range(LANES):
        d = buf[ROW_LENGTH * LANES + lane]
        d3 = d * d * d
        if initial:
            buf[ROW_REST * LANES + lane] = d
        else:
            buf[ROW_REST * LANES + lane] = buf[ROW_R1 * LANES + lane] + buf[ROW_R2 * LANES + lane]
        buf[ROW_KR * LANES + lane] = c[0] * d
        buf[ROW_KS * LANES + lane] = c[1] * d
        buf[ROW_KB * LANES + lane] = c[2] * d3
        buf[ROW_KT * LANES + lane] = c[3] * d3


@njit(cache=True, inline="always", error_model="numpy")
def _utilisation(buf, lane, c, want_energy):
    """sigma*, tau* (and on recorded steps the elastic energy) of one lane's results."""
    inv_l = 1.0 / buf[ROW_LENGTH * LANES + lane]
    inv_a = inv_l * inv_l
    fn = buf[ROW_FN * LANES + lane]
    fs = buf[ROW_FS * LANES + lane]
    mb = buf[ROW_MB * LANES + lane]
    mt = buf[ROW_MT * LANES + lane]
    buf[ROW_SIGMA * LANES + lane] = (fn * c[4] + mb * c[6] * inv_l) * inv_a
    buf[ROW_TAU * LANES + lane] = (fs * c[5] + mt * c[7] * inv_l) * inv_a
    if want_energy:
        buf[ROW_ENERGY * LANES + lane] = 0.5 * (
            fn * fn / buf[ROW_KR * LANES + lane] + fs * fs / buf[ROW_KS * LANES + lane]
            + mt * mt / buf[ROW_KT * LANES + lane] + mb * mb / buf[ROW_KB * LANES + lane])


@njit(cache=True, inline="always", error_model="numpy")
def evaluate_group(buf, nl, c, want_energy):
    """The bond law and the break criterion of lanes 0:nl of a loaded group buffer.

    Lanes outside the series' range are recomputed with the exact scalar kernel.
    """
    brittle_beam_lanes(buf)
    for lane in range(LANES):
        _utilisation(buf, lane, c, want_energy)
    for lane in range(nl):
        if buf[ROW_SERIES * LANES + lane] == 0.0:
            res = brittle_beam(
                buf[lane], buf[LANES + lane], buf[2 * LANES + lane], buf[3 * LANES + lane],
                buf[4 * LANES + lane], buf[5 * LANES + lane], buf[6 * LANES + lane],
                buf[7 * LANES + lane], buf[8 * LANES + lane], buf[9 * LANES + lane],
                buf[10 * LANES + lane], buf[11 * LANES + lane], buf[12 * LANES + lane],
                buf[13 * LANES + lane], buf[14 * LANES + lane], buf[15 * LANES + lane],
                buf[16 * LANES + lane], buf[17 * LANES + lane], buf[18 * LANES + lane],
                buf[19 * LANES + lane], buf[20 * LANES + lane], buf[21 * LANES + lane],
                buf[22 * LANES + lane], buf[23 * LANES + lane])
            for r in range(13):
                buf[(ROW_F1 + r) * LANES + lane] = res[r]
            _utilisation(buf, lane, c, want_energy)


@njit(cache=True, inline="always", error_model="numpy")
def _breaks(buf, lane):
    """The ESyS criterion: sigma* > 1 or tau* > 1 - sigma*."""
    sigma = buf[ROW_SIGMA * LANES + lane]
    return sigma > 1.0 or buf[ROW_TAU * LANES + lane] > 1.0 - sigma


@njit(cache=True, inline="always", error_model="numpy")
def _flush(P, B, buf, base, nl, direct, want_energy):
    """Apply the group's forces (to the loads, or to the cross entries); returns its breaks."""
    load, b_i, b_j, key, broke = P.load, B.i, B.j, B.key, B.broke
    x0 = B.seg[B.seg.shape[0] - 2]
    breaks = 0
    for lane in range(nl):
        e = base + lane
        r = ROW_F1 * LANES + lane
        if direct:
            _add(load, b_i[e], b_j[e], buf[r], buf[r + LANES], buf[r + 2 * LANES],
                 buf[r + 3 * LANES], buf[r + 4 * LANES], buf[r + 5 * LANES], buf[r + 6 * LANES],
                 buf[r + 7 * LANES], buf[r + 8 * LANES])
        else:
            _write(B.xentry, B.xslot, e - x0, buf[r], buf[r + LANES], buf[r + 2 * LANES],
                   buf[r + 3 * LANES], buf[r + 4 * LANES], buf[r + 5 * LANES],
                   buf[r + 6 * LANES], buf[r + 7 * LANES], buf[r + 8 * LANES])
        if want_energy:
            B.energy[key[e]] = buf[ROW_ENERGY * LANES + lane]
        if _breaks(buf, lane):
            broke[e] = 1
            breaks += 1
    return breaks


@njit(cache=True, error_model="numpy")
def _task(P, B, C, par, flag, t, want_energy):
    """Task t of the force pass (module docstring); sets B.nbreak[t] and B.nbreak[nblk + t]."""
    nblk = P.block_start.shape[0] - 1
    c = bond_constants(par)
    initial = flag[S.REST_MODE] != 0
    kn_c = par[S.KN_CONTACT]
    ks_c = par[S.KS_CONTACT]
    mu_d = par[S.MU]
    mu_s = par[S.MU_STATIC]
    dt = par[S.DT]
    buf = np.empty(GROUP_ROWS * LANES)
    p_lo = P.block_start[t]
    p_end = P.block_start[t + 1]
    for p in range(p_lo, p_end):
        for r in range(6):
            P.load[p, r] = 0.0
    # bond groups: block t's own, each broken bond of the block before its group, into the
    # loads (g < n_own); then this task's share of the cross-block bonds, into their entries
    lo = B.seg[t]
    count = B.count[t]
    n_own = (count + LANES - 1) // LANES
    x_lo = B.seg[nblk] + (t * B.count[nblk]) // nblk
    x_hi = B.seg[nblk] + ((t + 1) * B.count[nblk]) // nblk
    q = B.brk_ptr[t]
    q_end = B.brk_ptr[t + 1]
    own = 0
    cross = 0
    for g in range(n_own + 1 + (x_hi - x_lo + LANES - 1) // LANES):
        if g <= n_own:
            while q < q_end and B.brk_lane[q] // LANES <= g:
                _contact(P, B.brk_i[q], B.brk_j[q], B.brk_shear, B.brk_touch, q, B.energy,
                         B.brk_key[q], True, B.xentry, B.brk_xslot, q, kn_c, ks_c, mu_d,
                         mu_s, dt, want_energy)
                q += 1
            if g == n_own:
                continue
            base = lo + g * LANES
            nl = min(LANES, count - g * LANES)
        else:
            base = x_lo + (g - n_own - 1) * LANES
            nl = min(LANES, x_hi - base)
        load_group(P, B, base, nl, buf, initial, c)
        evaluate_group(buf, nl, c, want_energy)
        if g < n_own:
            own += _flush(P, B, buf, base, nl, True, want_energy)
        else:
            cross += _flush(P, B, buf, base, nl, False, want_energy)
    B.nbreak[t] = own
    B.nbreak[nblk + t] = cross
    # the block's contacts, in pair order, into the loads
    for k in range(C.block_ptr[t], C.block_ptr[t + 1]):
        j = C.j[k]
        if j < p_end:
            _contact(P, C.i[k], j, C.shear, C.touching, k, C.energy, k, True, C.xentry, C.xslot,
                     k, kn_c, ks_c, mu_d, mu_s, dt, want_energy)
    # this task's share of the cross-block broken bonds and contacts, into their entries
    q0 = B.brk_ptr[nblk]
    nq = B.brk_ptr[nblk + 1] - q0
    for q in range(q0 + (t * nq) // nblk, q0 + ((t + 1) * nq) // nblk):
        _contact(P, B.brk_i[q], B.brk_j[q], B.brk_shear, B.brk_touch, q, B.energy, B.brk_key[q],
                 False, B.xentry, B.brk_xslot, q, kn_c, ks_c, mu_d, mu_s, dt, want_energy)
    px = C.cross.shape[0]
    for s in range((t * px) // nblk, ((t + 1) * px) // nblk):
        k = C.cross[s]
        _contact(P, C.i[k], C.j[k], C.shear, C.touching, k, C.energy, k, False, C.xentry,
                 C.xslot, s, kn_c, ks_c, mu_d, mu_s, dt, want_energy)


@njit(cache=True, parallel=True)
def interaction_forces(P, B, C, par, flag, want_energy):
    """Pass 1: forces of every bond and every unbonded candidate contact (module docstring).

    Leaves each particle's block-internal sum in ``P.load``, the cross-block
    actions in the entries ``B.xentry`` and ``C.xentry``, the elastic energies
    (``want_energy``) in ``B.energy`` and ``C.energy``, and flags the bonds
    that break (``B.broke``, counted in ``B.nbreak``).
    """
    for t in prange(P.block_start.shape[0] - 1):
        _task(P, B, C, par, flag, t, want_energy)
