"""Wadell roundness of the maximum-projection outline against analytic answers.

The expected values are computed here from each outline's exact curvature
(an ellipse's formula, a rounded square's arcs), smoothed by the same
Gaussian with an FFT on a fine uniform arc-length grid: an independent path
(no mesh, no polar sampling, no turning angles) to the same definition.
"""

from __future__ import annotations

import numpy as np
import pytest

from shapematters.descriptors import compute, geometry, library, outline, shapes


def _blurred(kappa, ds, sigma):
    """Periodic Gaussian convolution of a uniformly sampled curvature profile."""
    n = len(kappa)
    offset = np.arange(n) * ds
    offset = (offset + n * ds / 2) % (n * ds) - n * ds / 2
    kernel = np.exp(-0.5 * (offset / sigma) ** 2)
    return np.real(np.fft.ifft(np.fft.fft(kappa) * np.fft.fft(kernel / kernel.sum())))


def _expected(kappa, ds, sigma, r_ins):
    """Wadell roundness of a profile whose corners are all alike (the ellipse's
    two tips, the square's four arcs): the sharpest smoothed radius over R_ins,
    1 when smoothing leaves no radius below R_ins."""
    smooth = _blurred(kappa, ds, sigma)
    return float(min(1.0, 1.0 / (smooth.max() * r_ins)))


def _ellipse(a, b, scale, n=1 << 15):
    t = np.linspace(0.0, 2 * np.pi, 200001)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(a * np.cos(t)),
                                                  np.diff(b * np.sin(t))))])
    ds = s[-1] / n
    tu = np.interp(np.arange(n) * ds, s, t)
    kappa = a * b / (a * a * np.sin(tu) ** 2 + b * b * np.cos(tu) ** 2) ** 1.5
    return _expected(kappa, ds, scale * 2 * np.sqrt(a * b), b)


def _rounded_square(side, radius, scale, n=1 << 15):
    flat, arc = side - 2 * radius, np.pi * radius / 2
    ds = 4 * (flat + arc) / n
    kappa = np.where((np.arange(n) * ds) % (flat + arc) < flat, 0.0, 1.0 / radius)
    area = side**2 - (4 - np.pi) * radius**2
    return _expected(kappa, ds, scale * 2 * np.sqrt(area / np.pi), side / 2)


SCALES = [outline.CHART_SCALE, outline.ROUNDNESS_SCALE]
METHOD_SCALES = [("outline_chart", outline.CHART_SCALE), ("outline", outline.ROUNDNESS_SCALE)]


def test_smooth_sphere_scores_one_within_one_percent():
    """The icosphere's shadow is a circle to 0.1 %: no corners."""
    for method in ("outline", "outline_chart"):
        assert compute(shapes.sphere(10.0, subdivisions=4), roundness=method)["roundness"] \
            == pytest.approx(1.0, abs=0.01)


@pytest.mark.parametrize("disk", [library.reference_disk(), shapes.disk(20.0, 10.0, 32)],
                         ids=["128-gon", "32-gon"])
def test_disk_seen_face_on_is_a_circle(disk):
    """The disk's plane of maximum projection is its face: a regular polygon,
    whose 2 pi / n turns smoothed over sigma ~ 1 mm are a circle's curvature
    (within 1 %: the polygon's own in-circle is 0.5 % inside a 32-gon's corners)."""
    for method in ("outline", "outline_chart"):
        assert compute(disk, roundness=method)["roundness"] == pytest.approx(1.0, abs=0.01)


@pytest.mark.parametrize("method, scale", METHOD_SCALES)
def test_ellipsoid_outline_is_its_ellipse(method, scale):
    """Ellipsoid 10 x 7 x 5 seen along its short axis: the ellipse 10 x 7,
    R_ins = 7, two corners around the long axis' ends of tip radius
    b^2/a = 4.9 mm (Wadell's ratio 0.70; 0.715 after chart-scale smoothing).
    The mesh's shadow (vertices on the surface, 20 480 faces) agrees to 2e-3."""
    expected = _ellipse(10.0, 7.0, scale)
    if scale == outline.CHART_SCALE:
        assert expected == pytest.approx(0.7, abs=0.02)
    mesh = shapes.ellipsoid((10.0, 7.0, 5.0), subdivisions=5)
    assert compute(mesh, roundness=method)["roundness"] == pytest.approx(expected, abs=2e-3)


@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize("radius", [2.0, 4.0])
def test_rounded_cube_outline_is_a_rounded_square(radius, scale):
    """A cube of side 20 with edges rounded to r, seen along an axis: a square
    with four arcs of radius r, R_ins = 10, Wadell's corner ratio 2 r / s.
    At the chart's scale (sigma = 1.1 mm) the peak curvature of an arc of
    length pi r / 2 = 6.3 mm survives to 0.5 % (r = 4), that of a 3.1 mm arc is
    blunted by 19 % (r = 2: corners below the chart's scale look rounder than
    they are).  The mesh's arcs are chords of 0.625 mm (curvature 0.6 % high at
    r = 4): 1 %."""
    mesh = shapes.rounded_cube(20.0, radius, divisions=5)
    moments = geometry.second_moments(mesh)
    box = geometry.minimum_volume_box(np.asarray(mesh.vertices))
    assert np.allclose(np.abs(box.axes).max(axis=1), 1.0)  # seen along a cube axis
    local = outline.projected_outline(mesh, moments["centroid"], box.axes)
    expected = _rounded_square(20.0, radius, scale)
    if scale == outline.CHART_SCALE:
        assert expected == pytest.approx(2 * radius / 20.0, rel=0.01 if radius == 4.0 else 0.2)
    assert outline.outline_roundness(local, scale)["roundness"] == pytest.approx(expected,
                                                                               rel=0.01)


def test_polar_outline_of_a_square_is_exact():
    """r(theta) of a square of half-side 1: 1 / max(|cos|, |sin|) at every sample."""
    corners = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    edges = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
    theta = 2 * np.pi * np.arange(64) / 64
    expected = 1.0 / np.maximum(np.abs(np.cos(theta)), np.abs(np.sin(theta)))
    assert np.allclose(outline.polar_outline(corners, edges, 64), expected, rtol=1e-12)


def test_inscribed_circle_of_an_ellipse_is_its_minor_semi_axis():
    """The largest circle in the ellipse a > b is the one of radius b at its centre
    (the curvature radius a^2/b at the minor axis' ends exceeds b); the sampled
    polygon's chords sit inside the ellipse by < 1e-4 mm."""
    theta = 2 * np.pi * np.arange(1024) / 1024
    r = 1.0 / np.sqrt((np.cos(theta) / 10.0) ** 2 + (np.sin(theta) / 7.0) ** 2)
    centre, radius = outline.inscribed_circle(r[:, None] * np.column_stack([np.cos(theta),
                                                                             np.sin(theta)]))
    assert radius == pytest.approx(7.0, abs=1e-3)
    assert np.linalg.norm(centre) < 1e-3


def test_crease_method_keeps_todays_definition():
    """``roundness="crease"``: the disk's sharp rim is a corner of radius 0."""
    values = compute(shapes.disk(20.0, 10.0, sections=32), roundness="crease")
    assert values["roundness"] == pytest.approx(0.0, abs=1e-12)
