"""Rigid motions leave every descriptor unchanged; scaling by s multiplies the
lengths by s and SA/V by 1/s and leaves the dimensionless ones unchanged."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from shapematters.descriptors import compute, shapes
from shapematters.descriptors.catalogue import INVERSE_LENGTH_KEYS, LENGTH_KEYS

#: Rigid motions only reorder floating-point sums, so 1e-7 relative (1e-9
#: absolute for values near 0) holds for every descriptor: all samplings move
#: with the mesh and every search runs in a frame that moves with it.
REL, ABS = 1e-7, 1e-9


@pytest.fixture(scope="module")
def rock():
    return shapes.rock_like(radius=10.0, subdivisions=3, seed=7)


@pytest.fixture(scope="module")
def reference(rock):
    return compute(rock)


def _quaternion_matrix(q):
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


quaternions = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 4).filter(
    lambda q: np.linalg.norm(q) > 0.1)
translations = st.tuples(*[st.floats(-500, 500, allow_nan=False)] * 3)


@settings(max_examples=6, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(q=quaternions, t=translations)
def test_rigid_motion_changes_nothing(rock, reference, q, t):
    moved = rock.copy()
    moved.vertices = rock.vertices @ _quaternion_matrix(q).T + np.asarray(t)
    values = compute(moved)
    for key, expected in reference.items():
        assert values[key] == pytest.approx(expected, rel=REL, abs=ABS), key


def test_reflection_changes_nothing(rock, reference):
    """A mirror image (faces re-wound to stay outward) has the same shape."""
    mirrored = rock.copy()
    mirrored.vertices = rock.vertices * np.array([-1.0, 1.0, 1.0])
    mirrored.faces = rock.faces[:, ::-1]
    values = compute(mirrored)
    for key, expected in reference.items():
        # the inscribed-sphere search runs in a right-handed frame, which a mirror
        # cannot map onto itself: it takes another path to the same optimum (1e-6)
        rel = 1e-5 if key in ("roundness", "inscribed_sphericity") else REL
        assert values[key] == pytest.approx(expected, rel=rel, abs=ABS), key


@pytest.mark.parametrize("scale", [0.05, 3.0])
def test_scaling(rock, reference, scale):
    scaled = rock.copy()
    scaled.vertices = rock.vertices * scale
    values = compute(scaled)
    for key, expected in reference.items():
        if key in LENGTH_KEYS:
            expected = expected * scale
        elif key in INVERSE_LENGTH_KEYS:
            expected = expected / scale
        assert values[key] == pytest.approx(expected, rel=REL, abs=ABS * scale), key
    assert set(LENGTH_KEYS) == {"rms_roughness", "concavity_depth", "mean_roughness_sa"}
    assert INVERSE_LENGTH_KEYS == ("sa_v",)


def test_units_option_equals_scaling(rock, reference, tmp_path):
    """The same rock written in metres and read with units="m" (binary STL keeps
    float32 coordinates: 1e-5 relative)."""
    in_metres = rock.copy()
    in_metres.vertices = rock.vertices / 1000.0
    path = tmp_path / "rock_m.stl"
    in_metres.export(path)
    values = compute(path, units="m")
    for key, expected in reference.items():
        # float32 corners move the random surface samples a little: the sampled
        # correlation dimension then moves by a few 1e-4
        tol = 2e-3 if key == "fractal_dimension" else 1e-4
        assert values[key] == pytest.approx(expected, rel=tol, abs=1e-5), key


def test_uniform_angularity_is_invariant_too(rock):
    before = compute(rock, angularity_sampling="uniform")["angularity_index"]
    moved = rock.copy()
    moved.vertices = rock.vertices @ _quaternion_matrix((0.3, -0.5, 0.2, 0.7)).T + 12.0
    after = compute(moved, angularity_sampling="uniform")["angularity_index"]
    assert after == pytest.approx(before, rel=REL)


@pytest.mark.parametrize("methods", [{"roughness": "texture", "roundness": "crease"},
                                     {"roughness": "ellipsoid", "roundness": "outline_chart"}],
                         ids=["todays", "ellipsoid-chart"])
def test_the_other_definitions_are_invariant_too(rock, methods):
    """Today's texture Sq and crease roundness, the ellipsoid Sq and the
    chart-scale outline roundness: a rigid motion changes nothing, a scaling by 3
    multiplies Sq by 3."""
    before = compute(rock, **methods)
    moved = rock.copy()
    moved.vertices = rock.vertices @ _quaternion_matrix((0.3, -0.5, 0.2, 0.7)).T + 12.0
    after = compute(moved, **methods)
    scaled = rock.copy()
    scaled.vertices = rock.vertices * 3.0
    tripled = compute(scaled, **methods)
    for key in ("rms_roughness", "mean_roughness_sa", "roundness"):
        assert after[key] == pytest.approx(before[key], rel=REL, abs=ABS), key
    assert tripled["rms_roughness"] == pytest.approx(3.0 * before["rms_roughness"], rel=1e-7)
    assert tripled["roundness"] == pytest.approx(before["roundness"], rel=1e-7)
