"""Wadell roundness of the outline in the plane of maximum projection.

Wadell (1932) defined roundness on a particle's outline: the mean radius of
curvature of its corners over the radius of the largest inscribed circle,
``R = (1/N) sum_i r_i / R_ins``, a corner being a convex part of the outline
whose radius of curvature is smaller than ``R_ins``; visual charts (Krumbein
1941) and their computational successors apply it to the outline seen in the
plane of maximum projection, smoothed so that surface texture is not taken
for corners.  Here, step by step:

1. **Projection plane**: the long and intermediate axes ``L, I`` of the
   minimum-volume oriented bounding box (the plane of maximum projection of
   Sneed & Folk 1958); the view is along the short axis ``S``.
2. **Outline**: the boundary of the shadow, sampled at ``OUTLINE_SAMPLES``
   equally spaced directions ``theta_k`` about the projected centroid,
   ``theta = 0`` along ``L``: ``r(theta)`` is the farthest crossing of the ray
   with a projected *contour edge* (an edge between a face turned towards the
   viewer and one turned away; the shadow's boundary lies on those).  Exact at
   the sample directions; a shadow that is not star-shaped about its centroid
   is replaced by its radial envelope, which leaves its convex corners as
   they are.
3. **Smoothing at the chart's scale**: the closed polygon through the samples
   is convolved with a Gaussian of width ``sigma = ROUNDNESS_SCALE * D_o``
   along its arc length (``D_o`` the diameter of the circle of the outline's
   area), the curvature-scale-space construction of Mokhtarian & Mackworth
   (1992).  The derivatives of the smoothed curve are exact for the polygon:
   ``x'(s) = sum_j T_j [Phi((s - s_j)/sigma) - Phi((s - s_j+1)/sigma)]`` and
   ``x''(s) = sum_k (T_k - T_k-1) g(s - s_k)`` (``T_j`` the unit tangent of
   segment ``j``, ``Phi``/``g`` the Gaussian's distribution and density), so
   the curvature ``kappa = x' x x'' / |x'|^3`` at each sample depends on the
   outline only, not on where the polygon starts.
4. **Inscribed circle**: the largest circle inside the (unsmoothed) outline
   polygon: Voronoi vertices of the samples as candidates, the best polished
   by Nelder-Mead on the exact distance to the polygon's edges.
5. **Corners**: maximal runs of samples with ``kappa > 1 / R_ins``; a corner's
   radius is its length over its turning angle, ``r_i = int ds / int kappa ds``
   along the smoothed curve (a circular arc of radius r gives r exactly).
   Roundness is ``(1/N) sum_i r_i / R_ins`` over the ``N`` corners, and 1 when
   there is none.

A sphere's or a disk's outline is a circle (roundness 1); an ellipsoid's an
ellipse, whose two corners around the ends of its long axis follow from the
ellipse's curvature; a cube with edges rounded to radius r seen along an axis
is a square with corners of radius r (roundness ``2 r / s``).
"""

from __future__ import annotations

import numpy as np

#: Directions of the outline samples (even, so a reversed axis maps the grid onto itself).
OUTLINE_SAMPLES = 1024
#: Voronoi vertices measured exactly as inscribed-circle candidates
INSCRIBED_CANDIDATES = 16
#: Gaussian smoothing width over the outline's equivalent diameter: the chart's
#: scale (comparable to the LOESS span of 0.07 of the outline that Zheng & Hryciw
#: 2015 smooth with), and the default, at which only corners sharp against the
#: whole outline count, as the paper's roundness 0.97 +- 0.03 implies
#: (docs/decisions.md, "Roughness and roundness").
CHART_SCALE = 0.05
ROUNDNESS_SCALE = 0.3


def contour_edges(mesh, view: np.ndarray) -> np.ndarray:
    """Vertex pairs of the edges between a face turned towards ``view`` and one
    turned away (or edge-on), the only edges the shadow's boundary can lie on."""
    facing = np.asarray(mesh.face_normals) @ np.asarray(view, dtype=float)
    pairs = np.asarray(mesh.face_adjacency)
    a, b = facing[pairs[:, 0]], facing[pairs[:, 1]]
    turning = (np.minimum(a, b) <= 0.0) & (np.maximum(a, b) >= 0.0)
    return np.asarray(mesh.face_adjacency_edges)[turning]


def polar_outline(points_2d: np.ndarray, edges: np.ndarray,
                  samples: int = OUTLINE_SAMPLES) -> np.ndarray:
    """Farthest crossing ``r(theta_k)`` of each ray ``theta_k = 2 pi k / samples``
    from the origin with the segments ``points_2d[edges]``.

    Each segment is visited only at the sample directions inside its angular
    span (it cannot cross the others); a segment through the origin spans
    half a turn and is skipped (it lies inside the shadow).
    """
    from shapematters.errors import MeshError

    p, q = points_2d[edges[:, 0]], points_2d[edges[:, 1]]
    a0 = np.arctan2(p[:, 1], p[:, 0])
    span = np.angle(np.exp(1j * (np.arctan2(q[:, 1], q[:, 0]) - a0)))  # in (-pi, pi]
    lo = np.where(span >= 0, a0, a0 + span)
    width = np.abs(span)
    keep = width < np.pi * (1 - 1e-9)
    step = 2.0 * np.pi / samples
    first = np.ceil(lo[keep] / step).astype(np.int64)
    last = np.floor((lo[keep] + width[keep]) / step).astype(np.int64)
    count = np.maximum(last - first + 1, 0)
    seg = np.repeat(np.flatnonzero(keep), count)
    k = np.repeat(first, count) + (np.arange(count.sum()) - np.repeat(np.cumsum(count) - count,
                                                                    count))
    direction = np.column_stack([np.cos(k * step), np.sin(k * step)])
    d = q[seg] - p[seg]
    denom = direction[:, 0] * d[:, 1] - direction[:, 1] * d[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = (p[seg, 0] * d[:, 1] - p[seg, 1] * d[:, 0]) / denom
    ok = np.isfinite(rho) & (rho > 0)
    radius = np.zeros(samples)
    np.maximum.at(radius, np.mod(k[ok], samples), rho[ok])
    if not (radius > 0).all():
        raise MeshError("the projected outline does not surround the centroid; "
                        "the mesh is not a single closed body around its centre")
    return radius


def smoothed_curvature(outline: np.ndarray, sigma: float) -> np.ndarray:
    """Curvature (1/mm) of the closed polygon ``outline`` (n, 2;
    counter-clockwise) smoothed with a Gaussian of width ``sigma`` along its
    arc length, at its own vertices: ``kappa(s_j) = sum_k delta_k g(s_j - s_k)``,
    ``delta_k`` the turning angle at vertex ``k`` (the polygon's curvature is
    the sum of these point masses) and ``g`` the Gaussian density."""
    seg = np.roll(outline, -1, axis=0) - outline
    length = np.linalg.norm(seg, axis=1)
    incoming = np.roll(seg, 1, axis=0)
    turning = np.arctan2(incoming[:, 0] * seg[:, 1] - incoming[:, 1] * seg[:, 0],
                         np.einsum("ij,ij->i", incoming, seg))
    s = np.concatenate([[0.0], np.cumsum(length)[:-1]])
    perimeter = float(length.sum())
    offset = s[:, None] - s[None, :]
    offset -= perimeter * np.round(offset / perimeter)  # one period: sigma << perimeter
    gauss = np.exp(-0.5 * (offset / sigma) ** 2) / (sigma * np.sqrt(2.0 * np.pi))
    return gauss @ turning


def _segment_clearance(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from each point of ``x`` (m, 2) to the nearest segment ``a b`` (n, 2)."""
    d = b - a
    t = np.clip(np.einsum("mnj,nj->mn", x[:, None, :] - a[None], d) / np.einsum("nj,nj->n", d, d),
                0.0, 1.0)
    nearest = a[None] + t[..., None] * d[None]
    return np.sqrt(((x[:, None, :] - nearest) ** 2).sum(axis=2)).min(axis=1)


def _inside_star(points: np.ndarray, outline: np.ndarray) -> np.ndarray:
    """Whether ``points`` lie inside a polygon that is star-shaped about the
    origin with vertices at equally spaced angles (as :func:`projected_outline`
    returns): inside the segment spanning each point's direction."""
    n = len(outline)
    phi = np.mod(np.arctan2(points[:, 1], points[:, 0]), 2.0 * np.pi)
    k = np.minimum((phi / (2.0 * np.pi / n)).astype(np.int64), n - 1)
    a, b = outline[k], outline[(k + 1) % n]
    side = (b[:, 0] - a[:, 0]) * (points[:, 1] - a[:, 1]) - \
        (b[:, 1] - a[:, 1]) * (points[:, 0] - a[:, 0])
    return side > 0


def inscribed_circle(outline: np.ndarray) -> tuple[np.ndarray, float]:
    """Largest circle inside the closed outline of :func:`projected_outline`:
    ``(centre, radius)``.  Candidates are the Voronoi vertices of the outline's
    samples (the centres of empty circles through three of them); the best is
    polished by Nelder-Mead on the exact distance to the outline's edges, the
    simplex along the frame's axes, so the result moves with the outline."""
    from scipy.optimize import minimize
    from scipy.spatial import Voronoi, cKDTree

    a, b = outline, np.roll(outline, -1, axis=0)
    candidates = Voronoi(outline).vertices
    candidates = candidates[_inside_star(candidates, outline)]
    if len(candidates) == 0:  # pragma: no cover - the centroid's outline has an inside
        candidates = np.zeros((1, 2))
    # a Voronoi vertex's distance to its nearest sample bounds its clearance
    # from above: keep the few best, then measure them exactly
    bound, _ = cKDTree(outline).query(candidates)
    candidates = candidates[np.argsort(-bound, kind="stable")[:INSCRIBED_CANDIDATES]]
    clearance = _segment_clearance(candidates, a, b)
    start = candidates[int(np.argmax(clearance))]
    radius0 = float(clearance.max())

    def negative_clearance(x):
        inside = _inside_star(x[None], outline)[0]
        distance = _segment_clearance(x[None], a, b)[0]
        return -distance if inside else distance

    result = minimize(negative_clearance, start, method="Nelder-Mead",
                      options={"initial_simplex": np.vstack([start, start + 0.02 * radius0
                                                             * np.eye(2)]),
                               "xatol": 1e-9 * radius0, "fatol": 1e-12 * radius0})
    centre = np.asarray(result.x) if -result.fun > radius0 else start
    return centre, float(-negative_clearance(centre))


def corner_radii(curvature: np.ndarray, threshold: float) -> np.ndarray:
    """Radius ``1 / max kappa`` of each maximal circular run of samples with
    curvature above ``threshold`` (the corner's tightest osculating circle)."""
    corner = curvature > threshold
    if not corner.any():
        return np.zeros(0)
    if corner.all():
        return np.array([1.0 / curvature.max()])
    # rotate so that the sequence starts outside a corner, then split into runs
    start = int(np.flatnonzero(~corner)[0])
    corner, kappa = np.roll(corner, -start), np.roll(curvature, -start)
    edges = np.diff(corner.astype(np.int8), prepend=0, append=0)
    begins, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return np.array([1.0 / kappa[i:j].max() for i, j in zip(begins, ends, strict=True)])


def projected_outline(mesh, centre: np.ndarray, frame: np.ndarray,
                      samples: int = OUTLINE_SAMPLES) -> np.ndarray:
    """The outline (samples, 2; mm, counter-clockwise about ``centre``) of the
    shadow of ``mesh`` along ``frame[2]``, in the coordinates ``(frame[0], frame[1])``."""
    frame = np.asarray(frame, dtype=float)
    local = (np.asarray(mesh.vertices, dtype=float) - centre) @ frame[:2].T
    radius = polar_outline(local, contour_edges(mesh, frame[2]), samples)
    theta = 2.0 * np.pi * np.arange(samples) / samples
    return radius[:, None] * np.column_stack([np.cos(theta), np.sin(theta)])


def outline_roundness(outline: np.ndarray, scale: float = ROUNDNESS_SCALE) -> dict:
    """Wadell roundness of a closed outline (n, 2; counter-clockwise): the mean
    over its corners of ``r_i / R_ins`` (1 without corners), with its parts:
    ``{"roundness", "inscribed_radius", "corner_radii", "sigma"}``."""
    area = 0.5 * float(np.sum(outline[:, 0] * np.roll(outline[:, 1], -1)
                              - np.roll(outline[:, 0], -1) * outline[:, 1]))
    sigma = scale * 2.0 * np.sqrt(area / np.pi)
    curvature = smoothed_curvature(outline, sigma)
    _, r_ins = inscribed_circle(outline)
    radii = corner_radii(curvature, 1.0 / r_ins)
    roundness = float(np.mean(radii) / r_ins) if len(radii) else 1.0
    return {"roundness": roundness, "inscribed_radius": r_ins, "corner_radii": radii,
            "sigma": sigma}


def projection_roundness(mesh, centre: np.ndarray, frame: np.ndarray,
                         scale: float = ROUNDNESS_SCALE) -> float:
    """Wadell roundness of the outline of ``mesh`` in its plane of maximum
    projection: ``frame`` rows are the oriented box's ``L, I, S`` axes,
    ``centre`` the solid's centroid."""
    return outline_roundness(projected_outline(mesh, centre, frame), scale)["roundness"]
