"""The frictional contact law against ESyS-Particle's, and its static/dynamic Coulomb rule."""

import math

import numpy as np
import pytest
from _esys_reference import esys_friction_step

from shapematters.backends.bpm.contact import frictional_contact

R1, R2 = 0.5e-3, 0.4e-3
E_C, NU_C = 20e9, 0.25
KN_PER_R0 = math.pi * E_C / 4  # kn = pi E_c (r1 + r2) / 4 (ESyS FrictionPrms, meanR_scaling)
KS_PER_R0 = math.pi * E_C / (2 * (1 + NU_C)) / 4
DT = 1e-8
SPEED = 1.0  # m/s, tangential drive


def _drive(mu_d, mu_s, steps=4000):
    """Particle 2 resting on 1 with a varying overlap, sheared along x back and forth.

    The normal stays along z (only the overlap changes), so the engine's projection
    of the stored shear force onto the tangent plane is exact and the two laws must
    agree to rounding.  Returns per-step (engine force on 1, ESyS force on 1, Fn).
    """
    x1 = np.zeros(3)
    v1 = np.zeros(3)
    w1 = np.array([0.0, 0.0, 0.0])
    ours_shear = np.zeros(3)
    ours_slip = False
    ref_shear = np.zeros(3)
    ref_slip = False
    out = []
    for n in range(steps):
        overlap = 2e-6 * (1.0 + 0.3 * math.sin(2 * math.pi * n / 1500))
        x2 = np.array([0.0, 0.0, R1 + R2 - overlap])
        speed = SPEED if (n // 1000) % 2 == 0 else -SPEED  # reverses every 1000 steps
        v2 = np.array([speed, 0.02 * speed, 0.0])
        w2 = np.array([0.0, 3.0, 0.0])  # rolling adds to the contact-point velocity
        res = frictional_contact(*x1, *x2, R1, R2, *v1, *v2, *w1, *w2, *ours_shear, ours_slip,
                                 KN_PER_R0, KS_PER_R0, mu_d, mu_s, DT)
        assert res[0]
        ours_shear = np.array(res[10:13])
        ours_slip = res[13]
        force_ref, ref_shear, ref_slip = esys_friction_step(
            x1, x2, v1, v2, w1, w2, R1, R2, ref_shear, ref_slip, KN_PER_R0 * (R1 + R2),
            KS_PER_R0 * (R1 + R2), mu_d, mu_s, DT)
        assert ours_slip == ref_slip, f"step {n}: slip state differs"
        out.append((np.array(res[1:4]), force_ref, KN_PER_R0 * (R1 + R2) * overlap))
    return out


@pytest.mark.parametrize("mu_d, mu_s", [(0.4, 0.6), (0.5, 0.5)])
def test_contact_equals_esys_step_by_step(mu_d, mu_s):
    """Same forces and slip states as ESyS's calcSimpleForces at every step (1e-12)."""
    for ours, ref, fn in _drive(mu_d, mu_s):
        np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-12 * fn)


def test_static_friction_holds_until_mu_s_then_slides_at_mu_d():
    """Shear ratio |Fs| / Fn: peaks at mu_s (within one increment), slides at mu_d."""
    ratio = np.array([np.hypot(f[0], f[1]) / fn for f, _, fn in _drive(0.4, 0.6)])
    # largest shear increment per step over the smallest normal force (overlap 1.4 um)
    increment = KS_PER_R0 * 1.1 * SPEED * DT / (KN_PER_R0 * 1.4e-6)
    assert ratio.max() <= 0.6 + increment
    assert ratio.max() > 0.6 - increment
    # after the first slip and before the reversal at step 1000 the contact slides at mu_d
    first_slip = int(np.argmax(ratio[:1000])) + 1  # the step after the static peak
    assert first_slip < 1000
    np.testing.assert_allclose(ratio[first_slip:1000], 0.4, rtol=1e-12)
    # the reversal unloads it: it sticks again and reloads up to mu_s the other way
    assert ratio[1000:1100].min() < 0.4 - 10 * increment
    assert ratio[1000:2000].max() > 0.6 - increment


def test_equal_coefficients_are_the_plain_coulomb_cap():
    ratio = np.array([np.hypot(f[0], f[1]) / fn for f, _, fn in _drive(0.5, 0.5)])
    assert ratio.max() == pytest.approx(0.5, rel=1e-12)


def _orbit(mu_d, mu_s, steps=3000, project=False):
    """Particle 2 rolling round particle 1 at a fixed overlap: the contact normal turns.

    2 moves on a circle about 1 in the x-z plane, 0.3 rad in all, while spinning, so
    the contact point slides and the stored shear force is carried round with the
    contact.  Returns per-step (engine force on 1, engine stored shear, ESyS force on 1,
    current normal, Fn); ``project=True`` gives the reference the projection of the
    stored force onto the current tangent plane that ESyS does not make (the broken
    copy this drive must tell apart).
    """
    d = R1 + R2 - 2e-6
    omega = 0.3 / (steps * DT)  # orbit rate, rad/s
    ours_shear, ours_slip = np.zeros(3), False
    ref_shear, ref_slip = np.zeros(3), False
    zero = np.zeros(3)
    out = []
    for n in range(steps):
        angle = omega * n * DT
        normal = np.array([math.sin(angle), 0.0, math.cos(angle)])  # from 1 to 2
        x2 = d * normal
        v2 = d * omega * np.array([math.cos(angle), 0.0, -math.sin(angle)])
        w2 = np.array([0.0, -2.0 * omega, 0.0])
        res = frictional_contact(*zero, *x2, R1, R2, *zero, *v2, *zero, *w2, *ours_shear,
                                 ours_slip, KN_PER_R0, KS_PER_R0, mu_d, mu_s, DT)
        ours_shear, ours_slip = np.array(res[10:13]), res[13]
        if project:
            ref_shear = ref_shear - (ref_shear @ normal) * normal
        force_ref, ref_shear, ref_slip = esys_friction_step(
            zero, x2, zero, v2, zero, w2, R1, R2, ref_shear, ref_slip, KN_PER_R0 * (R1 + R2),
            KS_PER_R0 * (R1 + R2), mu_d, mu_s, DT)
        assert ours_slip == ref_slip, f"step {n}: slip state differs"
        out.append((np.array(res[1:4]), ours_shear, force_ref, normal,
                    KN_PER_R0 * (R1 + R2) * 2e-6))
    return out


@pytest.mark.parametrize("mu_d, mu_s", [(0.4, 0.6), (10.0, 10.0)])
def test_a_turning_contact_keeps_its_stored_shear_force_as_esys_does(mu_d, mu_s):
    """ESyS adds the tangential increment to the stored force as it is (calcSimpleForces,
    ``m_Ffric += m_ks*ds``), so on a turning contact that force leans out of the tangent
    plane.  While the contact turns by 0.3 rad the law equals ESyS's step by step (1e-12
    of Fn; measured 4e-16 and 6e-15), at mu 0.4/0.6 and at mu 10 (the stored force grows
    to 10 Fn before it slides).  The stored force ends 1.2e-3 (mu 0.4/0.6) and 2.9e-2
    (mu 10) of its size out of the tangent plane, and a reference that projects it
    differs from ESyS's by 4.7e-4 and 0.29 of Fn: bounds of 5e-4 and 1e-4 let the
    drive see the projection 1e8 times above the law's tolerance
    (benchmarks/results/esys_plain.md: the projected law put the plain-ESyS disk's F_f
    at +0.16 % where the unprojected one gives -0.03 %)."""
    run = _orbit(mu_d, mu_s)
    for ours, _, ref, _, fn in run:
        np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-12 * fn)
    _, shear, _, normal, _ = run[-1]
    assert abs(shear @ normal) > 5e-4 * np.linalg.norm(shear)  # out of the tangent plane
    projected = _orbit(mu_d, mu_s, project=True)
    assert max(np.abs(a[0] - b[2]).max() / a[4] for a, b in zip(run, projected, strict=True)) > 1e-4
