"""Static F_f is the first crack: the first running maximum followed by a 5 % fall."""

import numpy as np
import pytest

from shapematters.backends.reduction import first_crack, paper_outputs, peak_force


def crack_then_crush(k=400.0, crack=1.2, later=2.0):
    """Rise at k to a first crack, a 20 % fall, then reloading to a larger crushing peak."""
    strain = np.linspace(0.0, 0.02, 2001)
    first = crack / k
    force = np.where(strain <= first, k * strain, 0.8 * crack + 0.5 * k * (strain - first))
    force = np.minimum(force, later)
    return strain, force


def test_first_crack_not_the_later_crushing_peak():
    strain, force = crack_then_crush()
    value, index = first_crack(force)
    assert value == pytest.approx(1.2, rel=1e-3)
    assert peak_force(force)[0] == pytest.approx(2.0)
    static = paper_outputs(strain, force, h0_mm=20.0, mode="static")
    assert static["peak_force_kN"] == pytest.approx(1.2, rel=1e-3)
    # the stiffness window is read below the first crack: the elastic slope exactly
    assert static["stiffness_kN"] == pytest.approx(400.0, rel=1e-9)
    dynamic = paper_outputs(strain, force, h0_mm=20.0, mode="dynamic")
    assert dynamic["peak_force_kN"] == pytest.approx(2.0)  # impact: the peak of the rod force


def test_seating_wiggles_below_half_the_maximum_do_not_count():
    strain = np.linspace(0.0, 0.01, 1001)
    force = 300.0 * strain
    force[100:110] *= 0.8  # an early 20 % dip at 0.1 kN (< half of the 3 kN maximum)
    value, index = first_crack(force)
    assert value == pytest.approx(force.max()) and index == len(force) - 1
    # a smooth curve with no fall: the largest force
    assert first_crack(np.sin(np.linspace(0, 1.5, 50)))[0] == pytest.approx(np.sin(1.5))
