"""Neighbour search: a cell list builds a Verlet list of candidate pairs with a skin.

A pair (i, j), i < j, is a candidate when ``|x_i - x_j| < r_i + r_j + skin``.
The list is rebuilt when some particle has moved more than ``skin / 2`` since
the last build (or a wall or the ball has), so that no contact can be missed
in between: two particles that each moved less than skin/2 have closed their
gap by less than the skin.

Pairs come out sorted by (i, j), so a build is deterministic; the shear
history of contacts that persist is carried over by a merge of the old and
new sorted lists.  Pairs joined by a bond are left out: a bond that breaks
becomes the frictional contact of its own pair (see
:mod:`~shapematters.backends.bpm.loop`), so breaking needs no rebuild.

Also here: the space-filling-curve order that keeps neighbours close in
memory, and the CSR adjacency that lets every particle gather its bond and
contact forces in a fixed order (deterministic with any number of threads).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from shapematters.backends.bpm import state as S


def morton_order(centres: np.ndarray, cell: float) -> np.ndarray:
    """Permutation sorting points along a Z-order (Morton) curve of cells of size ``cell``.

    Ties (same cell) keep their input order, so the permutation is deterministic.
    """
    lo = centres.min(axis=0)
    ijk = np.floor((centres - lo) / cell).astype(np.int64)
    ijk = np.clip(ijk, 0, (1 << 21) - 1)
    code = np.zeros(len(centres), dtype=np.int64)
    for bit in range(21):
        for axis in range(3):
            code |= ((ijk[:, axis] >> bit) & 1) << (3 * bit + axis)
    return np.argsort(code, kind="stable")


@njit(cache=True)
def build_pairs(pos, radius, skin):
    """Candidate pairs (i < j) with ``|x_i - x_j| < r_i + r_j + skin``, sorted by (i, j).

    A cell list with cells of size ``2 r_max + skin``; returns two int64 arrays.
    """
    n = pos.shape[0]
    rmax = 0.0
    lo0 = pos[0, 0]
    lo1 = pos[0, 1]
    lo2 = pos[0, 2]
    hi0 = lo0
    hi1 = lo1
    hi2 = lo2
    for i in range(n):
        rmax = max(rmax, radius[i])
        lo0 = min(lo0, pos[i, 0])
        lo1 = min(lo1, pos[i, 1])
        lo2 = min(lo2, pos[i, 2])
        hi0 = max(hi0, pos[i, 0])
        hi1 = max(hi1, pos[i, 1])
        hi2 = max(hi2, pos[i, 2])
    cell = 2.0 * rmax + skin
    # a cloud blown far apart must not ask for billions of cells: coarsen the grid
    while ((hi0 - lo0) / cell + 1.0) * ((hi1 - lo1) / cell + 1.0) * (
            (hi2 - lo2) / cell + 1.0) > 64.0 * n + 1024.0:
        cell *= 2.0
    nx = int((hi0 - lo0) / cell) + 1
    ny = int((hi1 - lo1) / cell) + 1
    nz = int((hi2 - lo2) / cell) + 1
    ncell = nx * ny * nz
    cell_of = np.empty(n, dtype=np.int64)
    for i in range(n):
        cx = min(int((pos[i, 0] - lo0) / cell), nx - 1)
        cy = min(int((pos[i, 1] - lo1) / cell), ny - 1)
        cz = min(int((pos[i, 2] - lo2) / cell), nz - 1)
        cell_of[i] = (cz * ny + cy) * nx + cx
    start = np.zeros(ncell + 1, dtype=np.int64)
    for i in range(n):
        start[cell_of[i] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    members = np.empty(n, dtype=np.int64)
    for i in range(n):  # ascending i within each cell
        members[fill[cell_of[i]]] = i
        fill[cell_of[i]] += 1
    capacity = 8 * n + 16
    pi = np.empty(capacity, dtype=np.int64)
    pj = np.empty(capacity, dtype=np.int64)
    count = 0
    buf = np.empty(256, dtype=np.int64)
    for i in range(n):
        c = cell_of[i]
        cx = c % nx
        cy = (c // nx) % ny
        cz = c // (nx * ny)
        nb = 0
        for dz in range(-1, 2):
            z = cz + dz
            if z < 0 or z >= nz:
                continue
            for dy in range(-1, 2):
                y = cy + dy
                if y < 0 or y >= ny:
                    continue
                for dx in range(-1, 2):
                    x = cx + dx
                    if x < 0 or x >= nx:
                        continue
                    cc = (z * ny + y) * nx + x
                    for k in range(start[cc], start[cc + 1]):
                        j = members[k]
                        if j <= i:
                            continue
                        reach = radius[i] + radius[j] + skin
                        ddx = pos[j, 0] - pos[i, 0]
                        ddy = pos[j, 1] - pos[i, 1]
                        ddz = pos[j, 2] - pos[i, 2]
                        if ddx * ddx + ddy * ddy + ddz * ddz < reach * reach:
                            if nb == buf.shape[0]:
                                bigger = np.empty(2 * nb, dtype=np.int64)
                                bigger[:nb] = buf
                                buf = bigger
                            buf[nb] = j
                            nb += 1
        if nb == 0:
            continue
        sel = np.sort(buf[:nb])
        if count + nb > capacity:
            capacity = 2 * (count + nb)
            new_i = np.empty(capacity, dtype=np.int64)
            new_j = np.empty(capacity, dtype=np.int64)
            new_i[:count] = pi[:count]
            new_j[:count] = pj[:count]
            pi = new_i
            pj = new_j
        for k in range(nb):
            pi[count] = i
            pj[count] = sel[k]
            count += 1
    return pi[:count].copy(), pj[:count].copy()


@njit(cache=True)
def csr(n, first, second):
    """Adjacency of n nodes from edges (first[e], second[e]): (ptr, edge, slot).

    The entries of node a are ``ptr[a]:ptr[a + 1]``, holding its edges in
    increasing edge index (``edge[k]``); ``slot[e, 0]`` and ``slot[e, 1]`` are
    the entries of edge e at ``first[e]`` and at ``second[e]``.  Kernels write
    each edge's action on each end into its entry, and every node then sums
    its own contiguous entries: a gather with no indirection.
    """
    m = first.shape[0]
    ptr = np.zeros(n + 1, dtype=np.int64)
    for e in range(m):
        ptr[first[e] + 1] += 1
        ptr[second[e] + 1] += 1
    for a in range(n):
        ptr[a + 1] += ptr[a]
    fill = ptr[:-1].copy()
    edge = np.empty(2 * m, dtype=np.int64)
    slot = np.empty((m, 2), dtype=np.int64)
    for e in range(m):
        a = first[e]
        edge[fill[a]] = e
        slot[e, 0] = fill[a]
        fill[a] += 1
        b = second[e]
        edge[fill[b]] = e
        slot[e, 1] = fill[b]
        fill[b] += 1
    return ptr, edge, slot


@njit(cache=True)
def unbonded(pi, pj, partner_ptr, partner):
    """Mask of the candidate pairs that are not joined by a bond (intact or broken)."""
    keep = np.ones(pi.shape[0], dtype=np.bool_)
    for p in range(pi.shape[0]):
        a = pi[p]
        b = pj[p]
        for k in range(partner_ptr[a], partner_ptr[a + 1]):
            if partner[k] == b:
                keep[p] = False
                break
    return keep


@njit(cache=True)
def carry_history(old_i, old_j, old_shear, old_touching, new_i, new_j):
    """Shear forces and contact states of the new pair list, copied where the pair persists."""
    shear = np.zeros((new_i.shape[0], 3))
    touching = np.zeros(new_i.shape[0], dtype=np.uint8)
    a = 0
    n_old = old_i.shape[0]
    for p in range(new_i.shape[0]):
        while a < n_old and (old_i[a] < new_i[p]
                             or (old_i[a] == new_i[p] and old_j[a] < new_j[p])):
            a += 1
        if a < n_old and old_i[a] == new_i[p] and old_j[a] == new_j[p]:
            shear[p, 0] = old_shear[a, 0]
            shear[p, 1] = old_shear[a, 1]
            shear[p, 2] = old_shear[a, 2]
            touching[p] = old_touching[a]
    return shear, touching


@njit(cache=True)
def near_plane(pos, radius, z_plane, side, skin):
    """Particles within ``skin`` of touching the plane z = z_plane (side +1: below, -1: above)."""
    out = np.empty(pos.shape[0], dtype=np.int64)
    count = 0
    for i in range(pos.shape[0]):
        if side > 0:
            gap = z_plane - (pos[i, 2] + radius[i])
        else:
            gap = (pos[i, 2] - radius[i]) - z_plane
        if gap < skin:
            out[count] = i
            count += 1
    return out[:count].copy()


@njit(cache=True)
def near_sphere(pos, radius, cx, cy, cz, big_radius, skin):
    """Particles within ``skin`` of touching the sphere of centre (cx, cy, cz)."""
    out = np.empty(pos.shape[0], dtype=np.int64)
    count = 0
    for i in range(pos.shape[0]):
        dx = pos[i, 0] - cx
        dy = pos[i, 1] - cy
        dz = pos[i, 2] - cz
        reach = big_radius + radius[i] + skin
        if dx * dx + dy * dy + dz * dz < reach * reach:
            out[count] = i
            count += 1
    return out[:count].copy()


@njit(cache=True)
def split_by_block(first, second, block_start):
    """Block ranges and cross-block list of edges sorted by their lower end.

    Edge e joins ``first[e]`` and ``second[e]``; edges must be sorted by
    ``min(first, second)``.  Returns ``(block_ptr, cross)``: the edges whose lower
    end lies in block t (particles ``block_start[t]:block_start[t + 1]``) are
    ``block_ptr[t]:block_ptr[t + 1]``, and ``cross`` lists, in increasing order,
    the edges whose two ends are in different blocks.
    """
    m = first.shape[0]
    nblk = block_start.shape[0] - 1
    block_ptr = np.zeros(nblk + 1, dtype=np.int64)
    cross = np.empty(m, dtype=np.int64)
    count = 0
    t = 0
    for e in range(m):
        lo = min(first[e], second[e])
        hi = max(first[e], second[e])
        while lo >= block_start[t + 1]:
            t += 1
            block_ptr[t] = e
        if hi >= block_start[t + 1]:
            cross[count] = e
            count += 1
    for u in range(t + 1, nblk + 1):
        block_ptr[u] = m
    return block_ptr, cross[:count].copy()


@njit(cache=True)
def carry_wall_shear(old_wall, old_shear, new_wall):
    """Wall shear forces of the new wall-candidate list, copied where the particle persists."""
    shear = np.zeros((new_wall.shape[0], 2))
    a = 0
    for u in range(new_wall.shape[0]):
        while a < old_wall.shape[0] and old_wall[a] < new_wall[u]:
            a += 1
        if a < old_wall.shape[0] and old_wall[a] == new_wall[u]:
            shear[u, 0] = old_shear[a, 0]
            shear[u, 1] = old_shear[a, 1]
    return shear


@njit(cache=True)
def rebuild(P, B, C, body, par, flag):
    """Verlet-list rebuild: unbonded candidate pairs (history carried over), body candidates."""
    skin = par[S.SKIN]
    n = P.pos.shape[0]
    ai, aj = build_pairs(P.pos, P.radius, skin)
    keep = unbonded(ai, aj, B.partner_ptr, B.partner)
    pi = ai[keep].astype(np.int32)
    pj = aj[keep].astype(np.int32)
    shear, touching = carry_history(C.i, C.j, C.shear, C.touching, pi, pj)
    npair = pi.shape[0]
    block_ptr, cross = split_by_block(pi, pj, P.block_start)
    xptr, _, xslot = csr(n, pi[cross], pj[cross])
    empty = np.zeros(0, dtype=np.int64)
    top = near_plane(P.pos, P.radius, body[S.TOP_Z], 1, skin) if flag[S.HAS_TOP] != 0 else empty
    bottom = (near_plane(P.pos, P.radius, body[S.BOT_Z], -1, skin) if flag[S.HAS_BOT] != 0
              else empty)
    ball = (near_sphere(P.pos, P.radius, body[S.BALL_X], body[S.BALL_Y], body[S.BALL_Z],
                        par[S.BALL_R], skin) if flag[S.HAS_BALL] != 0 else empty)
    wall = np.unique(np.concatenate((top, bottom, ball)))
    wall_shear = carry_wall_shear(C.wall, C.wall_shear, wall)
    # entries start at zero and are refilled at the next step; a persisting pair keeps its
    # contact state (touching, so that its force is cleared if it has separated, and its
    # slip state, as an ESyS interaction keeps m_is_slipping across neighbour searches)
    P.pos_ref[:, :] = P.pos
    body[S.REF_TOP] = body[S.TOP_Z]
    body[S.REF_BOT] = body[S.BOT_Z]
    body[S.REF_BALL_X] = body[S.BALL_X]
    body[S.REF_BALL_Y] = body[S.BALL_Y]
    body[S.REF_BALL_Z] = body[S.BALL_Z]
    return S.Contacts(pi, pj, shear, touching, np.zeros(npair), block_ptr,
                      cross.astype(np.int32), xptr, xslot.astype(np.int32),
                      np.zeros((2 * cross.shape[0], 6)), top, bottom, ball, wall,
                      np.searchsorted(wall, top), np.searchsorted(wall, bottom),
                      np.searchsorted(wall, ball), np.zeros((wall.shape[0], 6)), wall_shear)


@njit(cache=True)
def needs_rebuild(worst2, body, par, flag):
    """Something moved more than skin / 2 since the last build: a particle, a wall or the ball."""
    half = 0.5 * par[S.SKIN]
    if worst2 > half * half:
        return True
    if flag[S.HAS_TOP] != 0 and abs(body[S.TOP_Z] - body[S.REF_TOP]) > half:
        return True
    if flag[S.HAS_BOT] != 0 and abs(body[S.BOT_Z] - body[S.REF_BOT]) > half:
        return True
    if flag[S.HAS_BALL] != 0:
        dx = body[S.BALL_X] - body[S.REF_BALL_X]
        dy = body[S.BALL_Y] - body[S.REF_BALL_Y]
        dz = body[S.BALL_Z] - body[S.REF_BALL_Z]
        if dx * dx + dy * dy + dz * dz > half * half:
            return True
    return False
