"""Verification of the engine's dynamics against analytic answers.

Impacts of a sphere on a wall (Hertz and linear: peak force, contact time,
energy), a bonded bar (wave speed from the bond stiffness) and a requested step
above the bound refused (the bound against the exact limit: ``test_timestep.py``).
Each case runs the production time loop (:func:`shapematters.backends.bpm.loop.run_chunk`)
on a purpose-built scene.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from shapematters.backends.bpm import loop as L
from shapematters.backends.bpm import state as S
from shapematters.backends.bpm.bondlaw import hertz_modulus
from shapematters.backends.bpm.contact import HERTZ, LINEAR
from shapematters.backends.bpm.simulation import EngineOptions, Simulation
from shapematters.backends.checks import tiny_specimen
from shapematters.backends.material import load_material, load_steel
from shapematters.backends.scenes import StaticScene
from shapematters.backends.specimen import Specimen
from shapematters.errors import SetupError

MATERIAL = load_material()


def _free_simulation(centres_mm, radii_mm, bonds=None, record_every=1):
    """A Simulation with no walls moving, no damping and no stop rules."""
    specimen = Specimen.from_packing(np.asarray(centres_mm, float), np.asarray(radii_mm, float),
                                     bonds=bonds)
    sim = Simulation(specimen, MATERIAL, EngineOptions(rest_length="initial_distance"))
    sim.setup_static(StaticScene(record_every=record_every, snapshot_labels=(), local_damping=0.0,
                                 max_steps=10**7))
    sim.par[S.DAMPING] = 0.0
    sim.par[S.PLATEN_SPEED] = 0.0
    sim.par[S.RAMP_TIME] = 0.0
    return sim


def _impact(law, speed=2.0, radius_mm=1.0, steps_per_contact=4000):
    sim = _free_simulation([[0.0, 0.0, radius_mm]], [radius_mm])
    sim.flag[S.HAS_TOP] = 0
    sim.flag[S.WALL_LAW] = law
    steel = load_steel()
    e_star = hertz_modulus(MATERIAL.contact_youngs_modulus_Pa, MATERIAL.contact_poisson_ratio,
                           steel.youngs_modulus_Pa, steel.poisson_ratio)
    sim.par[S.WALL_HERTZ] = e_star
    r = radius_mm * 1e-3
    m = MATERIAL.density_kg_m3 * 4 / 3 * math.pi * r**3
    k_lin = sim.par[S.WALL_K] * r
    if law == HERTZ:
        k = 4 / 3 * e_star * math.sqrt(r)
        delta_max = (15 * m * speed**2 / (16 * e_star * math.sqrt(r))) ** 0.4
        integral = quad(lambda x: 1 / math.sqrt(1 - x**2.5), 0, 1)[0]
        expected = {"t_c": 2 * delta_max / speed * integral,
                    "F_max": k**0.4 * (1.25 * m * speed**2) ** 0.6}
    else:
        expected = {"t_c": math.pi * math.sqrt(m / k_lin), "F_max": speed * math.sqrt(k_lin * m)}
    dt = expected["t_c"] / steps_per_contact
    sim.par[S.DT] = dt
    sim.P.vel[0, 2] = -speed
    n = int(1.3 * steps_per_contact)
    sim.hist = np.zeros((n + 2, L.N_HIST))
    sim.run(max_steps=n, stop_rules=False)
    h = sim.hist[: sim.n_rec]
    force = h[:, L.H_FORCE_BOTTOM]
    contact_time = (force > 0).sum() * dt
    energy = h[:, L.H_KINETIC] + h[:, L.H_STORED]
    return expected, {"F_max": force.max(), "t_c": contact_time}, energy, sim


@pytest.mark.parametrize("law", [HERTZ, LINEAR], ids=["hertz", "linear"])
def test_sphere_wall_impact_matches_analytic(law):
    """Peak force and contact time within 2 % (REFERENCE 4.6); energy conserved within 1e-4."""
    expected, measured, energy, sim = _impact(law)
    assert measured["F_max"] == pytest.approx(expected["F_max"], rel=0.02)
    assert measured["t_c"] == pytest.approx(expected["t_c"], rel=0.02)
    assert np.abs(energy - energy[0]).max() / energy[0] < 1e-4
    assert sim.P.vel[0, 2] == pytest.approx(2.0, rel=1e-3)  # elastic rebound


def test_bonded_pair_oscillation_conserves_energy():
    """Two bonded spheres, stretched and released (undamped): energy constant within 1e-4."""
    r = 0.5
    sim = _free_simulation([[0, 0, 5 * r], [0, 0, 7 * r]], [r, r], bonds=np.array([[0, 1]]))
    sim.flag[S.HAS_TOP] = 0
    sim.flag[S.HAS_BOT] = 0
    sim.par[S.DT] = 0.005 * sim.dt_crit
    sim.P.pos[1, 2] += 1e-3 * r * 1e-3  # 1e-3 strain, below the break strain
    sim.hist = np.zeros((8002, L.N_HIST))
    sim.run(max_steps=8000, stop_rules=False)
    h = sim.hist[: sim.n_rec]
    energy = h[:, L.H_KINETIC] + h[:, L.H_STORED]
    assert h[:, L.H_BROKEN].max() == 0  # the bond held
    assert np.abs(energy - energy[0]).max() / energy[0] < 1e-4
    assert h[:, L.H_KINETIC].max() > 0.5 * energy[0]  # it did oscillate (energy went kinetic)


def test_bonded_bar_wave_speed_matches_bond_stiffness():
    """A piston pushes one end of a 70-particle bonded chain; the front travels at L sqrt(Kr/m).

    Arrival = first time a particle moves at half the piston speed; the speed is
    measured between particles 20 and 60 (ends excluded) and must be within 3 %
    (the dispersion of a discrete chain shifts the half-amplitude point by
    O(n^1/3) sites, which largely cancels in the difference).
    """
    r = 0.5
    n = 70
    centres = [[0.0, 0.0, (2 * k + 1) * r] for k in range(n)]
    bonds = np.array([[k, k + 1] for k in range(n - 1)])
    sim = _free_simulation(centres, [r] * n, bonds=bonds)
    sim.flag[S.HAS_TOP] = 0
    sim.flag[S.HAS_BOT] = 0
    # particle 0 is a heavy piston moving at v_p
    v_p = 1e-3
    first = int(np.nonzero(sim.order == 0)[0][0])
    sim.P.inv_mass[first] *= 1e-9
    sim.P.inv_inertia[first] *= 1e-9
    sim.P.vel[first, 2] = v_p
    m = MATERIAL.density_kg_m3 * 4 / 3 * math.pi * (r * 1e-3) ** 3
    kr = math.pi * MATERIAL.bond_youngs_modulus_Pa * (r * 1e-3) ** 2 / (2 * r * 1e-3)
    spacing = 2 * r * 1e-3
    c = spacing * math.sqrt(kr / m)
    dt = 0.05 * math.sqrt(m / kr)
    sim.par[S.DT] = dt
    steps = int(1.2 * n * spacing / c / dt)
    arrival = {}
    watch = {k: int(np.nonzero(sim.order == k)[0][0]) for k in (20, 60)}
    for _ in range(steps // 20):
        sim.run(max_steps=sim.step + 20, stop_rules=False)
        for k, idx in watch.items():
            if k not in arrival and sim.P.vel[idx, 2] >= 0.5 * v_p:
                arrival[k] = sim.step * dt
    measured = (60 - 20) * spacing / (arrival[60] - arrival[20])
    assert measured == pytest.approx(c, rel=0.03)


def test_requested_step_above_the_limit_is_refused():
    from shapematters.backends.bpm.engine import NumbaBackend

    specimen = tiny_specimen()
    sim = Simulation(specimen, MATERIAL, EngineOptions())
    sim.setup_static(StaticScene())
    limit = sim.dt_crit
    engine = NumbaBackend(threads=1)
    with pytest.raises(SetupError, match=r"dt_s = .* s is above the stability limit .* s"):
        engine.run_static(specimen, dt_s=1.05 * limit)
    with pytest.raises(SetupError, match="dt_safety = 1.5 would step above the stability limit"):
        engine.run_static(specimen, dt_safety=1.5)
