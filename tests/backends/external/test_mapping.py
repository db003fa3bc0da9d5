"""The parameter mapping to ESyS-Particle and YADE (pure numpy, no engine needed).

Expected values are derived by hand here from the formulas quoted in the
module docstring (ESyS CRotBondedInteraction, YADE Ip2_CohFrictMat_CohFrictMat_
CohFrictPhys), not copied from the code under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from shapematters.backends import load_material
from shapematters.backends.bpm.bondlaw import brittle_beam_constants, wall_stiffness
from shapematters.backends.mapping import (
    esys_parameters,
    yade_bond_physics,
    yade_material,
    yade_wall_young,
)
from shapematters.backends.material import PLACEHOLDER_MATERIAL
from shapematters.errors import InputError, SetupError

#: The placeholder siltstone: bond and contact Poisson ratios equal (0.25) and no static
#: friction coefficient of its own, which the formulas below assume.
MAT = load_material(PLACEHOLDER_MATERIAL)
E = MAT.bond_youngs_modulus_Pa
NU = MAT.bond_poisson_ratio
C = MAT.bond_cohesion_Pa
TAN = MAT.bond_tan_friction_angle
G = E / (2 * (1 + NU))


def test_brittle_beam_constants_of_a_touching_pair():
    r = 0.7e-3
    b = brittle_beam_constants(np.array([2 * r]), MAT)
    # R = d0/2 = r, L = 2r
    assert b.kr[0] == pytest.approx(math.pi * E * r / 2, rel=1e-14)
    assert b.ks[0] == pytest.approx(math.pi * G * r / 2, rel=1e-14)
    assert b.kb[0] == pytest.approx(math.pi * E * r**3 / 8, rel=1e-14)
    assert b.kt[0] == pytest.approx(math.pi * G * r**3 / 4, rel=1e-14)
    assert b.fn_max[0] == pytest.approx(math.pi * r**2 * C / TAN, rel=1e-14)
    assert b.fs_max[0] == pytest.approx(math.pi * r**2 * C, rel=1e-14)
    assert b.mb_max[0] == pytest.approx(math.pi * r**3 * C / (4 * TAN), rel=1e-14)
    assert b.mt_max[0] == pytest.approx(math.pi * r**3 * C / 2, rel=1e-14)


def test_bond_lengths_must_be_positive():
    with pytest.raises(InputError, match="bond lengths must be finite and > 0"):
        brittle_beam_constants(np.array([1e-3, 0.0]), MAT)


def test_yade_material_matches_esys_for_equal_touching_spheres():
    """YADE's Ip2 formulas with the mapped material reproduce the ESyS bond (REFERENCE 4.2)."""
    r = 1.1e-3
    y = yade_material(MAT)
    kn = 2 * y["young"] * r * y["young"] * r / (2 * y["young"] * r)  # harmonic, equal radii
    ks = y["poisson"] * kn
    kr = r * r * ks * y["alphaKr"]
    ktw = r * r * ks * y["alphaKtw"]
    b = brittle_beam_constants(np.array([2 * r]), MAT)
    assert kn == pytest.approx(b.kr[0], rel=1e-12)
    assert ks == pytest.approx(b.ks[0], rel=1e-12)
    assert kr == pytest.approx(b.kb[0] / 2, rel=1e-12)  # ESyS applies K_b theta / 2
    assert ktw == pytest.approx(b.kt[0], rel=1e-12)
    assert y["normalCohesion"] * r**2 == pytest.approx(b.fn_max[0], rel=1e-12)
    assert y["shearCohesion"] * r**2 == pytest.approx(b.fs_max[0], rel=1e-12)
    assert y["alphaKr"] == pytest.approx(0.3125)  # (1 + nu) / 4 at nu = 0.25
    assert yade_material(MAT, alpha_kr=0.625)["alphaKr"] == 0.625  # REFERENCE 4.2's choice


def test_yade_bond_physics_is_the_esys_bond():
    d0 = np.array([1.9e-3, 2.3e-3])
    p = yade_bond_physics(d0, MAT)
    b = brittle_beam_constants(d0, MAT)
    np.testing.assert_allclose(p["kn"], b.kr, rtol=1e-15)
    np.testing.assert_allclose(p["kr"], b.kb / 2, rtol=1e-15)
    np.testing.assert_allclose(p["normalAdhesion"], b.fn_max, rtol=1e-15)
    np.testing.assert_allclose(p["tangensOfFrictionAngle"], TAN)
    doubled = yade_bond_physics(d0, MAT, alpha_kr=0.625)
    np.testing.assert_allclose(doubled["kr"], b.kb, rtol=1e-12)


def test_yade_wall_young_gives_the_platen_stiffness_for_every_radius():
    y = yade_material(MAT)["young"]
    yw = yade_wall_young(MAT)
    for r in (0.3e-3, 1e-3, 2.5e-3):
        kn = 2 * yw * r * y * r / (yw * r + y * r)  # Ig2_Wall_Sphere: both refR = r
        assert kn == pytest.approx(wall_stiffness(MAT, r), rel=1e-12)


def test_yade_wall_stiffness_out_of_reach_is_refused():
    stiff = MAT.replace(wall_stiffness_factor=2.5)
    with pytest.raises(SetupError, match="YADE cannot reach the wall stiffness factor"):
        yade_wall_young(stiff)


def test_esys_parameters_are_the_material_numbers():
    p = esys_parameters(MAT)
    assert p["bond"]["youngsModulus"] == E and p["bond"]["cohesion"] == C
    assert p["bond"]["meanR_scaling"] is True
    # ESyS multiplies normalK by pi r: pi r (f E / 2) = f pi E r / 2
    r = 0.8e-3
    assert math.pi * r * p["wall_normal_k"] == pytest.approx(wall_stiffness(MAT, r), rel=1e-15)


def test_esys_friction_takes_the_static_and_sliding_coefficients():
    """FrictionPrms(dynamicMu, staticMu): the sliding one and the static one (or the same)."""
    p = esys_parameters(MAT.replace(contact_friction=0.4, contact_static_friction=0.6))
    assert (p["friction"]["dynamicMu"], p["friction"]["staticMu"]) == (0.4, 0.6)
    p = esys_parameters(MAT.replace(contact_friction=0.4))
    assert (p["friction"]["dynamicMu"], p["friction"]["staticMu"]) == (0.4, 0.4)
