"""Unbonded interactions: frictional particle contacts, particle-wall and ball-particle springs.

Frictional contact (ESyS-Particle ``CRotFrictionInteraction::calcSimpleForces``,
``RotFrictionPrms`` with mean-radius scaling), for unbonded or broken pairs::

    overlap   delta = r1 + r2 - |x1 - x2| > 0  (no force, no tension, otherwise)
    normal    Fn = kn delta  along  n = (x2 - x1)/|x2 - x1|  (pushes the pair apart)
              kn = pi E_c (r1 + r2) / 4
    shear     Fs <- Fs + ks ds,  ds = tangential part of the relative velocity of the
              contact point times dt,  ks = pi G_c (r1 + r2) / 4
    Coulomb   static/dynamic, as ESyS's FrictionPrms(dynamicMu, staticMu): a sticking
              contact slips when |Fs| > mu_s Fn, a slipping one keeps slipping while
              |Fs| > mu_d Fn; a contact that slips has Fs rescaled to mu_d Fn; a contact
              that separates is reset to sticking (with mu_s = mu_d this is the plain
              Coulomb cap |Fs| <= mu Fn)

The contact point is ``x2 + r2 (x1 - x2) / (r1 + r2)``; the shear force acts
there, so each particle also gets its moment.  As in ESyS, the stored shear
force is not projected onto the current tangent plane when the contact rotates
(only the increment is tangential).

Walls (ESyS ``NRotElasticWall``): frictionless linear springs,
``F = k_i (r_i - dist)`` along the wall normal with ``k_i`` from
:func:`~shapematters.backends.bpm.bondlaw.wall_stiffness`.  The SILC ball
contacts particles the same way (ESyS ``CElasticSphereBodyInteraction``), or
with a Hertz law ``F = 4/3 E* sqrt(R*) delta^(3/2)`` when asked
(``ball_contact="hertz"``, E* from steel and the rock's contact modulus,
R* = R r / (R + r)).  A Hertz wall is available for the verification tests.
"""

from __future__ import annotations

import math

from numba import njit

LINEAR = 0
HERTZ = 1


@njit(cache=True, inline="always")
def frictional_contact(x1, y1, z1, x2, y2, z2, r1, r2,
                       v1x, v1y, v1z, v2x, v2y, v2z, w1x, w1y, w1z, w2x, w2y, w2z,
                       sx, sy, sz, slipping, kn_per_r0, ks_per_r0, mu_d, mu_s, dt):
    """One frictional contact; returns ``(touching, f1, m1, m2, shear, slipping, energy)``.

    ``(sx, sy, sz)`` is the stored shear force (on particle 1) and ``slipping``
    whether the contact slipped at its last step (ESyS's ``m_is_slipping``).
    The result, flattened, is ``(touching, f1x, f1y, f1z, m1x, m1y, m1z, m2x,
    m2y, m2z, sx, sy, sz, slipping, energy)`` with f1 the force on particle 1 (on
    2 it is -f1), m1, m2 the moments, the updated shear force and slip state, and
    the elastic energy ``Fn^2 / (2 kn) + |Fs|^2 / (2 ks)``.
    """
    dx = x1 - x2
    dy = y1 - y2
    dz = z1 - z2
    dist2 = dx * dx + dy * dy + dz * dz
    r0 = r1 + r2
    if dist2 >= r0 * r0:
        return (False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False,
                0.0)
    dist = math.sqrt(dist2)
    inv = 1.0 / dist
    nx = dx * inv  # from 2 to 1
    ny = dy * inv
    nz = dz * inv
    kn = kn_per_r0 * r0
    ks = ks_per_r0 * r0
    fn = kn * (r0 - dist)
    # contact point and lever arms
    c2 = r2 / r0
    px = x2 + c2 * dx
    py = y2 + c2 * dy
    pz = z2 + c2 * dz
    l1x = px - x1
    l1y = py - y1
    l1z = pz - z1
    l2x = px - x2
    l2y = py - y2
    l2z = pz - z2
    # relative velocity of the contact point (2 relative to 1)
    ux = (v2x + (w2y * l2z - w2z * l2y)) - (v1x + (w1y * l1z - w1z * l1y))
    uy = (v2y + (w2z * l2x - w2x * l2z)) - (v1y + (w1z * l1x - w1x * l1z))
    uz = (v2z + (w2x * l2y - w2y * l2x)) - (v1z + (w1x * l1y - w1y * l1x))
    un = ux * nx + uy * ny + uz * nz
    # add the tangential increment to the stored shear force, as it is (as ESyS does)
    sx = sx + ks * (ux - un * nx) * dt
    sy = sy + ks * (uy - un * ny) * dt
    sz = sz + ks * (uz - un * nz) * dt
    s2 = sx * sx + sy * sy + sz * sz
    limit = (mu_d if slipping else mu_s) * fn
    slipping = s2 > limit * limit
    if slipping:
        cap = mu_d * fn
        scale = cap / math.sqrt(s2)
        sx *= scale
        sy *= scale
        sz *= scale
        s2 = cap * cap
    # force on 1: normal push along n (away from 2) plus the shear force
    f1x = fn * nx + sx
    f1y = fn * ny + sy
    f1z = fn * nz + sz
    m1x = l1y * sz - l1z * sy
    m1y = l1z * sx - l1x * sz
    m1z = l1x * sy - l1y * sx
    m2x = -(l2y * sz - l2z * sy)
    m2y = -(l2z * sx - l2x * sz)
    m2z = -(l2x * sy - l2y * sx)
    energy = 0.5 * fn * fn / kn + (0.5 * s2 / ks if ks > 0.0 else 0.0)
    return (True, f1x, f1y, f1z, m1x, m1y, m1z, m2x, m2y, m2z, sx, sy, sz, slipping, energy)


@njit(cache=True, inline="always")
def normal_spring(overlap, stiffness, hertz_constant, law):
    """(force, energy) of a frictionless normal contact with the given overlap (>= 0).

    Linear: ``F = k delta``, ``U = k delta^2 / 2``.  Hertz: ``F = c delta^(3/2)``,
    ``U = 2 c delta^(5/2) / 5`` with ``c = 4/3 E* sqrt(R*)``.
    """
    if overlap <= 0.0:
        return 0.0, 0.0
    if law == HERTZ:
        root = math.sqrt(overlap)
        force = hertz_constant * overlap * root
        return force, 0.4 * force * overlap
    force = stiffness * overlap
    return force, 0.5 * force * overlap


def hertz_constant(e_star, r_star):
    """c of F = c delta^(3/2): 4/3 E* sqrt(R*) (REFERENCE 4.6)."""
    return 4.0 / 3.0 * e_star * math.sqrt(r_star)


def hertz_impact(e_star, r_star, mass, speed):
    """Analytic Hertz impact (REFERENCE 4.6): dict of delta_max, F_max and contact time.

    ``delta_max = (15 m v^2 / (16 E* sqrt(R*)))^(2/5)``,
    ``F_max = k^(2/5) (5 m v^2 / 4)^(3/5)`` with ``k = 4/3 E* sqrt(R*)``, and
    ``t_c = 2 (delta_max / v) int_0^1 dx / sqrt(1 - x^(5/2)) = 2.9432 delta_max / v``.
    """
    k = hertz_constant(e_star, r_star)
    delta_max = (15.0 * mass * speed**2 / (16.0 * e_star * math.sqrt(r_star))) ** 0.4
    f_max = k**0.4 * (1.25 * mass * speed**2) ** 0.6
    return {"delta_max": delta_max, "F_max": f_max, "t_c": 2.9432 * delta_max / speed}
