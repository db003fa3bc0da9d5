"""Form roughness: RMS deviation of the surface from a least-squares reference form.

The paper's RMS roughness (1.32 +- 0.41 mm on rocks of 10 mm miniball radius)
is far larger than surface texture: it measures how far the surface departs
from a smooth *form*.  Two forms are offered (``reference``):

* ``"sphere"`` (the default of :func:`~shapematters.descriptors.compute`): the
  surface's **least-squares sphere**, centre and radius minimising the
  area-weighted squared radial residuals (the reference feature of ISO
  12181-1's roundness deviation, in 3-D).  Heights are radial distances from
  it, so elongation and flatness count with relief; this is the reference
  whose magnitudes are the paper's (the D20 x H10 disk scores 1.58 mm;
  the paper's Table 1 1.32 +- 0.41 mm).
* ``"ellipsoid"``: the body's **equivalent (Legendre) ellipsoid**, same
  centroid and second-moment tensor ``C = int (x - x0)(x - x0)^T dV``; a solid
  ellipsoid has ``C = V/5 diag(a^2, b^2, c^2)``, so the semi-axes are
  ``sqrt(5 lambda_k / V)`` (the ellipsoid the Masad angularity index compares
  against too).  Heights are signed Euclidean distances to it (positive
  outside), the closest point found by Eberly's root of the ellipsoid's
  distance equation ("Distance from a point to an ellipse, an ellipsoid, or a
  hyperellipsoid", Geometric Tools, 2013).  Only relief counts.

``Sq`` and ``Sa`` are the area-weighted RMS and mean absolute height about
the mean height (ISO 25178-2 on a form-removed surface; removing the mean
makes the ellipsoid's sizing irrelevant, and the least-squares sphere's
residuals have zero mean already).  The surface integral is the interior
three-point rule (exact for quadratics on each triangle) on the faces split
to edges of at most ``d_eq / 10`` (:data:`FORM_EDGE_DIVISOR`), so a coarse
prism (a 32-gon disk) is integrated as accurately as a fine scan: the disk's
Sq moves by 1e-4 relative between that and ``d_eq / 80``.
"""

from __future__ import annotations

import numpy as np

#: iteration cap of the ellipsoid distance root (safeguarded Newton; bisection
#: alone would converge in float64 within 80)
ROOT_STEPS = 100
#: the quadrature splits faces to edges of at most d_eq / this
FORM_EDGE_DIVISOR = 10.0


def equivalent_ellipsoid(moments: dict) -> tuple[np.ndarray, np.ndarray]:
    """Semi-axes (mm, ascending eigenvalue order) and axes (rows) of the
    ellipsoid with the body's second moments: a solid ellipsoid has
    ``int r r^T dV = V/5 diag(a^2, b^2, c^2)``, so ``a_k = sqrt(5 lambda_k / V)``
    (the Legendre ellipsoid)."""
    lam, vec = np.linalg.eigh(moments["covariance"])
    return np.sqrt(5.0 * np.clip(lam, 0, None) / moments["volume"]), vec.T


def ellipsoid_signed_distance(points: np.ndarray, semi_axes: np.ndarray) -> np.ndarray:
    """Signed distance (positive outside) from ``points`` to the axis-aligned
    ellipsoid ``sum_i x_i^2 / e_i^2 = 1`` centred at the origin.

    The closest point is ``x_i = e_i^2 y_i / (t + e_i^2)`` with ``t`` the root
    of ``F(t) = sum_i (e_i y_i / (t + e_i^2))^2 - 1`` in ``(-e_min^2, inf)``
    (``F`` decreases there; ``t > 0`` outside, ``t < 0`` inside), found by
    safeguarded Newton (:func:`~shapematters.descriptors._kernels.ellipsoid_distance`).
    A point in the plane of the longer axes and inside the ellipsoid's focal
    region has no such root: its closest points lie off the plane, at
    ``x_i = e_i^2 y_i / (e_i^2 - e_min^2)`` and
    ``x_min^2 = e_min^2 (1 - sum_i (x_i / e_i)^2)`` (Eberly 2013).
    """
    from shapematters.descriptors._kernels import ellipsoid_distance

    e = np.asarray(semi_axes, dtype=float)
    y = np.abs(np.ascontiguousarray(points, dtype=float))
    out = ellipsoid_distance(y, e, ROOT_STEPS)
    flat = np.isnan(out)
    if flat.any():
        e2 = e * e
        shortest = np.isclose(e2, e2.min(), rtol=1e-12, atol=0.0)
        inner = np.zeros((int(flat.sum()), 3))
        longer = ~shortest
        inner[:, longer] = e2[longer] * y[flat][:, longer] / (e2[longer] - e2.min())
        rest = np.clip(1.0 - np.sum((inner[:, longer] / e[longer]) ** 2, axis=1), 0.0, None)
        # the shortest-axis coordinates share the remaining length (one axis in practice)
        inner[:, shortest] = (np.sqrt(rest / shortest.sum())[:, None] * e[shortest])
        out[flat] = -np.linalg.norm(y[flat] - inner, axis=1)
    return out


#: barycentric coordinates of the interior three-point rule (Strang & Fix 1973),
#: exact for quadratic integrands on a triangle, each point weighing a third
THREE_POINT_RULE = np.array([[2 / 3, 1 / 6, 1 / 6], [1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 6, 2 / 3]])


def surface_quadrature(vertices: np.ndarray, faces: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Quadrature points of a triangle mesh's surface and their weights (mm^2):
    three interior points per face, a third of its area each
    (:data:`THREE_POINT_RULE`)."""
    tri = vertices[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    points = np.einsum("qk,fkj->fqj", THREE_POINT_RULE, tri).reshape(-1, 3)
    return points, np.repeat(area / 3.0, 3)


def form_heights(vertices: np.ndarray, faces: np.ndarray, moments: dict
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Signed heights (mm) of the surface above the equivalent ellipsoid at the
    quadrature points of :func:`surface_quadrature`, and their weights (mm^2)."""
    semi, axes = equivalent_ellipsoid(moments)
    points, weights = surface_quadrature(vertices, faces)
    local = (points - moments["centroid"]) @ axes.T
    return ellipsoid_signed_distance(local, semi), weights


def least_squares_sphere(points: np.ndarray, weights: np.ndarray, start: np.ndarray
                         ) -> tuple[np.ndarray, float]:
    """Centre and radius minimising ``sum_q w_q (|x_q - c| - r)^2`` (the
    geometric least-squares sphere of ISO 12181's reference circle, in 3-D):
    Gauss-Newton from ``start`` (the centroid), ``r`` the weighted mean
    distance at every step, until the centre moves by < 1e-12 of the radius."""
    centre = np.asarray(start, dtype=float).copy()
    w = weights / weights.sum()
    for _ in range(50):
        offset = points - centre
        dist = np.linalg.norm(offset, axis=1)
        radius = float(np.sum(w * dist))
        unit = offset / dist[:, None]
        residual = dist - radius
        # d residual / d centre = -unit + (weighted mean of unit): the r update is exact
        jac = -unit + np.sum(w[:, None] * unit, axis=0)
        step = np.linalg.solve(jac.T @ (w[:, None] * jac), -(jac.T @ (w * residual)))
        centre += step
        if np.linalg.norm(step) < 1e-12 * radius:
            break
    dist = np.linalg.norm(points - centre, axis=1)
    return centre, float(np.sum(w * dist))


def sphere_heights(vertices: np.ndarray, faces: np.ndarray, moments: dict
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Signed heights (mm) of the surface above its least-squares sphere at the
    quadrature points of :func:`surface_quadrature`, and their weights (mm^2)."""
    points, weights = surface_quadrature(vertices, faces)
    centre, radius = least_squares_sphere(points, weights, moments["centroid"])
    return np.linalg.norm(points - centre, axis=1) - radius, weights


def form_roughness(vertices: np.ndarray, faces: np.ndarray, moments: dict,
                   reference: str = "ellipsoid") -> dict:
    """``{"sq", "sa"}`` (mm) of the surface about its ``reference`` form
    (``"sphere"`` or ``"ellipsoid"``, see the module docstring).

    ``vertices, faces`` should already be refined so that no edge is long
    against the specimen (see the module docstring); ``moments`` is
    :func:`shapematters.descriptors.geometry.second_moments` of the solid.
    """
    if reference == "sphere":
        h, w = sphere_heights(vertices, faces, moments)
    elif reference == "ellipsoid":
        h, w = form_heights(vertices, faces, moments)
    else:
        raise ValueError(f"reference must be 'sphere' or 'ellipsoid', got {reference!r}")
    hbar = float(np.sum(w * h) / np.sum(w))
    dev = h - hbar
    return {"sq": float(np.sqrt(np.sum(w * dev**2) / np.sum(w))),
            "sa": float(np.sum(w * np.abs(dev)) / np.sum(w))}
