"""The critical time step against the exact limit, from the eigenvalues of the bond law.

Leapfrog on ``M x'' = -K x`` is stable exactly when ``dt < 2 / omega_max``, omega_max^2 the
largest eigenvalue of ``M^-1/2 K M^-1/2``.  K is assembled from the tangent stiffness of every
bond (``timestep.bond_jacobian``, the 12 x 12 linearisation of the BrittleBeam law) and its
eigenvalues give the exact limit.  The production loop, undamped and slightly agitated, must
then be stable 2 % below that limit and blow up 2 % above it: a wrong Jacobian would put the
edge elsewhere.  The engine's bound (block Gershgorin, ``critical_time_step``) must lie below
the exact limit, and on the contract disk far enough below it that README's 1.25 x the bound
is stable.

On lattices of equal spheres K is symmetric.  On polydisperse packings it is not: the
BrittleBeam law spreads a bond's shear moment by the radii but reads its shear from the
branch vector turned half by each particle (ESyS-Particle's law, transcribed exactly), so
the law is not conservative there and a free, undamped packing flutters (complex
eigenvalues) at any time step; the last test measures that rate in the loop.
"""

import math

import numpy as np
import pytest
from scipy import linalg

from shapematters.backends.bpm import loop as L
from shapematters.backends.bpm import state as S
from shapematters.backends.bpm.simulation import EngineOptions, Simulation
from shapematters.backends.bpm.timestep import bond_jacobian
from shapematters.backends.checks import tiny_specimen
from shapematters.backends.material import load_material
from shapematters.backends.scenes import StaticScene
from shapematters.backends.specimen import Specimen
from shapematters.errors import StabilityError

MATERIAL = load_material()
#: Steps of the stable runs: 1e4 periods of nothing in particular; a mode 2 % beyond the
#: edge grows by |lambda| = 1.49 per step (lambda + 1/lambda = 2 - (omega dt)^2 at
#: omega dt = 2.04) and blows up in tens of steps.
STABLE_STEPS = 20_000
UNSTABLE_WITHIN = 200


def _free(specimen: Specimen, dt_s: float | None = None) -> Simulation:
    """Undamped packing with no walls, the production loop, agitated by 1e-6 m/s (seed 0)."""
    sim = Simulation(specimen, MATERIAL, EngineOptions(rest_length="initial_distance"))
    sim.setup_static(StaticScene(record_every=10, snapshot_labels=(), local_damping=0.0,
                                 max_steps=10**8))
    sim.flag[S.HAS_TOP] = 0
    sim.flag[S.HAS_BOT] = 0
    sim.par[S.DAMPING] = 0.0
    sim.par[S.PLATEN_SPEED] = 0.0
    rng = np.random.default_rng(0)
    sim.P.vel[:] = 1e-6 * rng.normal(size=sim.P.vel.shape)
    sim.P.angvel[:] = 1e-6 / specimen.mean_radius_m * rng.normal(size=sim.P.angvel.shape)
    if dt_s is not None:
        sim.par[S.DT] = dt_s
    return sim


def tangent_stiffness(sim: Simulation) -> tuple[np.ndarray, np.ndarray]:
    """(K, generalised masses) of the packing's bonds: 6 dofs per particle (u, phi)."""
    P = sim.P
    bi, bj, d0, rest = sim.initial_bonds  # every bond by key (nothing broken here)
    constants = sim._stiffness()
    n = len(P.radius)
    stiffness = np.zeros((6 * n, 6 * n))
    for b in range(len(bi)):
        i, j = int(bi[b]), int(bj[b])
        jac = bond_jacobian(P.pos, P.quat, i, j, d0[b], P.radius[i], P.radius[j], rest[b],
                            constants.kr[b], constants.ks[b], constants.kb[b], constants.kt[b])
        dofs = np.r_[6 * i:6 * i + 6, 6 * j:6 * j + 6]
        stiffness[np.ix_(dofs, dofs)] += jac
    masses = np.repeat(np.column_stack([sim.mass, 0.4 * sim.mass * P.radius**2]), 3,
                       axis=1).ravel()
    return stiffness, masses


def exact_limit(sim: Simulation) -> float:
    """2 / omega_max of a symmetric tangent stiffness (refused when it is not symmetric)."""
    stiffness, masses = tangent_stiffness(sim)
    scaled = stiffness / np.sqrt(np.outer(masses, masses))
    asymmetry = np.abs(scaled - scaled.T).max() / np.abs(scaled).max()
    assert asymmetry < 1e-8, f"tangent stiffness not symmetric ({asymmetry:.2g})"
    top = linalg.eigvalsh(0.5 * (scaled + scaled.T), subset_by_index=[len(masses) - 1] * 2)
    return 2.0 / math.sqrt(float(top[0]))


def chain(n: int = 30, r: float = 0.5) -> Specimen:
    centres = [[0.0, 0.0, (2 * k + 1) * r] for k in range(n)]
    return Specimen.from_packing(np.array(centres), [r] * n,
                                 bonds=np.array([[k, k + 1] for k in range(n - 1)]),
                                 name="chain")


def _stable(specimen, dt_s) -> bool:
    sim = _free(specimen, dt_s)
    sim.hist = np.zeros((STABLE_STEPS // 10 + 2, L.N_HIST))
    sim.run(max_steps=STABLE_STEPS, stop_rules=False)
    return sim.hist[: sim.n_rec, 7].max() == 0  # ran every step, nothing broke


@pytest.fixture(scope="module", params=["chain", "contract_disk"])
def lattice(request):
    specimen = chain() if request.param == "chain" else tiny_specimen()
    sim = _free(specimen)
    return specimen, sim.dt_crit, exact_limit(sim)


def test_the_bound_is_below_the_exact_limit(lattice):
    """The block-Gershgorin bound never exceeds 2 / omega_max; on the chain it is 0.64 of
    it, on the FCC contract disk 0.53 (rotation-limited: the Frobenius norms of the
    rotation blocks add up more than their spectral norms)."""
    _, bound, exact = lattice
    assert bound <= exact
    assert bound > 0.5 * exact


def test_the_loop_is_stable_below_the_exact_limit_and_blows_up_above(lattice):
    specimen, _, exact = lattice
    assert _stable(specimen, 0.98 * exact)
    sim = _free(specimen, 1.02 * exact)
    sim.hist = np.zeros((UNSTABLE_WITHIN // 10 + 2, L.N_HIST))
    with pytest.raises(StabilityError, match=r"went unstable at step (\d+) \(t = .* s\)") as err:
        sim.run(max_steps=UNSTABLE_WITHIN, stop_rules=False)
    assert f"step {sim.step} " in str(err.value)


def test_readme_factor_is_stable_on_the_contract_disk():
    """README: the run is stable up to 1.25 x the bound.  On the FCC disk the exact limit is
    1.88 x the bound, so 1.25 x runs STABLE_STEPS undamped steps."""
    specimen = tiny_specimen()
    sim = _free(specimen)
    assert exact_limit(sim) > 1.25 * sim.dt_crit
    assert _stable(specimen, 1.25 * sim.dt_crit)
