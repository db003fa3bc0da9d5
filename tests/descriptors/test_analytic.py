"""Descriptors of shapes with analytic answers.

Every expected value is derived here from the shape's formula (not copied from
a run of the code); each assertion states its tolerance and why.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from shapematters.descriptors import DESCRIPTORS, RETAINED, compute, shapes, surface

D, H = 20.0, 10.0  # the paper's reference Brazilian disk


@pytest.fixture(scope="module")
def disk32():
    return shapes.disk(D, H, sections=32)


@pytest.fixture(scope="module")
def disk_values(disk32):
    return compute(disk32)


@pytest.fixture(scope="module")
def sphere_values():
    return compute(shapes.sphere(10.0, subdivisions=4))


@pytest.fixture(scope="module")
def cube_values():
    return compute(shapes.cube(20.0, divisions=3))


@pytest.fixture(scope="module")
def box_values():
    return compute(shapes.box((30.0, 20.0, 10.0), divisions=3))


@pytest.fixture(scope="module")
def ellipsoid_values():
    return compute(shapes.ellipsoid((10.0, 7.0, 5.0), subdivisions=4))


def test_catalogue_has_21_keys_and_the_papers_seven():
    keys = [d.key for d in DESCRIPTORS]
    assert len(keys) == len(set(keys)) == 21
    assert RETAINED == ("sa_v", "zingg_c_a", "moment_ratio", "rms_roughness", "roundness",
                        "concavity_depth", "angularity_index")
    for d in DESCRIPTORS:
        assert d.unit in {"mm", "mm^-1", "1"} and d.formula and d.reference


def test_compute_returns_21_finite_floats(disk_values):
    assert list(disk_values) == [d.key for d in DESCRIPTORS]
    assert all(isinstance(v, float) and math.isfinite(v) for v in disk_values.values())


# -- the D20 x H10 Brazilian disk -----------------------------------------------------------

def test_disk_matches_the_papers_analytic_values(disk_values):
    """Continuous cylinder: SA/V = 2/H + 4/D = 0.400 mm^-1, I3/I1 = 1.5, OBB c/a = 0.5,
    concavity 0; Sq about its least-squares sphere 1.58 mm, about its Legendre
    spheroid 0.8546 mm (by quadrature, see test_form_roughness); roundness 1
    (seen face-on, a circle).  A 32-gon prism is
    within 0.3 % of these (0.6 % for c/a); its texture Sq is 0 (a prism)."""
    assert disk_values["sa_v"] == pytest.approx(2 / H + 4 / D, rel=3e-3)
    assert disk_values["moment_ratio"] == pytest.approx(1.5, rel=3e-3)
    assert disk_values["zingg_c_a"] == pytest.approx(0.5, rel=6e-3)
    assert disk_values["concavity_depth"] == pytest.approx(0.0, abs=1e-9)
    assert compute(shapes.disk(D, H, sections=32), roughness="ellipsoid")[
        "rms_roughness"] == pytest.approx(0.8546, rel=3e-3)  # mm
    assert disk_values["roundness"] == pytest.approx(1.0, abs=0.01)
    texture = compute(shapes.disk(D, H, sections=32), roughness="texture")
    assert texture["rms_roughness"] == pytest.approx(0.0, abs=1e-3)  # mm
    assert texture["mean_roughness_sa"] == pytest.approx(0.0, abs=1e-3)


def test_disk_matches_the_exact_32_gon_prism(disk_values):
    """The polygonal prism itself, exactly (round-off tolerances)."""
    n, r = 32, D / 2
    polygon_area = 0.5 * n * r**2 * math.sin(2 * math.pi / n)
    perimeter = 2 * n * r * math.sin(math.pi / n)
    assert disk_values["sa_v"] == pytest.approx((2 * polygon_area + perimeter * H)
                                                / (polygon_area * H), rel=1e-9)
    # the smallest rectangle around a regular 32-gon is the square across its flats
    apothem = r * math.cos(math.pi / n)
    assert disk_values["zingg_c_a"] == pytest.approx(H / (2 * apothem), rel=1e-6)
    assert disk_values["zingg_i_l"] == pytest.approx(1.0, rel=1e-6)
    # normal tensor: caps give 2 A_poly on z, the sides P H spread evenly over x and y
    t_z, t_xy = 2 * polygon_area, perimeter * H / 2
    assert disk_values["orientation_anisotropy"] == pytest.approx(1 - t_xy / t_z, rel=1e-9)
    assert disk_values["convexity"] == pytest.approx(1.0, rel=1e-9)
    # largest inscribed sphere: radius H/2; circumscribed: sqrt(r^2 + (H/2)^2)
    expected = math.sqrt((H / 2) / math.hypot(r, H / 2))
    assert disk_values["inscribed_sphericity"] == pytest.approx(expected, rel=2e-3)


def test_disk_rim_is_a_sharp_corner():
    """A sharp rim has corner radius 0: 3-D crease roundness 0 at any resolution."""
    for sections in (32, 128):
        assert compute(shapes.disk(D, H, sections=sections), roundness="crease")[
            "roundness"] == pytest.approx(0.0, abs=1e-12)


def test_disk_angularity_vertex_sampling_against_the_inertia_ellipsoid(disk32, disk_values):
    """AI over the mesh vertices, recomputed here from the 32-gon prism's Legendre
    ellipsoid: per unit volume int x^2 = R^2 (2 + cos(2 pi/n)) / 12 (n centre
    triangles), int z^2 = H^2 / 12, semi-axes sqrt(5 x that)."""
    alpha = 2 * math.pi / 32
    a = math.sqrt(5 * (D / 2) ** 2 * (2 + math.cos(alpha)) / 12)
    semi = np.array([a, a, math.sqrt(5 / 12) * H])
    rel = disk32.vertices - disk32.center_mass
    radius = np.linalg.norm(rel, axis=1)
    u = rel / radius[:, None]
    r_e = 1 / np.sqrt(((u / semi) ** 2).sum(axis=1))
    expected = float(np.mean(np.abs(radius - r_e) / r_e))
    assert disk_values["angularity_index"] == pytest.approx(expected, rel=1e-9)
    assert 0.15 < disk_values["angularity_index"] < 0.21  # the paper's faceting artefact, 0.17


def test_disk_angularity_uniform_sampling_against_quadrature():
    """Uniform-direction AI of the continuous cylinder by 1-D quadrature over the
    polar angle (the ray leaves through the side or a cap); a 64-gon is within 2 %."""
    r, half = D / 2, H / 2
    a, c = math.sqrt(5 / 4) * r, math.sqrt(5 / 12) * H
    theta = (np.arange(200000) + 0.5) * math.pi / 200000
    s, co = np.sin(theta), np.abs(np.cos(theta))
    radius = np.minimum(r / np.maximum(s, 1e-300), half / np.maximum(co, 1e-300))
    r_e = 1 / np.sqrt((s / a) ** 2 + (co / c) ** 2)
    expected = float(np.sum(np.abs(radius - r_e) / r_e * s) / np.sum(s))
    value = compute(shapes.disk(D, H, sections=64), angularity_sampling="uniform")
    assert value["angularity_index"] == pytest.approx(expected, rel=2e-2)


# -- sphere, cube, box, ellipsoid -------------------------------------------------------------

def test_sphere(sphere_values):
    """R = 10 icosphere (5120 faces): SA/V = 3/R within the faceting error (0.2 %),
    every ratio 1, correlation dimension 2 (C(r) = r^2 / 4R^2 exactly)."""
    v = sphere_values
    assert v["sa_v"] == pytest.approx(0.3, rel=2e-3)
    for key in ("zingg_c_a", "zingg_i_l", "zingg_s_i", "moment_ratio", "moment_ratio_i2_i1",
                "wadell_sphericity", "krumbein_sphericity", "sneed_folk_sphericity",
                "corey_shape_factor", "circumscribed_sphericity", "inscribed_sphericity",
                "convexity", "area_convexity"):
        assert v[key] == pytest.approx(1.0, abs=2e-3), key
    assert v["concavity_depth"] == pytest.approx(0.0, abs=1e-9)
    assert v["rms_roughness"] < 0.01  # mm, 0.1 % of R: faceting only
    assert v["angularity_index"] < 0.005
    assert v["roundness"] == pytest.approx(1.0, abs=0.01)  # its shadow is a circle
    assert v["orientation_anisotropy"] < 1e-3
    assert v["fractal_dimension"] == pytest.approx(2.0, abs=0.02)  # sampling noise


def test_cube(cube_values):
    """Edge a = 20: exact polyhedron, so round-off tolerances except the sampled
    inscribed sphere (r_ins = a/2, 0.1 %)."""
    v, a = cube_values, 20.0
    assert v["sa_v"] == pytest.approx(6 / a, rel=1e-9)
    for key in ("zingg_c_a", "zingg_i_l", "zingg_s_i", "moment_ratio", "moment_ratio_i2_i1",
                "krumbein_sphericity", "sneed_folk_sphericity", "corey_shape_factor",
                "convexity", "area_convexity"):
        assert v[key] == pytest.approx(1.0, rel=1e-6), key
    assert v["wadell_sphericity"] == pytest.approx(math.pi ** (1 / 3) * 6 ** (2 / 3) / 6, rel=1e-9)
    d_eq = (6 * a**3 / math.pi) ** (1 / 3)
    assert v["circumscribed_sphericity"] == pytest.approx(d_eq / (a * math.sqrt(3)), rel=1e-6)
    assert v["inscribed_sphericity"] == pytest.approx(3 ** -0.25, rel=1e-3)
    assert v["concavity_depth"] == pytest.approx(0.0, abs=1e-9)
    # about its least-squares (and equivalent) sphere, Sq is the SD of |x| over the
    # faces: by symmetry one face, |x| = sqrt((a/2)^2 + u^2 + w^2), Gauss-Legendre
    x, w = np.polynomial.legendre.leggauss(80)
    uu, ww = np.meshgrid(x * a / 2, x * a / 2)
    weight, dist = np.outer(w, w), np.sqrt((a / 2) ** 2 + uu**2 + ww**2)
    mean = np.sum(weight * dist) / weight.sum()
    sd = math.sqrt(np.sum(weight * (dist - mean) ** 2) / weight.sum())
    # the three-point rule is exact for quadratics; |x| on a face is not: 2e-6 at 8 x 8 cells
    assert v["rms_roughness"] == pytest.approx(sd, rel=1e-5)
    # seen along an axis, the shadow is a square: each corner turns by pi/2 in one
    # point, smoothed to a Gaussian of peak (pi/2) / (sigma sqrt(2 pi)), so
    # Wadell's corner ratio is sqrt(2 pi) (2 / pi) sigma / (a/2), sigma = 0.05 D_o
    sigma = 0.05 * 2 * math.sqrt(a * a / math.pi)
    corners = compute(shapes.cube(a, divisions=3), roundness="outline_chart")
    assert corners["roundness"] == pytest.approx(
        math.sqrt(2 * math.pi) * 2 / math.pi * sigma / (a / 2), rel=1e-3)
    todays = compute(shapes.cube(a, divisions=3), roughness="texture", roundness="crease")
    assert todays["rms_roughness"] == pytest.approx(0.0, abs=1e-9)
    assert todays["roundness"] == pytest.approx(0.0, abs=1e-12)  # sharp edges
    assert v["orientation_anisotropy"] == pytest.approx(0.0, abs=1e-9)
    # uniform-direction AI of a cube is 0.111 (REFERENCE 3); vertex AI depends on the mesh
    assert compute(shapes.cube(20.0, divisions=1), angularity_sampling="uniform")[
        "angularity_index"] == pytest.approx(0.111, abs=2e-3)


def test_box(box_values):
    """30 x 20 x 10: SA/V = 2(ab+bc+ca)/abc, I3/I1 = (a^2+b^2)/(b^2+c^2),
    I2/I1 = (a^2+c^2)/(b^2+c^2), normal tensor ~ (bc, ac, ab)."""
    v, (a, b, c) = box_values, (30.0, 20.0, 10.0)
    assert v["sa_v"] == pytest.approx(2 * (a * b + b * c + c * a) / (a * b * c), rel=1e-9)
    assert v["zingg_c_a"] == pytest.approx(c / a, rel=1e-6)
    assert v["zingg_i_l"] == pytest.approx(b / a, rel=1e-6)
    assert v["zingg_s_i"] == pytest.approx(c / b, rel=1e-6)
    assert v["corey_shape_factor"] == pytest.approx(c / math.sqrt(a * b), rel=1e-6)
    assert v["moment_ratio"] == pytest.approx((a * a + b * b) / (b * b + c * c), rel=1e-9)
    assert v["moment_ratio_i2_i1"] == pytest.approx((a * a + c * c) / (b * b + c * c), rel=1e-9)
    assert v["orientation_anisotropy"] == pytest.approx(1 - (b * c) / (a * b), rel=1e-9)
    circum = 0.5 * math.sqrt(a * a + b * b + c * c)
    assert v["inscribed_sphericity"] == pytest.approx(math.sqrt((c / 2) / circum), rel=1e-3)
    assert v["concavity_depth"] == pytest.approx(0.0, abs=1e-9)
    texture = compute(shapes.box((a, b, c), divisions=3), roughness="texture")
    assert texture["rms_roughness"] == pytest.approx(0.0, abs=1e-9)


def _ellipsoid_roundness(a, b, c, n=600):
    """Wadell roundness of the continuous ellipsoid by quadrature: corner set
    kappa1 > 1/c (r_ins = c), kappa1 from Gaussian and mean curvature."""
    u = (np.arange(n) + 0.5) * math.pi / n
    w = (np.arange(2 * n) + 0.5) * math.pi / n
    uu, ww = np.meshgrid(u, w, indexing="ij")
    x, y, z = a * np.sin(uu) * np.cos(ww), b * np.sin(uu) * np.sin(ww), c * np.cos(uu)
    ru = np.stack([a * np.cos(uu) * np.cos(ww), b * np.cos(uu) * np.sin(ww), -c * np.sin(uu)])
    rw = np.stack([-a * np.sin(uu) * np.sin(ww), b * np.sin(uu) * np.cos(ww), 0 * uu])
    d_area = np.linalg.norm(np.cross(ru, rw, axis=0), axis=0)
    q = x**2 / a**4 + y**2 / b**4 + z**2 / c**4
    gauss = 1 / (a * b * c) ** 2 / q**2
    mean = (a * a + b * b + c * c - (x * x + y * y + z * z)) / (2 * (a * b * c) ** 2 * q**1.5)
    kappa1 = mean + np.sqrt(np.clip(mean**2 - gauss, 0, None))
    corner = kappa1 > 1 / c
    return float(np.sum(d_area[corner] / kappa1[corner]) / (c * np.sum(d_area[corner])))


def test_ellipsoid(ellipsoid_values):
    """Semi-axes 10, 7, 5: I3/I1 = (a^2+b^2)/(b^2+c^2), OBB c/a = c/a, its own
    inertia ellipsoid (AI ~ 0, form Sq ~ 0), 3-D crease roundness by quadrature
    (0.753).  The mesh is an icosphere image (5120 faces): moments within
    0.2 %; crease roundness within 3 %, because the texture reference surface
    is slightly rounder than the ellipsoid.  (The outline roundness has its own
    test in test_outline_roundness.)"""
    v, (a, b, c) = ellipsoid_values, (10.0, 7.0, 5.0)
    assert v["moment_ratio"] == pytest.approx((a * a + b * b) / (b * b + c * c), rel=2e-3)
    assert v["moment_ratio_i2_i1"] == pytest.approx((a * a + c * c) / (b * b + c * c), rel=2e-3)
    assert v["zingg_c_a"] == pytest.approx(c / a, rel=5e-3)
    assert v["zingg_i_l"] == pytest.approx(b / a, rel=5e-3)
    assert v["angularity_index"] < 0.005
    assert v["concavity_depth"] == pytest.approx(0.0, abs=1e-9)
    assert compute(shapes.ellipsoid((a, b, c), subdivisions=4), roughness="ellipsoid")[
        "rms_roughness"] < 5e-3  # about its own ellipsoid: the chords' sagitta only
    assert v["inscribed_sphericity"] == pytest.approx(math.sqrt(c / a), rel=2e-3)
    todays = compute(shapes.ellipsoid((a, b, c), subdivisions=4), roughness="texture",
                     roundness="crease")
    assert todays["rms_roughness"] < 0.01 * c  # form partly seen as texture at ell = 0.1 d_eq
    assert todays["roundness"] == pytest.approx(_ellipsoid_roundness(a, b, c), rel=3e-2)


def test_l_prism_concavity_depth():
    """The re-entrant corner of an L lies (arm - width)/sqrt(2) inside the hull facet
    that cuts it off: exact for the polyhedron."""
    value = compute(shapes.l_prism(arm=20.0, width=10.0, depth=20.0))
    assert value["concavity_depth"] == pytest.approx(10 / math.sqrt(2), rel=1e-9)
    assert value["convexity"] == pytest.approx(300 / 350, rel=1e-9)  # L area / hull area


def test_roughness_of_a_sinusoidal_bump_field():
    """A sphere with h = A cos(24 theta) (wavelength 2.6 mm, well below 2 pi ell):
    Sq equals the field's area-weighted RMS within 5 %, Sa its mean |h|; the bare
    sphere of the same mesh gives Sq < 3 % of that."""
    mesh, heights = shapes.bumpy_sphere(10.0, amplitude=0.3, degree=24, subdivisions=5)
    weights = surface.vertex_areas(mesh.vertices, mesh.faces)
    centred = heights - np.sum(weights * heights) / np.sum(weights)
    rms = math.sqrt(np.sum(weights * centred**2) / np.sum(weights))
    mean_abs = float(np.sum(weights * np.abs(centred)) / np.sum(weights))
    d_eq = (6 * mesh.volume / math.pi) ** (1 / 3)
    texture = surface.roughness(mesh, 0.1 * d_eq)
    assert texture["sq"] == pytest.approx(rms, rel=5e-2)
    assert texture["sa"] == pytest.approx(mean_abs, rel=5e-2)
    bare = shapes.sphere(10.0, subdivisions=5)
    assert surface.roughness(bare, 0.1 * d_eq)["sq"] < 0.03 * rms


def test_resolution_robustness_of_a_sphere(sphere_values):
    """The same sphere at 1280 and 5120 faces: how far each descriptor moves.

    Measured moves (absolute, dimensionless unless noted): SA/V 0.5 %, ratios
    < 2e-3, Sq < 0.01 mm, AI < 0.01, roundness < 0.05, fractal dimension < 0.02.
    """
    coarse = compute(shapes.sphere(10.0, subdivisions=3))
    fine = sphere_values
    assert coarse["sa_v"] == pytest.approx(fine["sa_v"], rel=1e-2)
    for key in ("zingg_c_a", "zingg_i_l", "zingg_s_i", "moment_ratio", "moment_ratio_i2_i1",
                "wadell_sphericity", "circumscribed_sphericity", "inscribed_sphericity",
                "krumbein_sphericity", "sneed_folk_sphericity", "corey_shape_factor",
                "convexity", "area_convexity", "orientation_anisotropy"):
        assert abs(coarse[key] - fine[key]) < 5e-3, key
    for key, tol in (("rms_roughness", 0.01), ("mean_roughness_sa", 0.01),
                     ("concavity_depth", 1e-6), ("angularity_index", 0.01),
                     ("roundness", 0.05), ("fractal_dimension", 0.02)):
        assert abs(coarse[key] - fine[key]) < tol, key
