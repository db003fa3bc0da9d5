"""Numba kernels of the descriptors (compiled once, cached on disk)."""

from __future__ import annotations

import numpy as np
from numba import njit

_R = np.sqrt(0.5)
#: the eight directions of the Akl-Toussaint octagon, counter-clockwise
_OCTAGON_DIRECTIONS = np.array([[1.0, 0.0], [_R, _R], [0.0, 1.0], [-_R, _R],
                                [-1.0, 0.0], [-_R, -_R], [0.0, -1.0], [_R, -_R]])


@njit(cache=True)
def _cross(ox, oy, ax, ay, bx, by):
    return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox)


@njit(cache=True)
def _hull_2d(xs, ys, out):
    """Convex hull of (xs, ys) by Andrew's monotone chain, counter-clockwise,
    collinear points dropped; writes ``m`` vertices to ``out`` and returns m."""
    n = xs.shape[0]
    order = np.argsort(xs)
    # lexicographic (x, then y) order: sort runs of equal x by y
    i = 0
    while i < n:
        j = i + 1
        while j < n and xs[order[j]] == xs[order[i]]:
            j += 1
        if j - i > 1:
            run = order[i:j].copy()
            order[i:j] = run[np.argsort(ys[run])]
        i = j
    m = 0
    for idx in range(n):
        px, py = xs[order[idx]], ys[order[idx]]
        while m >= 2 and _cross(out[m - 2, 0], out[m - 2, 1], out[m - 1, 0], out[m - 1, 1],
                                px, py) <= 0:
            m -= 1
        out[m, 0] = px
        out[m, 1] = py
        m += 1
    lower = m + 1
    for idx in range(n - 2, -1, -1):
        px, py = xs[order[idx]], ys[order[idx]]
        while m >= lower and _cross(out[m - 2, 0], out[m - 2, 1], out[m - 1, 0],
                                    out[m - 1, 1], px, py) <= 0:
            m -= 1
        out[m, 0] = px
        out[m, 1] = py
        m += 1
    return m - 1  # the last point repeats the first


@njit(cache=True)
def face_flush_boxes(points, normals):
    """For each unit ``normal``: the volume of the smallest box with one face
    perpendicular to it, and that box's first in-plane axis.

    The hull of the points projected on the plane is found by Andrew's
    monotone chain (after the Akl-Toussaint octagon filter discards the
    points that cannot be on it); the minimum-area rectangle then has a side
    flush with a hull edge (Freeman & Shapira 1975), so every edge direction
    is tried.
    """
    n_pts = points.shape[0]
    k = normals.shape[0]
    volumes = np.empty(k)
    first_axes = np.empty((k, 3))
    xs = np.empty(n_pts)
    ys = np.empty(n_pts)
    fx = np.empty(n_pts)
    fy = np.empty(n_pts)
    hull = np.empty((2 * n_pts + 1, 2))
    octagon = np.empty((8, 2))
    dirs = _OCTAGON_DIRECTIONS
    for t in range(k):
        n = normals[t]
        axis = 0
        if abs(n[1]) < abs(n[axis]):
            axis = 1
        if abs(n[2]) < abs(n[axis]):
            axis = 2
        helper = np.zeros(3)
        helper[axis] = 1.0
        u = np.cross(n, helper)
        u /= np.sqrt(u[0] ** 2 + u[1] ** 2 + u[2] ** 2)
        v = np.cross(n, u)
        zmin, zmax = np.inf, -np.inf
        for i in range(n_pts):
            p = points[i]
            xs[i] = p[0] * u[0] + p[1] * u[1] + p[2] * u[2]
            ys[i] = p[0] * v[0] + p[1] * v[1] + p[2] * v[2]
            z = p[0] * n[0] + p[1] * n[1] + p[2] * n[2]
            zmin = min(zmin, z)
            zmax = max(zmax, z)
        # Akl-Toussaint: extreme points in eight directions
        for e in range(8):
            best = -np.inf
            for i in range(n_pts):
                s = xs[i] * dirs[e, 0] + ys[i] * dirs[e, 1]
                if s > best:
                    best = s
                    octagon[e, 0] = xs[i]
                    octagon[e, 1] = ys[i]
        kept = 0
        for i in range(n_pts):
            inside = True
            for e in range(8):
                ax, ay = octagon[e, 0], octagon[e, 1]
                bx, by = octagon[(e + 1) % 8, 0], octagon[(e + 1) % 8, 1]
                if ax == bx and ay == by:
                    continue
                if _cross(ax, ay, bx, by, xs[i], ys[i]) <= 0:
                    inside = False
                    break
            if not inside:
                fx[kept] = xs[i]
                fy[kept] = ys[i]
                kept += 1
        m = _hull_2d(fx[:kept], fy[:kept], hull)
        best_area = np.inf
        best_dx, best_dy = 1.0, 0.0
        for e in range(m):
            dx = hull[e + 1, 0] - hull[e, 0]
            dy = hull[e + 1, 1] - hull[e, 1]
            length = np.sqrt(dx * dx + dy * dy)
            if length == 0.0:
                continue
            dx /= length
            dy /= length
            amin, amax, cmin, cmax = np.inf, -np.inf, np.inf, -np.inf
            for q in range(m):
                a = hull[q, 0] * dx + hull[q, 1] * dy
                c = -hull[q, 0] * dy + hull[q, 1] * dx
                amin = min(amin, a)
                amax = max(amax, a)
                cmin = min(cmin, c)
                cmax = max(cmax, c)
            area = (amax - amin) * (cmax - cmin)
            if area < best_area:
                best_area = area
                best_dx, best_dy = dx, dy
        if m < 3:
            best_area = 0.0
        volumes[t] = best_area * (zmax - zmin)
        for d in range(3):
            first_axes[t, d] = best_dx * u[d] + best_dy * v[d]
    return volumes, first_axes


@njit(cache=True)
def _closest_on_triangle(p, a, b, c):
    """Closest point to ``p`` on triangle ``abc`` (Ericson, Real-Time Collision
    Detection, 5.1.5)."""
    ab = b - a
    ac = c - a
    ap = p - a
    d1 = ab @ ap
    d2 = ac @ ap
    if d1 <= 0.0 and d2 <= 0.0:
        return a
    bp = p - b
    d3 = ab @ bp
    d4 = ac @ bp
    if d3 >= 0.0 and d4 <= d3:
        return b
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        return a + (d1 / (d1 - d3)) * ab
    cp = p - c
    d5 = ab @ cp
    d6 = ac @ cp
    if d6 >= 0.0 and d5 <= d6:
        return c
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        return a + (d2 / (d2 - d6)) * ac
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b)
    denom = 1.0 / (va + vb + vc)
    return a + ab * (vb * denom) + ac * (vc * denom)


@njit(cache=True)
def nearest_triangle(point, triangles, subset):
    """Distance from ``point`` to the nearest of ``triangles[subset]`` (all when
    ``subset`` is empty), that triangle's index and the closest point on it."""
    best = np.inf
    best_index = -1
    best_point = np.zeros(3)
    count = subset.shape[0] if subset.shape[0] > 0 else triangles.shape[0]
    for s in range(count):
        t = subset[s] if subset.shape[0] > 0 else s
        q = _closest_on_triangle(point, triangles[t, 0], triangles[t, 1], triangles[t, 2])
        d = np.sqrt(((point - q) ** 2).sum())
        if d < best:
            best = d
            best_index = t
            best_point = q
    return best, best_index, best_point


@njit(cache=True)
def ellipsoid_distance(points, semi_axes, steps):
    """Signed distance (positive outside) from each row of ``points`` (first
    octant) to the axis-aligned ellipsoid with ``semi_axes``.

    Root of ``F(t) = sum_i (e_i y_i / (t + e_i^2))^2 - 1`` on
    ``(-e_min^2, e_max |y|]``, where ``F`` decreases and is convex: Newton
    steps kept inside a shrinking bracket, a bisection whenever a step would
    leave it (at most ``steps`` iterations; typically 6-12).  Rows whose root
    is not bracketed (inside the focal region, in the plane of the longer
    axes) get NaN: the caller solves them in closed form (see
    :func:`shapematters.descriptors.form.ellipsoid_signed_distance`).  A loop
    per point: numpy's bisection spent 0.3 s per 14k-face rock in temporaries.
    """
    n = points.shape[0]
    out = np.empty(n)
    e2 = semi_axes * semi_axes
    e_min2 = e2.min()
    e_max = semi_axes.max()
    for p in range(n):
        a0 = semi_axes[0] * abs(points[p, 0])
        a1 = semi_axes[1] * abs(points[p, 1])
        a2 = semi_axes[2] * abs(points[p, 2])
        lo = -e_min2
        hi = e_max * np.sqrt(points[p, 0] ** 2 + points[p, 1] ** 2 + points[p, 2] ** 2)
        probe = lo + 1e-15 * e_min2
        q0, q1, q2 = a0 / (probe + e2[0]), a1 / (probe + e2[1]), a2 / (probe + e2[2])
        if not q0 * q0 + q1 * q1 + q2 * q2 > 1.0:
            out[p] = np.nan
            continue
        t = 0.5 * (lo + hi) if hi > 0.0 else 0.0
        for _ in range(steps):
            q0, q1, q2 = a0 / (t + e2[0]), a1 / (t + e2[1]), a2 / (t + e2[2])
            f = q0 * q0 + q1 * q1 + q2 * q2 - 1.0
            if f > 0.0:
                lo = t
            else:
                hi = t
            slope = -2.0 * (q0 * q0 / (t + e2[0]) + q1 * q1 / (t + e2[1])
                            + q2 * q2 / (t + e2[2]))
            step = t - f / slope
            if not (lo < step < hi):
                step = 0.5 * (lo + hi)
            if abs(step - t) <= 1e-15 * (abs(t) + e_min2):
                t = step
                break
            t = step
        y0, y1, y2 = abs(points[p, 0]), abs(points[p, 1]), abs(points[p, 2])
        d0 = y0 * t / (t + e2[0])
        d1 = y1 * t / (t + e2[1])
        d2 = y2 * t / (t + e2[2])
        d = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        out[p] = d if t >= 0.0 else -d
    return out
