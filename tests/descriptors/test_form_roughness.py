"""Form roughness (Sq and Sa about the least-squares sphere or the equivalent
ellipsoid) against analytic answers.

Each expected value is computed here from the shape's own formula, by
quadrature over its exact surface (not from the mesh the code measures); each
tolerance says where it comes from.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.polynomial.legendre import leggauss
from scipy.optimize import minimize_scalar

from shapematters.descriptors import compute, form, library, shapes


def _brute_distance(point, semi):
    """Signed distance to an ellipsoid by minimising over its two angles from a grid."""
    from scipy.optimize import minimize

    def squared(angles):
        th, ph = angles
        x = semi * np.array([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)])
        return float(np.sum((x - point) ** 2))

    best = min((minimize(squared, [th, ph], method="Nelder-Mead",
                         options={"xatol": 1e-12, "fatol": 1e-16, "maxiter": 4000})
                for th in np.linspace(0.2, 2.9, 5) for ph in np.linspace(0.0, 6.0, 7)),
               key=lambda r: r.fun)
    inside = np.sum((point / semi) ** 2) < 1.0
    return -math.sqrt(best.fun) if inside else math.sqrt(best.fun)


def test_unknown_reference_is_refused():
    with pytest.raises(ValueError, match="reference must be"):
        form.form_roughness(np.eye(3), np.array([[0, 1, 2]]), {}, reference="cube")


def test_ellipsoid_distance_matches_brute_force_minimisation():
    """Outside, inside and in the plane of the two long axes inside the focal
    ellipse (where the closed form applies): 1e-7 mm, the brute force's accuracy."""
    rng = np.random.default_rng(3)
    semi = np.array([10.0, 7.0, 5.0])
    points = rng.normal(size=(24, 3)) * 6.0
    points[:4, 2] = 0.0           # in the long axes' plane ...
    points[:4, :2] *= 0.25        # ... inside the focal ellipse: closed-form branch
    got = form.ellipsoid_signed_distance(points, semi)
    expected = np.array([_brute_distance(p, semi) for p in points])
    assert np.abs(got - expected).max() < 1e-7
    assert (got[:4] < 0).all()


def test_sphere_and_ellipsoid_score_zero():
    """Every vertex lies on the surface; the faces' chords sit inside by at most
    their sagitta (edge^2 / 8 rho, about 0.01 mm here), so Sq < 0.005 mm: a
    sphere about either reference, an ellipsoid about its own."""
    sphere = shapes.sphere(10.0, subdivisions=4)
    ellipsoid = shapes.ellipsoid((10.0, 7.0, 5.0), 4)
    for mesh, reference in ((sphere, "sphere"), (sphere, "ellipsoid"), (ellipsoid, "ellipsoid")):
        values = compute(mesh, roughness=reference)
        assert values["rms_roughness"] < 5e-3
        assert values["mean_roughness_sa"] <= values["rms_roughness"]


def _ellipsoid_radius_sd(a, b, c, n=400):
    """Area-weighted mean and SD of |x| over the exact ellipsoid (midpoint rule
    in the polar angles with the exact area element)."""
    u = (np.arange(n) + 0.5) * np.pi / n
    w = (np.arange(2 * n) + 0.5) * np.pi / n
    uu, ww = np.meshgrid(u, w, indexing="ij")
    ru = np.stack([a * np.cos(uu) * np.cos(ww), b * np.cos(uu) * np.sin(ww), -c * np.sin(uu)])
    rw = np.stack([-a * np.sin(uu) * np.sin(ww), b * np.sin(uu) * np.cos(ww), 0 * uu])
    d_area = np.linalg.norm(np.cross(ru, rw, axis=0), axis=0)
    radius = np.sqrt((a * np.sin(uu) * np.cos(ww)) ** 2 + (b * np.sin(uu) * np.sin(ww)) ** 2
                     + (c * np.cos(uu)) ** 2)
    mean = np.sum(d_area * radius) / d_area.sum()
    return math.sqrt(np.sum(d_area * (radius - mean) ** 2) / d_area.sum())


def test_ellipsoid_about_its_least_squares_sphere():
    """A centrally symmetric body's least-squares sphere is centred on its
    centroid with the mean radius, so Sq is the SD of |x| over the surface:
    1.545 mm for 10 x 7 x 5 by quadrature.  The icosphere image's chords
    (20 480 faces) are inside by < 0.003 mm: 2e-3."""
    expected = _ellipsoid_radius_sd(10.0, 7.0, 5.0)
    value = compute(shapes.ellipsoid((10.0, 7.0, 5.0), 5))["rms_roughness"]
    assert value == pytest.approx(expected, rel=2e-3)


def test_least_squares_sphere_is_found_off_centre():
    """A sphere moved off the centroid of a shifted sampling: the fit finds its
    centre and radius to 1e-9."""
    rng = np.random.default_rng(0)
    direction = rng.normal(size=(500, 3))
    points = 3.0 * direction / np.linalg.norm(direction, axis=1, keepdims=True) + [1.0, 2.0, -1]
    centre, radius = form.least_squares_sphere(points, np.ones(500), np.zeros(3))
    assert np.allclose(centre, [1.0, 2.0, -1.0], atol=1e-9) and radius == pytest.approx(3.0)


def _rounded_cube_distance_moments(edge, radius, n=64):
    """Area, mean and SD of |x| over the exact rounded cube (Gauss-Legendre on
    its 6 flats, 12 quarter cylinders and 8 sphere octants)."""
    h = edge / 2 - radius
    x, w = leggauss(n)
    parts = []
    u = h * x
    uu, vv = np.meshgrid(u, u)
    parts.append((6, np.outer(w, w) * h * h, np.sqrt((edge / 2) ** 2 + uu**2 + vv**2)))
    z, phi = h * x, (x + 1) * np.pi / 4
    zz, pp = np.meshgrid(z, phi)
    parts.append((12, np.outer(w * np.pi / 4, w * h) * radius,
                  np.sqrt((h + radius * np.cos(pp)) ** 2 + (h + radius * np.sin(pp)) ** 2
                          + zz**2)))
    tt, pp = np.meshgrid((x + 1) * np.pi / 4, phi)
    parts.append((8, np.outer(w * np.pi / 4, w * np.pi / 4) * radius**2 * np.sin(tt),
                  np.sqrt((h + radius * np.sin(tt) * np.cos(pp)) ** 2
                          + (h + radius * np.sin(tt) * np.sin(pp)) ** 2
                          + (h + radius * np.cos(tt)) ** 2)))
    m0 = sum(k * wt.sum() for k, wt, _ in parts)
    m1 = sum(k * (wt * d).sum() for k, wt, d in parts)
    m2 = sum(k * (wt * d * d).sum() for k, wt, d in parts)
    return m0, m1 / m0, math.sqrt(m2 / m0 - (m1 / m0) ** 2)


def test_rounded_cube_sq_is_the_sd_of_the_distance_from_its_centre():
    """By cubic symmetry the equivalent ellipsoid is a sphere about the centre,
    so the height is |x| - R_E and Sq (mean removed) is the area-weighted SD of
    |x|.  The mesh's vertices lie on the surface, its chords cut the curved
    parts by edge^2 / 8r: Sq within 0.5 % at 0.625 mm edges (measured 0.24 %,
    0.9 % at twice the edge: second order, as chords are)."""
    area, _, sd = _rounded_cube_distance_moments(20.0, 4.0)
    assert area == pytest.approx(6 * 12.0**2 + 12 * 12.0 * 2 * np.pi + 4 * np.pi * 16, rel=1e-12)
    mesh = shapes.rounded_cube(20.0, 4.0, divisions=5)
    for reference in ("sphere", "ellipsoid"):  # the same sphere, by symmetry
        values = compute(mesh, roughness=reference)
        assert values["rms_roughness"] == pytest.approx(sd, rel=5e-3)


def _spheroid_signed_distance(rho, z, a, c):
    """Signed distance from (rho, z) to the ellipse (a cos t, c sin t), by a grid
    and a bounded 1-D minimisation."""
    def squared(t):
        return (a * np.cos(t) - rho) ** 2 + (c * np.sin(t) - z) ** 2

    grid = np.linspace(-np.pi / 2, np.pi / 2, 721)
    t0 = grid[np.argmin(squared(grid))]
    best = minimize_scalar(squared, bounds=(t0 - 0.01, t0 + 0.01), method="bounded",
                           options={"xatol": 1e-13})
    inside = (rho / a) ** 2 + (z / c) ** 2 < 1.0
    return -math.sqrt(best.fun) if inside else math.sqrt(best.fun)


def test_disk_about_its_least_squares_sphere():
    """D20 x H10 cylinder: symmetric, so Sq is the SD of |x| over caps and side
    by Gauss-Legendre; the 128-gon (corners 0.03 % out) within 1e-3."""
    r, h = 10.0, 10.0
    x, w = leggauss(160)
    rho, z = (x + 1) * r / 2, x * h / 2
    dist = np.concatenate([np.hypot(rho, h / 2)] * 2 + [np.hypot(r, z)])
    weights = np.concatenate([w * r / 2 * 2 * np.pi * rho] * 2 + [w * h / 2 * 2 * np.pi * r])
    mean = np.sum(weights * dist) / weights.sum()
    sq = math.sqrt(np.sum(weights * (dist - mean) ** 2) / weights.sum())
    assert compute(library.reference_disk())["rms_roughness"] == pytest.approx(sq, rel=1e-3)


def test_disk_against_quadrature_over_the_cylinder():
    """D20 x H10 cylinder against its Legendre spheroid (semi-axes
    sqrt(5/4) R radially, sqrt(5/12) H axially): Sq = 0.8546 mm by
    Gauss-Legendre over caps and side.  The 128-gon reference disk is
    circumscribed (apothem 10 mm, corners 0.03 % out): 1e-3 relative."""
    r, h = 10.0, 10.0
    a, c = math.sqrt(5 / 4) * r, math.sqrt(5 / 12) * h
    x, w = leggauss(160)
    rho, z = (x + 1) * r / 2, x * h / 2
    heights = np.array([_spheroid_signed_distance(p, h / 2, a, c) for p in rho] * 2
                       + [_spheroid_signed_distance(r, q, a, c) for q in z])
    weights = np.concatenate([w * r / 2 * 2 * np.pi * rho] * 2 + [w * h / 2 * 2 * np.pi * r])
    mean = np.sum(weights * heights) / weights.sum()
    sq = math.sqrt(np.sum(weights * (heights - mean) ** 2) / weights.sum())
    sa = np.sum(weights * np.abs(heights - mean)) / weights.sum()
    values = compute(library.reference_disk(), roughness="ellipsoid")
    assert values["rms_roughness"] == pytest.approx(sq, rel=1e-3)
    assert values["mean_roughness_sa"] == pytest.approx(sa, rel=2e-3)  # |h| has a kink: 2e-3
    assert sq == pytest.approx(0.8546, abs=1e-4)


def test_coarse_prism_is_integrated_like_a_fine_one():
    """The 32-gon disk's caps are fans of 10 mm triangles; split to d_eq / 10 its
    Sq is within 0.2 % of the 256-gon's (the rest is the polygon, not the rule)."""
    coarse = compute(shapes.disk(20.0, 10.0, sections=32), roughness="ellipsoid")
    fine = compute(shapes.disk(20.0, 10.0, sections=256), roughness="ellipsoid")
    coarse, fine = coarse["rms_roughness"], fine["rms_roughness"]
    assert coarse == pytest.approx(fine, rel=2e-3)


def test_texture_method_keeps_todays_definition():
    """``roughness="texture"`` is the feature-preserving reference: a prism scores
    0 (1e-4 mm on the 32-gon, whose 11 degree turns between side faces are
    partly smoothed)."""
    values = compute(shapes.disk(20.0, 10.0, sections=32), roughness="texture")
    assert values["rms_roughness"] == pytest.approx(0.0, abs=1e-3)
