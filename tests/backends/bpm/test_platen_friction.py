"""Frictional platens: Coulomb friction at particle-wall contacts (static scenes)."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
from numba import njit

from shapematters import backends
from shapematters.backends.bpm import state as S
from shapematters.backends.bpm.bodies import wall_friction
from shapematters.backends.scenes import StaticScene
from shapematters.errors import InputError


@njit(cache=True)
def _friction(vel, angvel, shear, force, r, side, fn, mu, ks_per_r, dt):
    return wall_friction(vel, angvel, 0, shear, force, 0, r, side, fn, mu, ks_per_r, dt)


def _call(P, r, side, fn, mu, ks_per_r, dt):
    """Friction on particle 0, whose wall row is row 0 of P.wall_shear and P.force."""
    return _friction(P.vel, P.angvel, P.wall_shear, P.force, r, side, fn, mu, ks_per_r, dt)


def particles(vel, angvel):
    """One particle's velocities and its wall row (stored shear force, force and moment)."""
    return SimpleNamespace(vel=np.array([vel], float), angvel=np.array([angvel], float),
                           wall_shear=np.zeros((1, 2)), force=np.zeros((1, 6)))


def test_elastic_stick_then_coulomb_slip_with_the_contact_moment():
    r, ks_per_r, dt, fn, mu = 1e-3, 2e9, 1e-8, 10.0, 0.3
    ks = ks_per_r * r
    # the contact point of a particle under the top wall (side +1) moves at v + w x (0, 0, r)
    P = particles([0.2, 0.0, 0.0], [0.0, 50.0, 0.0])
    v_contact = 0.2 + r * 50.0
    energy = _call(P, r, 1.0, fn, mu, ks_per_r, dt)
    ft = -ks * v_contact * dt  # one elastic increment, far below the cap
    assert P.force[0, 0] == pytest.approx(ft, rel=1e-12)
    assert P.force[0, 1] == 0.0
    # moment (0, 0, r) x (ft, 0, 0) = (0, r ft, 0)
    assert P.force[0, 4] == pytest.approx(r * ft, rel=1e-12)
    assert P.force[0, 3] == 0.0
    assert energy == pytest.approx(0.5 * ft * ft / ks, rel=1e-12)
    # keep sliding: the stored force grows linearly until it reaches mu F_n, then stays there
    for _ in range(10_000):
        P.force[:] = 0.0
        _call(P, r, 1.0, fn, mu, ks_per_r, dt)
    assert math.hypot(P.wall_shear[0, 0], P.wall_shear[0, 1]) == pytest.approx(mu * fn, rel=1e-12)
    assert P.wall_shear[0, 0] < 0.0  # opposes the sliding


def test_bottom_wall_moment_has_the_opposite_lever():
    r = 1e-3
    P = particles([0.0, 0.1, 0.0], [0.0, 0.0, 0.0])
    _call(P, r, -1.0, 5.0, 0.5, 1e9, 1e-8)
    fy = P.force[0, 1]
    assert fy < 0.0
    # moment (0, 0, -r) x (0, fy, 0) = (r fy, 0, 0)
    assert P.force[0, 3] == pytest.approx(r * fy, rel=1e-12)


def test_platen_friction_is_validated_and_recorded():
    with pytest.raises(InputError, match="platen_friction"):
        StaticScene(platen_friction=-0.1)
    assert StaticScene().platen_friction == 0.3
    from shapematters.backends.checks import tiny_specimen

    result = backends.get("numba", threads=1).run_static(tiny_specimen(), platen_speed_m_s=1.0,
                                                         platen_friction=0.0)
    assert result.provenance["scene_platen_friction"] == 0.0


def _sliding_pair(friction: float, speed: float = 1.0, steps: int = 150):
    """Two bonded spheres on the z axis between the static scene's platens, both sliding at
    ``speed`` along x: the production loop with platen friction ``friction``, undamped."""
    from shapematters.backends.bpm import loop as L
    from shapematters.backends.bpm.simulation import EngineOptions, Simulation
    from shapematters.backends.checks import two_particle_specimen
    from shapematters.backends.material import load_material

    specimen = two_particle_specimen()
    sim = Simulation(specimen, load_material(), EngineOptions())
    sim.setup_static(StaticScene(platen_friction=friction, local_damping=0.0, record_every=1,
                                 snapshot_labels=(), platen_speed_m_s=0.1))
    sim.P.vel[:, 0] = speed
    sim.hist = np.zeros((steps + 2, L.N_HIST))
    sim.run(max_steps=steps, stop_rules=False)
    return sim


@pytest.mark.parametrize("friction", [0.3, 0.6])
def test_friction_acts_in_the_static_scene(friction):
    """Sliding on both platens: the pair loses x momentum mu sum (N_top + N_bottom) dt.

    Newton's second law with Coulomb sliding friction, the platen forces N read from the
    run's own history (every step recorded): the loss is the friction's impulse to 1e-9
    (round-off), and without friction the momentum is unchanged to the last bit.  Both
    contact points still slide forward at the end (the law's premise), so every step's
    friction is at its cap: 150 steps (8 us) into the platen ramp, friction has taken about
    a quarter of the momentum (by 400 steps it has stopped the pair, whose contacts stick).
    """
    speed = 1.0
    sim = _sliding_pair(friction, speed)
    dt = float(sim.par[S.DT])
    h = sim.hist[: sim.n_rec]
    normal_impulse = (h[:, 3] + h[:, 4]).sum() * dt
    momentum = float((sim.mass * sim.P.vel[:, 0]).sum())
    start = float(sim.mass.sum() * speed)
    loss = start - momentum
    assert normal_impulse > 0
    assert loss == pytest.approx(friction * normal_impulse, rel=1e-9)
    assert loss > 0.1 * start  # a measurable effect: friction took more than 10 % of it
    # the premise: both contact points still slide in +x (top at +r z, bottom at -r z)
    z = sim.P.pos[:, 2]
    top, bottom = int(np.argmax(z)), int(np.argmin(z))
    r = sim.P.radius
    assert sim.P.vel[top, 0] + r[top] * sim.P.angvel[top, 1] > 0
    assert sim.P.vel[bottom, 0] - r[bottom] * sim.P.angvel[bottom, 1] > 0

    frictionless = _sliding_pair(0.0, speed)
    assert float((frictionless.mass * frictionless.P.vel[:, 0]).sum()) == start
