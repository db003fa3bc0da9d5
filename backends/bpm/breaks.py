"""Broken bonds: moving them from the intact segments to the broken list, and bond strains.

After each force pass, :func:`apply_breaks` takes the bonds that the pass
flagged (``B.broke``) out of their segment (the segment stays packed, in key
order) and merges them into the broken list (sorted by segment, then key) with
their break event: the step, the contact point, and the criterion's sigma* and
tau*, evaluated again on the same positions by the same kernel as in the pass,
hence with the same bits.  It then sets ``brk_lane``, the number of intact
bonds of the block with a smaller key, which places each broken bond's contact
among the block's bond groups (see :mod:`~shapematters.backends.bpm.forces`).
Bonds break on a few hundred steps of a run, so this serial pass costs nothing
on the others.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from shapematters.backends.bpm import state as S
from shapematters.backends.bpm.bondlaw import LANES
from shapematters.backends.bpm.forces import (
    GROUP_ROWS,
    ROW_SIGMA,
    ROW_TAU,
    bond_constants,
    evaluate_group,
    load_group,
)


@njit(cache=True)
def utilisation(P, B, e, par, flag):
    """(sigma*, tau*) of the intact bond in slot e, computed exactly as the force pass does."""
    buf = np.empty(GROUP_ROWS * LANES)
    c = bond_constants(par)
    load_group(P, B, e, 1, buf, flag[S.REST_MODE] != 0, c)
    evaluate_group(buf, 1, c, False)
    return buf[ROW_SIGMA * LANES], buf[ROW_TAU * LANES]


@njit(cache=True)
def _enlarged(a, cap, n):
    """A copy of a with ``cap`` rows, the first n copied and the rest zero."""
    out = np.zeros((cap,) + a.shape[1:], dtype=a.dtype)
    out[:n] = a[:n]
    return out


@njit(cache=True)
def _grow(B, need):
    """B with broken-list arrays of at least ``need`` rows."""
    cap = max(need, 2 * B.brk_i.shape[0])
    n = B.brk_ptr[B.brk_ptr.shape[0] - 1]
    return S.Bonds(B.i, B.j, B.d0, B.length0, B.key, B.broke, B.xslot, B.seg, B.count,
                   B.nbreak, B.brk_ptr, _enlarged(B.brk_i, cap, n), _enlarged(B.brk_j, cap, n),
                   _enlarged(B.brk_key, cap, n), _enlarged(B.brk_lane, cap, n),
                   _enlarged(B.brk_xslot, cap, n), _enlarged(B.brk_step, cap, n),
                   _enlarged(B.brk_at, cap, n), _enlarged(B.brk_sigma, cap, n),
                   _enlarged(B.brk_tau, cap, n), _enlarged(B.brk_shear, cap, n),
                   _enlarged(B.brk_touch, cap, n), B.energy, B.partner_ptr, B.partner, B.xptr,
                   B.xentry)


@njit(cache=True, inline="always")
def _move(B, src, dst):
    """Copy broken record src to row dst."""
    B.brk_i[dst] = B.brk_i[src]
    B.brk_j[dst] = B.brk_j[src]
    B.brk_key[dst] = B.brk_key[src]
    B.brk_lane[dst] = B.brk_lane[src]
    B.brk_step[dst] = B.brk_step[src]
    B.brk_sigma[dst] = B.brk_sigma[src]
    B.brk_tau[dst] = B.brk_tau[src]
    B.brk_touch[dst] = B.brk_touch[src]
    for c in range(2):
        B.brk_xslot[dst, c] = B.brk_xslot[src, c]
    for c in range(3):
        B.brk_at[dst, c] = B.brk_at[src, c]
        B.brk_shear[dst, c] = B.brk_shear[src, c]


@njit(cache=True)
def _record(P, B, e, par, flag, step, row, cross):
    """Write the break event of the intact bond in slot e to broken row ``row``."""
    i = B.i[e]
    j = B.j[e]
    sigma, tau = utilisation(P, B, e, par, flag)
    B.brk_i[row] = i
    B.brk_j[row] = j
    B.brk_key[row] = B.key[e]
    B.brk_step[row] = step
    B.brk_sigma[row] = sigma
    B.brk_tau[row] = tau
    # the pair is flagged touching so that the contact law clears its force (and a cross
    # bond's entries, which hold this step's beam force) next step if the particles are apart
    B.brk_touch[row] = S.TOUCH_STICK
    w2 = P.radius[j] / (P.radius[i] + P.radius[j])
    for c in range(3):
        B.brk_at[row, c] = P.pos[j, c] + w2 * (P.pos[i, c] - P.pos[j, c])
        B.brk_shear[row, c] = 0.0
    for c in range(2):
        B.brk_xslot[row, c] = B.xslot[e - B.seg[B.seg.shape[0] - 2], c] if cross else 0


@njit(cache=True)
def _compact(B, s):
    """Pack segment s's intact bonds at its start (key order kept); flagged slots are dropped."""
    lo = B.seg[s]
    cross = s == B.count.shape[0] - 1
    x0 = B.seg[B.seg.shape[0] - 2]
    w = lo
    for e in range(lo, lo + B.count[s]):
        if B.broke[e] != 0:
            B.broke[e] = 0
            continue
        if w != e:
            B.i[w] = B.i[e]
            B.j[w] = B.j[e]
            B.length0[w] = B.length0[e]
            B.key[w] = B.key[e]
            for c in range(3):
                B.d0[c, w] = B.d0[c, e]
            if cross:
                B.xslot[w - x0, 0] = B.xslot[e - x0, 0]
                B.xslot[w - x0, 1] = B.xslot[e - x0, 1]
        w += 1
    B.count[s] = w - lo


@njit(cache=True)
def _lanes(B, s):
    """brk_lane of segment s's broken bonds: intact bonds of the segment with a smaller key."""
    lo = B.seg[s]
    hi = lo + B.count[s]
    e = lo
    for q in range(B.brk_ptr[s], B.brk_ptr[s + 1]):
        while e < hi and B.key[e] < B.brk_key[q]:
            e += 1
        B.brk_lane[q] = e - lo


@njit(cache=True)
def apply_breaks(P, B, par, flag, step):
    """Move the bonds flagged by this step's force pass to the broken list; returns B.

    B is a new tuple when the broken list had to grow.
    """
    nseg = B.count.shape[0]
    nblk = nseg - 1
    fresh = np.zeros(nseg, dtype=np.int64)
    for t in range(nblk):
        fresh[t] = B.nbreak[t]
        fresh[nblk] += B.nbreak[nblk + t]
        B.nbreak[t] = 0
        B.nbreak[nblk + t] = 0
    total = fresh.sum()
    if total == 0:
        return B
    n_old = B.brk_ptr[nseg]
    if n_old + total > B.brk_i.shape[0]:
        B = _grow(B, n_old + total)
    # merge segment by segment from the last, so that no unread record is overwritten
    shift = total
    for s in range(nblk, -1, -1):
        old_lo = B.brk_ptr[s]
        old_hi = B.brk_ptr[s + 1]
        B.brk_ptr[s + 1] = old_hi + shift
        if fresh[s] == 0:
            for q in range(old_hi - 1, old_lo - 1, -1):
                _move(B, q, q + shift)
            continue
        shift -= fresh[s]
        # flagged bonds of the segment, from the highest key down, merged with the old records
        lo = B.seg[s]
        e = lo + B.count[s] - 1
        q = old_hi - 1
        dst = old_hi + shift + fresh[s] - 1
        while dst >= old_lo + shift:
            while e >= lo and B.broke[e] == 0:
                e -= 1
            if e >= lo and (q < old_lo or B.key[e] > B.brk_key[q]):
                _record(P, B, e, par, flag, step, dst, s == nblk)
                e -= 1
            else:
                _move(B, q, dst)
                q -= 1
            dst -= 1
        _compact(B, s)
        if s < nblk:
            _lanes(B, s)
    return B


@njit(cache=True)
def bond_strains(P, B, flag, out):
    """Bond strain (|x_j - x_i| - r0) / r0 by key (tension positive), NaN for broken bonds."""
    initial = flag[S.REST_MODE] != 0
    for s in range(B.count.shape[0]):
        for e in range(B.seg[s], B.seg[s] + B.count[s]):
            i = B.i[e]
            j = B.j[e]
            dx = P.pos[j, 0] - P.pos[i, 0]
            dy = P.pos[j, 1] - P.pos[i, 1]
            dz = P.pos[j, 2] - P.pos[i, 2]
            rest = B.length0[e] if initial else P.radius[i] + P.radius[j]
            out[B.key[e]] = (math.sqrt(dx * dx + dy * dy + dz * dz) - rest) / rest
    for q in range(B.brk_ptr[B.brk_ptr.shape[0] - 1]):
        out[B.brk_key[q]] = np.nan
