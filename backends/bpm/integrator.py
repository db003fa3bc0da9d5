"""Time integration: leapfrog (symplectic Euler) with rotations and local (Cundall) damping.

ESyS-Particle's scheme (``CParticle::integrate``, ``CRotParticle::integrate``)::

    F_d  = F - gamma |F| sign(v)           (per component; same for the moment)
    v   <- v + F_d / m dt                  x <- x + v dt
    w   <- w + M_d / I dt                  q <- normalise(q + dt/2 (0, w) q)

with velocities living at half steps (leapfrog; positions are second-order
accurate).  ``w`` is the angular velocity in the world frame and ``q`` maps the
body frame to the world, so ``(0, w) q`` is the quaternion derivative; spheres
have ``I = 2/5 m r^2`` and no gyroscopic term.  The damping coefficient
gamma is the scene's ``local_damping`` (static runs) or 0 (impact runs).

Each particle's force and moment is its load (the block-internal bonds and
contacts, added directly by the force pass, then the walls and the ball), plus
its cross-block bond and contact entries (the particle's own contiguous CSR
entries), always in the same order, so the result does not depend on the
number of threads (see :func:`~shapematters.backends.bpm.forces.interaction_forces`).

Recorded steps also store the kinetic energy with the synchronised velocity
``(v_{n-1/2} + v_{n+1/2}) / 2``, the velocity-Verlet estimate at the time of
the positions, so that energy conservation can be checked to O(dt^2).
"""

from __future__ import annotations

import math

from numba import njit, prange


@njit(cache=True, inline="always", error_model="numpy")
def _damped(force, velocity, gamma):
    """F - gamma |F| sign(v), branch free (a branch on the sign of v mispredicts half the time).

    Same bits as the branched form: multiplying by sign(v) = +-1 or 0 is exact.
    """
    sign = (1.0 if velocity > 0.0 else 0.0) - (1.0 if velocity < 0.0 else 0.0)
    return force - gamma * abs(force) * sign


@njit(cache=True, parallel=True, error_model="numpy")
def gather_and_integrate(P, B, C, dt, gamma, record):
    """Total force and moment on every particle (load + cross entries), then one step.

    Returns the largest squared displacement since the last neighbour build.
    """
    # Unpack every array first: Numba loses writes made through tuple attributes in a prange.
    pos, vel, quat, angvel = P.pos, P.vel, P.quat, P.angvel
    inv_mass, inv_inertia, pos_ref = P.inv_mass, P.inv_inertia, P.pos_ref
    kinetic, load = P.kinetic, P.load
    bptr, bentry = B.xptr, B.xentry
    cptr, centry = C.xptr, C.xentry
    n = pos.shape[0]
    worst = 0.0
    for i in prange(n):
        fx = load[i, 0]
        fy = load[i, 1]
        fz = load[i, 2]
        mx = load[i, 3]
        my = load[i, 4]
        mz = load[i, 5]
        for k in range(bptr[i], bptr[i + 1]):
            fx += bentry[k, 0]
            fy += bentry[k, 1]
            fz += bentry[k, 2]
            mx += bentry[k, 3]
            my += bentry[k, 4]
            mz += bentry[k, 5]
        for k in range(cptr[i], cptr[i + 1]):
            fx += centry[k, 0]
            fy += centry[k, 1]
            fz += centry[k, 2]
            mx += centry[k, 3]
            my += centry[k, 4]
            mz += centry[k, 5]
        vx = vel[i, 0]
        vy = vel[i, 1]
        vz = vel[i, 2]
        wx = angvel[i, 0]
        wy = angvel[i, 1]
        wz = angvel[i, 2]
        fx = _damped(fx, vx, gamma)
        fy = _damped(fy, vy, gamma)
        fz = _damped(fz, vz, gamma)
        mx = _damped(mx, wx, gamma)
        my = _damped(my, wy, gamma)
        mz = _damped(mz, wz, gamma)
        im = inv_mass[i] * dt
        ii = inv_inertia[i] * dt
        nvx = vx + fx * im
        nvy = vy + fy * im
        nvz = vz + fz * im
        nwx = wx + mx * ii
        nwy = wy + my * ii
        nwz = wz + mz * ii
        if record:
            sx = 0.5 * (vx + nvx)
            sy = 0.5 * (vy + nvy)
            sz = 0.5 * (vz + nvz)
            ox = 0.5 * (wx + nwx)
            oy = 0.5 * (wy + nwy)
            oz = 0.5 * (wz + nwz)
            kinetic[i] = 0.5 * ((sx * sx + sy * sy + sz * sz) / inv_mass[i]
                                + (ox * ox + oy * oy + oz * oz) / inv_inertia[i])
        vel[i, 0] = nvx
        vel[i, 1] = nvy
        vel[i, 2] = nvz
        angvel[i, 0] = nwx
        angvel[i, 1] = nwy
        angvel[i, 2] = nwz
        x = pos[i, 0] + nvx * dt
        y = pos[i, 1] + nvy * dt
        z = pos[i, 2] + nvz * dt
        pos[i, 0] = x
        pos[i, 1] = y
        pos[i, 2] = z
        # q <- q + dt/2 (0, w) q, normalised
        qw = quat[i, 0]
        qx = quat[i, 1]
        qy = quat[i, 2]
        qz = quat[i, 3]
        h = 0.5 * dt
        uw = qw - h * (nwx * qx + nwy * qy + nwz * qz)
        ux = qx + h * (nwx * qw + (nwy * qz - nwz * qy))
        uy = qy + h * (nwy * qw + (nwz * qx - nwx * qz))
        uz = qz + h * (nwz * qw + (nwx * qy - nwy * qx))
        inv = 1.0 / math.sqrt(uw * uw + ux * ux + uy * uy + uz * uz)
        quat[i, 0] = uw * inv
        quat[i, 1] = ux * inv
        quat[i, 2] = uy * inv
        quat[i, 3] = uz * inv
        ex = x - pos_ref[i, 0]
        ey = y - pos_ref[i, 1]
        ez = z - pos_ref[i, 2]
        worst = max(worst, ex * ex + ey * ey + ez * ez)
    return worst
