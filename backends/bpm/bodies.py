"""The rigid bodies: particle-wall and ball-particle forces (pass 2 of a step) and their motion.

Walls (platens, the rod end) and the SILC ball act on the particles within the
Verlet skin of them (``C.top``, ``C.bottom``, ``C.ball``, rebuilt with the
neighbour list).  Each such particle has a row in ``C.wall`` (the sorted union
of the three lists) holding the wall force and moment of the step and its
stored wall shear force; after the three loops each particle's row is added to
its load once, which is where the integrator used to add it.
"""

from __future__ import annotations

import math

from numba import njit

from shapematters.backends.bpm import state as S
from shapematters.backends.bpm.contact import HERTZ, normal_spring


@njit(cache=True, inline="always", error_model="numpy")
def wall_friction(vel, angvel, i, shear, force, u, r, side, fn, mu, ks_per_r, dt):
    """Coulomb friction of particle i on a wall of normal -side z; returns its elastic energy.

    The wall (platen or rod end) touches the particle at ``x_i + side r z``; the
    tangential force is incremental, ``F_t <- F_t - ks v_c dt`` with ``v_c`` the
    velocity of the particle's contact point (the walls move only along z) and
    ``ks = ks_per_r r`` (the particle contacts' ks / kn times the wall's kn),
    capped at ``mu F_n`` (Cundall & Strack 1979; YADE's and PFC's frictional
    walls).  It acts at the contact point, so it also exerts the moment
    ``(side r z) x F_t`` on the particle.  The stored force is ``shear[u]``; the
    force and moment are added to ``force[u]``.
    """
    ks = ks_per_r * r
    wx = angvel[i, 0]
    wy = angvel[i, 1]
    # contact point velocity v + w x (0, 0, side r)
    vcx = vel[i, 0] + side * r * wy
    vcy = vel[i, 1] - side * r * wx
    fx = shear[u, 0] - ks * vcx * dt
    fy = shear[u, 1] - ks * vcy * dt
    cap = mu * fn
    size = math.sqrt(fx * fx + fy * fy)
    if size > cap:
        scale = cap / size
        fx *= scale
        fy *= scale
    shear[u, 0] = fx
    shear[u, 1] = fy
    force[u, 0] += fx
    force[u, 1] += fy
    # moment (0, 0, side r) x (fx, fy, 0)
    force[u, 3] -= side * r * fy
    force[u, 4] += side * r * fx
    return 0.5 * (fx * fx + fy * fy) / ks


@njit(cache=True)
def _wall(P, C, cand, slot, z_wall, side, par, law, mu_wall, ks_wall, dt, energy):
    """Linear (or Hertz) frictional wall at z_wall, normal -side z.

    Returns (force on the wall, ``energy`` plus the springs' elastic energy).
    """
    total = 0.0
    for k in range(cand.shape[0]):
        i = cand[k]
        u = slot[k]
        r = P.radius[i]
        if side > 0.0:
            overlap = P.pos[i, 2] + r - z_wall
        else:
            overlap = z_wall - (P.pos[i, 2] - r)
        if overlap > 0.0:
            f, e = normal_spring(overlap, par[S.WALL_K] * r,
                                 4.0 / 3.0 * par[S.WALL_HERTZ] * math.sqrt(r), law)
            if side > 0.0:
                C.wall_force[u, 2] -= f
            else:
                C.wall_force[u, 2] += f
            total += f
            energy += e
            if mu_wall > 0.0:
                energy += wall_friction(P.vel, P.angvel, i, C.wall_shear, C.wall_force, u, r,
                                        side, f, mu_wall, ks_wall, dt)
        elif mu_wall > 0.0:
            C.wall_shear[u, 0] = 0.0
            C.wall_shear[u, 1] = 0.0
    return total, energy


@njit(cache=True)
def _ball(P, C, body, par, flag, energy):
    """Ball-particle springs; returns the force on the ball and ``energy`` plus theirs."""
    big = par[S.BALL_R]
    bx = body[S.BALL_X]
    by = body[S.BALL_Y]
    bz = body[S.BALL_Z]
    law = flag[S.BALL_LAW]
    fbx = 0.0
    fby = 0.0
    fbz = 0.0
    touching = 0
    for k in range(C.ball.shape[0]):
        i = C.ball[k]
        u = C.ball_slot[k]
        r = P.radius[i]
        dx = P.pos[i, 0] - bx
        dy = P.pos[i, 1] - by
        dz = P.pos[i, 2] - bz
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        overlap = big + r - dist
        if overlap > 0.0:
            c_hertz = 4.0 / 3.0 * par[S.BALL_HERTZ] * math.sqrt(big * r / (big + r))
            f, e = normal_spring(overlap, par[S.BALL_K] * r, c_hertz, law)
            s = f / dist
            C.wall_force[u, 0] += s * dx
            C.wall_force[u, 1] += s * dy
            C.wall_force[u, 2] += s * dz
            fbx -= s * dx
            fby -= s * dy
            fbz -= s * dz
            energy += e
            touching += 1
    body[S.BALL_TOUCH] = touching
    return fbx, fby, fbz, energy


@njit(cache=True)
def walls_and_ball(P, C, body, par, flag):
    """Pass 2: forces between particles and the rigid bodies; returns their elastic energy.

    Sets the body forces ``F_TOP``, ``F_BOT``, ``F_BALL_*`` and adds each
    particle's wall force and moment to its load.
    """
    C.wall_force[:, :] = 0.0
    wall_law = flag[S.WALL_LAW]
    mu_wall = par[S.WALL_MU]
    ks_wall = par[S.KS_CONTACT] / par[S.KN_CONTACT] * par[S.WALL_K]
    dt = par[S.DT]
    energy = 0.0
    f_top = 0.0
    f_bot = 0.0
    if flag[S.HAS_TOP] != 0:
        f_top, energy = _wall(P, C, C.top, C.top_slot, body[S.TOP_Z], 1.0, par, wall_law,
                              mu_wall, ks_wall, dt, energy)
    if flag[S.HAS_BOT] != 0:
        f_bot, energy = _wall(P, C, C.bottom, C.bottom_slot, body[S.BOT_Z], -1.0, par,
                              wall_law, mu_wall, ks_wall, dt, energy)
    fbx = 0.0
    fby = 0.0
    fbz = 0.0
    if flag[S.HAS_BALL] != 0:
        fbx, fby, fbz, energy = _ball(P, C, body, par, flag, energy)
        if flag[S.HAS_BOT] != 0:
            overlap = body[S.BOT_Z] - (body[S.BALL_Z] - par[S.BALL_R])
            if overlap > 0.0:
                f, e = normal_spring(overlap, 0.0, par[S.BALL_ROD_HERTZ], HERTZ)
                fbz += f
                f_bot += f
                energy += e
        f_top = fbz  # the ball is the top loading body: upward force, compressive positive
    else:
        body[S.BALL_TOUCH] = 0
    body[S.F_TOP] = f_top
    body[S.F_BOT] = f_bot
    body[S.F_BALL_X] = fbx
    body[S.F_BALL_Y] = fby
    body[S.F_BALL_Z] = fbz
    for u in range(C.wall.shape[0]):
        p = C.wall[u]
        for c in range(6):
            P.load[p, c] += C.wall_force[u, c]
    return energy


@njit(cache=True)
def move_ball(body, par, dt):
    """Leapfrog step of the ball under its force; returns its kinetic energy at t_n."""
    inv_m = par[S.BALL_INV_M]
    vx = body[S.BALL_VX] + body[S.F_BALL_X] * inv_m * dt
    vy = body[S.BALL_VY] + body[S.F_BALL_Y] * inv_m * dt
    vz = body[S.BALL_VZ] + body[S.F_BALL_Z] * inv_m * dt
    sx = 0.5 * (vx + body[S.BALL_VX])
    sy = 0.5 * (vy + body[S.BALL_VY])
    sz = 0.5 * (vz + body[S.BALL_VZ])
    body[S.BALL_VX] = vx
    body[S.BALL_VY] = vy
    body[S.BALL_VZ] = vz
    body[S.BALL_X] += vx * dt
    body[S.BALL_Y] += vy * dt
    body[S.BALL_Z] += vz * dt
    return 0.5 * (sx * sx + sy * sy + sz * sz) / inv_m


@njit(cache=True)
def move_platen(body, par, step, dt):
    """The top platen moves down at the ramped speed; its work is accumulated."""
    t_mid = (step + 0.5) * dt
    speed = par[S.PLATEN_SPEED]
    if par[S.RAMP_TIME] > 0.0 and t_mid < par[S.RAMP_TIME]:
        speed *= t_mid / par[S.RAMP_TIME]
    body[S.TOP_V] = -speed
    body[S.WORK_IN] += body[S.F_TOP] * speed * dt
    body[S.TOP_Z] -= speed * dt


@njit(cache=True)
def move_rod(body, par, dt):
    """The rod end yields at F / Z (impedance rod); the energy it takes is accumulated."""
    v_rod = body[S.F_BOT] * par[S.ROD_INV_Z]
    body[S.BOT_V] = -v_rod
    body[S.WORK_ROD] += body[S.F_BOT] * v_rod * dt
    body[S.BOT_Z] -= v_rod * dt
