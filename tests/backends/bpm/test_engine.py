"""The Numba engine through the protocol: determinism, threads, options, end-to-end scenes."""

import warnings

import numpy as np
import pandas.testing as pdt
import pytest

from shapematters import backends
from shapematters.backends.bpm.simulation import PrestressWarning
from shapematters.backends.checks import QUICK_DYNAMIC, QUICK_STATIC
from shapematters.backends.reduction import failure_min_broken, reduce_history
from shapematters.backends.scenes import StaticScene
from shapematters.backends.specimen import Specimen
from shapematters.errors import InputError


def test_same_specimen_same_result_bitwise(tiny):
    engine = backends.get("numba", threads=1)
    a = engine.run_static(tiny, scene=QUICK_STATIC)
    b = engine.run_static(tiny, scene=QUICK_STATIC)
    pdt.assert_frame_equal(a.history, b.history, check_exact=True)
    pdt.assert_frame_equal(a.events, b.events, check_exact=True)
    for label in a.snapshots:
        np.testing.assert_array_equal(a.snapshots[label], b.snapshots[label])


#: Scene of the 1-against-2-threads tests: platens at 5 m/s for 2 500 steps.  On the small
#: disk the first bond breaks at step 1 646 and the run ends by its failure rule before
#: step 3 000 (511 bonds broken); at QUICK_STATIC's 0.2 m/s, 2 000 steps reach a strain
#: of 6.4e-5 and break nothing, so the broken bonds' contacts were never summed on two
#: threads.
THREADS_SCENE = QUICK_STATIC.replace(platen_speed_m_s=5.0, max_steps=2500)


def test_one_and_two_threads_give_identical_results(tiny):
    """Per-bond forces are gathered per particle in a fixed order: thread count does not matter."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the short run may stop at max_steps
        one = backends.get("numba", threads=1).run_static(tiny, scene=THREADS_SCENE)
        two = backends.get("numba", threads=2).run_static(tiny, scene=THREADS_SCENE)
    assert len(one.events) > 0  # bonds broke: the contacts they leave are summed too
    pdt.assert_frame_equal(one.history, two.history, check_exact=True)
    pdt.assert_frame_equal(one.events, two.events, check_exact=True)
    assert one.provenance["threads"] == 1 and two.provenance["threads"] == 2


#: Length of the FCC rod of :func:`test_one_and_two_threads_agree_with_more_force_pass_blocks`:
#: the small disk's 8 mm section drawn out to 240 mm, 11 629 particles, the smallest
#: round length past the 11 314 particles at which ``state.block_count`` doubles from 8 to
#: 16 (n / 1000 = 2^3.5); loaded across the same 8 mm, so bonds break as early (in steps)
#: as on the small disk.
ROD_LENGTH_MM = 240.0


@pytest.mark.slow
def test_one_and_two_threads_agree_with_more_force_pass_blocks(tiny):
    """README's bitwise claim past both of the engine's size thresholds.

    The small disk (175 particles) has the force pass's minimum of 8 blocks and is below
    ``PARALLEL_MIN_PARTICLES``; the rod has 16 blocks, which Numba splits between the
    two threads, and would run on every thread by default.  Its histories, breaks
    and snapshots on 1 and 2 threads are the same bits.  A data race in the force pass
    (cross-block bonds added straight into the loads of particles that another task
    owns, right on one thread) makes this test and the small disk's fail: see the
    commit that added it.
    """
    from shapematters.backends.bpm.engine import PARALLEL_MIN_PARTICLES
    from shapematters.backends.bpm.state import block_count
    from shapematters.backends.checks import tiny_specimen

    rod = tiny_specimen(thickness_mm=ROD_LENGTH_MM)
    assert block_count(tiny.n_particles) == 8
    assert block_count(rod.n_particles) == 16 and rod.n_particles > PARALLEL_MIN_PARTICLES
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the short run stops at max_steps by design
        one = backends.get("numba", threads=1).run_static(rod, scene=THREADS_SCENE)
        two = backends.get("numba", threads=2).run_static(rod, scene=THREADS_SCENE)
    assert one.provenance["threads"] == 1 and two.provenance["threads"] == 2
    assert len(one.events) > 0  # bonds broke: the contacts they leave are summed too
    pdt.assert_frame_equal(one.history, two.history, check_exact=True)
    pdt.assert_frame_equal(one.events, two.events, check_exact=True)
    assert one.snapshots.keys() == two.snapshots.keys()
    for label in one.snapshots:
        np.testing.assert_array_equal(one.snapshots[label], two.snapshots[label])


def test_static_quality_and_snapshots(tiny):
    result = backends.get("numba", threads=1).run_static(tiny, scene=QUICK_STATIC)
    assert result.provenance["stop_reason"] == "force_drop"
    assert result.quality["force_imbalance"] < 0.1  # quasi-static: top and bottom agree
    assert result.quality["kinetic_ratio"] < 0.05
    assert set(result.snapshots) == {"pre50", "pre90", "peak", "end"}
    assert result.quality["snapshot_pre50_force_fraction"] == pytest.approx(0.5, abs=0.03)
    assert result.quality["snapshot_pre90_force_fraction"] == pytest.approx(0.9, abs=0.03)
    broken_at_end = np.isnan(result.snapshots["end"]).sum()
    assert broken_at_end == len(result.events) > 0
    assert {"tensile", "shear"} >= set(result.events["mode"])


def test_dynamic_run_starts_with_the_drop_energy(tiny):
    result = backends.get("numba", threads=1).run_dynamic(tiny, scene=QUICK_DYNAMIC)
    scene = QUICK_DYNAMIC
    ball_mass = result.provenance["ball_mass_kg"]
    expected = 0.5 * ball_mass * scene.impact_velocity_m_s**2
    assert result.history["kinetic_energy_J"].iloc[0] == pytest.approx(expected, rel=1e-3)
    assert result.quality["ball_speed_in_m_s"] == pytest.approx(scene.impact_velocity_m_s,
                                                                 rel=1e-3)
    assert 0 <= result.quality["energy_dissipated_fraction"] < 1


def test_bad_engine_options_are_refused():
    with pytest.raises(InputError, match="rest_length must be one of"):
        backends.get("numba", rest_length="whatever")
    with pytest.raises(InputError, match="ball_contact must be 'linear' or 'hertz'"):
        backends.get("numba", ball_contact="soft")
    with pytest.raises(InputError, match="threads must be an integer from 1 to"):
        backends.get("numba", threads=99)


def test_bad_snapshot_label_is_refused(tiny):
    with pytest.raises(InputError, match="unknown snapshot label 'middle'"):
        backends.get("numba").run_static(tiny, scene=QUICK_STATIC, snapshot_labels=("middle",))


def test_gapped_packing_warns_about_prestress():
    centres = np.array([[0, 0, 0.5], [0, 0, 1.52]])  # gap 2 % of the pair's mean radius
    specimen = Specimen.from_packing(centres, [0.5, 0.5], bonds=np.array([[0, 1]]))
    with pytest.warns(PrestressWarning, match="do not touch"):
        backends.get("numba", threads=1).run_static(specimen, scene=QUICK_STATIC, max_strain=0.01)
    with warnings.catch_warnings():
        warnings.simplefilter("error", PrestressWarning)
        backends.get("numba", threads=1, rest_length="initial_distance").run_static(
            specimen, scene=QUICK_STATIC, max_strain=0.01)


def _rock_mesh(seed=4):
    import trimesh

    rng = np.random.default_rng(seed)
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=6.0)
    directions = mesh.vertices / np.linalg.norm(mesh.vertices, axis=1)[:, None]
    bumps = 1.0 + 0.15 * np.sin(3 * directions[:, 0] + 1) * np.cos(2 * directions[:, 1])
    stretch = np.array([1.3, 1.0, 0.75]) * (1.0 + 0.05 * rng.normal(size=3))
    mesh.vertices = directions * (6.0 * bumps[:, None]) * stretch
    return mesh


@pytest.mark.slow
@pytest.mark.parametrize("shape", ["disk", "rock"])
def test_end_to_end_static_and_dynamic_at_coarse_resolution(shape):
    import trimesh

    mesh = (trimesh.creation.cylinder(radius=10.0, height=10.0, sections=48) if shape == "disk"
            else _rock_mesh())
    # the rock at 6 across (91 particles): at 4 it has 21, too few for a stiffness window
    specimen = Specimen.from_mesh(mesh, particles_across=4 if shape == "disk" else 6, seed=1,
                                  rest=shape == "rock", name=shape)
    engine = backends.get("numba")  # the defaults: ESyS's rest length, frictional platens
    static = engine.run_static(specimen, platen_speed_m_s=0.2)
    dynamic = engine.run_dynamic(specimen, max_duration_s=3e-4)
    for result in (static, dynamic):
        assert np.isfinite(list(result.outputs().values())).all()
        assert result.peak_force_kN > 0 and result.stiffness_kN > 0
        assert len(result.events) > 0
    # README: a static run ends at failure, by the one rule (a specimen that never fails is a
    # defect of the scene, not a pass); F_f is the shared first crack of its own history
    assert static.provenance["stop_reason"] == "force_drop"
    history = static.history
    min_broken = failure_min_broken(specimen.n_bonds, StaticScene().stop_min_broken_fraction)
    outputs, index = reduce_history(history["strain"].to_numpy(), history["force_kN"].to_numpy(),
                                    specimen.h0_mm, "static", history["bonds_broken"].to_numpy(),
                                    min_broken)
    assert static.peak_force_kN == outputs["peak_force_kN"]
    assert history["bonds_broken"].iloc[-1] - history["bonds_broken"].iloc[index] >= min_broken
    assert static.quality["force_imbalance"] < 0.2
