"""ESyS-Particle and YADE adapters on small packings (Debian packages; CI installs them).

Skipped with a reason only when an engine is not installed (users may not
have it); in CI both are installed, so nothing here is skipped.  Sizes are
kept small (2 to 108 particles) and runs are shared: one static run per
engine on the 108-sphere FCC block (``static_results``, through
:func:`shapematters.pipelines.engine_comparison.run`) and one two-particle run per engine at a
common time step (``pair_results``) serve several tests each.
"""

from __future__ import annotations

import math
import threading
from pathlib import Path

import numpy as np
import pandas.testing as pdt
import pytest

from shapematters.backends import Specimen, load_material
from shapematters.backends.bpm.bondlaw import brittle_beam_constants, wall_stiffness
from shapematters.backends.material import PLACEHOLDER_MATERIAL
from shapematters.backends.result import HISTORY_COLUMNS
from shapematters.backends.scenes import StaticScene

pytestmark = pytest.mark.engines

#: The placeholder siltstone: README's engine-agreement figures were measured on it.
MAT = load_material(PLACEHOLDER_MATERIAL)


def _backend_class(name):
    if name == "esys":
        from shapematters.backends.esys import EsysBackend as cls
    else:
        from shapematters.backends.yade import YadeBackend as cls
    ok, reason = cls.availability()
    if not ok:
        pytest.skip(reason)
    return cls


ENGINES = ["esys", "yade"]


def pair_specimen(r_mm=0.5):
    return Specimen.from_packing([[0, 0, r_mm], [0, 0, 3 * r_mm]], [r_mm, r_mm], name="pair")


def fcc_block(n=3, r_mm=0.5):
    """An FCC block of touching equal spheres (4 n^3 particles, every bond unstressed)."""
    a = 2 * math.sqrt(2) * r_mm
    base = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]) * a
    cells = np.array([[i, j, k] for i in range(n) for j in range(n) for k in range(n)]) * a
    centres = (cells[:, None, :] + base[None]).reshape(-1, 3)
    centres[:, 2] += r_mm - centres[:, 2].min()
    return Specimen.from_packing(centres, np.full(len(centres), r_mm), name=f"fcc{n}",
                                 gap_tolerance=0.01)


@pytest.fixture(scope="module")
def fcc():
    return fcc_block()


def _installed(names):
    from shapematters import backends

    status = backends.available()
    return [name for name in names if status[name][0]]


@pytest.fixture(scope="module")
def static_results(fcc):
    """One static run per installed engine (and Numba) on the FCC block (engine_comparison.run)."""
    from shapematters.pipelines import engine_comparison

    names = _installed(["numba", *ENGINES])
    results = engine_comparison.run([fcc], backends=names, modes=("static",),
                           backend_options={"numba": {"threads": 1, "material": MAT},
                                            "esys": {"timeout_s": 600, "material": MAT},
                                            "yade": {"timeout_s": 600, "material": MAT}},
                           scene_options={"static": {"platen_speed_m_s": 1.0,
                                                     "record_every": 50}},
                           show_progress=False)
    return {r.backend: r for r in results}


@pytest.fixture(scope="module")
def pair_results():
    """Two touching bonded spheres, every installed engine at Numba's time step.

    0.1 m/s with a 2 % ramp to 0.4 % strain (~1500 steps); the same dt for all
    engines, so that Numba and ESyS (the same law) may be compared to 1e-6.
    """
    from shapematters import backends

    pair = pair_specimen()
    options = dict(platen_speed_m_s=0.1, max_strain=0.004, record_every=20,
                   ramp_time_fraction=0.02, platen_friction=0.0)
    numba = backends.get("numba", threads=1, material=MAT).run_static(pair, **options)
    out = {"numba": numba, "specimen": pair}
    for name in _installed(ENGINES):
        out[name] = backends.get(name, timeout_s=300, material=MAT).run_static(
            pair, dt_s=numba.provenance["dt_s"], **options)
    return out


@pytest.mark.parametrize("name", ENGINES)
def test_unavailable_engine_message_names_apt_get(name, monkeypatch):
    cls = _backend_class(name)
    import shutil

    monkeypatch.setattr(shutil, "which", lambda exe: None)
    ok, reason = cls.availability()
    assert not ok and f"apt-get install -y {'esys-particle' if name == 'esys' else 'yade'}" \
        in reason


@pytest.mark.parametrize("name", ENGINES)
def test_two_particle_axial_stiffness_is_the_series_of_springs(name, pair_results):
    """Two touching bonded spheres between platens: K = 1 / (1/k_w + 1/K_r + 1/k_w).

    K_a = K h0 (force per unit strain).  With K_r = k_w = pi E r / 2 this is
    K_r h0 / 3.  Loading at 0.1 m/s with a short ramp, the inertial lag of the
    transient leaves a few 1e-5 relative (measured at the engines' own dt:
    ESyS 2.8e-5, YADE 6.7e-6), so the tolerance is 1e-4.
    """
    _backend_class(name)
    res = pair_results[name]
    s = pair_results["specimen"]
    r = 0.5e-3
    k_r = brittle_beam_constants(np.array([2 * r]), MAT).kr[0]
    k_w = wall_stiffness(MAT, r)
    expected_kN = 1.0 / (2.0 / k_w + 1.0 / k_r) * s.h0_mm * 1e-3 / 1e3
    assert res.stiffness_kN == pytest.approx(expected_kN, rel=1e-4)
    assert res.provenance["stop_reason"] == "max_strain"
    assert len(res.events) == 0  # compression never breaks a BrittleBeam bond


def test_two_particle_elastic_numba_esys_yade_same_time_step(pair_results):
    """Same law, same scene, same dt: Numba and ESyS agree to 1e-9 (issue 4).

    Measured: |K_numba / K_esys - 1| = 1.7e-11; YADE (its own law, matched
    stiffnesses) 8.7e-6.
    """
    if not {"esys", "yade"} <= set(pair_results):
        pytest.skip("needs both engines")
    numba, esys, yade = (pair_results[k] for k in ("numba", "esys", "yade"))
    assert esys.provenance["dt_s"] == numba.provenance["dt_s"] == yade.provenance["dt_s"]
    # README's 1.7e-11 held to 1e-9: the same law and dt leave rounding and ESyS's output
    # digits only (the earlier 1e-6 was 60 000 times the measured difference)
    assert esys.stiffness_kN == pytest.approx(numba.stiffness_kN, rel=1e-9)
    assert yade.stiffness_kN == pytest.approx(numba.stiffness_kN, rel=1e-4)
    assert esys.peak_force_kN == pytest.approx(numba.peak_force_kN, rel=1e-6)


@pytest.mark.parametrize("name", ENGINES)
def test_a_bond_broken_before_the_first_record_is_a_tensile_event(name):
    """A bond made across a gap of 10 % of r1 + r2 (break strain ~1e-3) fails at once.

    ESyS's rest length is r1 + r2, so the bond starts stretched far past its
    tensile strength and breaks in the first step, before the first record:
    the driver must still report one tensile event (it once crashed here, on
    every campaign packing with such gaps).
    """
    cls = _backend_class(name)
    gap = Specimen.from_packing([[0, 0, 0.5], [0, 0, 1.6]], [0.5, 0.5], bonds=[[0, 1]],
                                name="stretched_pair")
    res = cls(timeout_s=300).run_static(gap, platen_speed_m_s=1.0, max_strain=0.002,
                                        record_every=20, platen_friction=0.0)
    assert len(res.events) == 1
    assert res.events["mode"].iloc[0] == "tensile"
    assert res.events["bond"].iloc[0] == 0
    assert res.history["bonds_broken"].iloc[-1] == 1


@pytest.mark.parametrize("name", ENGINES)
def test_static_run_end_to_end(name, static_results, fcc):
    if name not in static_results:
        pytest.skip(f"{name} not installed")
    res = static_results[name]
    assert tuple(res.history.columns) == HISTORY_COLUMNS
    assert res.peak_force_kN > 0 and res.stiffness_kN > 0
    assert res.strength_MPa == pytest.approx(res.peak_force_kN / fcc.h0_mm**2 * 1e3)
    assert res.modulus_GPa == pytest.approx(res.stiffness_kN / fcc.h0_mm**2)
    assert res.provenance["stop_reason"] == "force_drop"
    broken = res.history["bonds_broken"].to_numpy()
    assert (np.diff(broken) >= 0).all() and broken[-1] == len(res.events)
    assert set(res.events["mode"]) <= {"tensile", "shear"}
    assert res.events["bond"].between(0, fcc.n_bonds - 1).all()
    # top ~ bottom up to the peak; at this test's fast 1 m/s (20x the default speed, to keep
    # the suite short) 0.106 was measured on ESyS, so the bound is 0.2
    assert res.quality["force_imbalance"] < 0.2
    for label in ("pre50", "pre90", "peak", "end"):
        assert res.snapshots[label].shape == (fcc.n_bonds,)
    # broken bonds are NaN in the end snapshot, intact ones finite
    end = res.snapshots["end"]
    assert np.isnan(end[res.events["bond"].to_numpy()]).all()
    assert np.isfinite(end).sum() == fcc.n_bonds - len(res.events)
    prov = res.provenance
    for key in ("backend", "version", "dt_s", "steps", "n_particles", "n_bonds",
                "wall_time_s", "scene_platen_speed_m_s", "material_bond_youngs_modulus_Pa",
                "seed", "differences"):
        assert key in prov
    assert prov["dt_s"] < prov["dt_critical_s"]


def test_esys_and_yade_on_the_same_packing(static_results):
    """Same packing, matched elastic bonds: stiffness close, YADE's peak higher.

    YADE's moments never break a bond (mapping.YADE_DIFFERENCES), so its peak
    force is higher than ESyS's; the stiffness gap on this FCC block is 9.4 %
    (measured; the lattice leans on bond shear and bending, where the two laws
    agree only to first order), bounded at 11 % here (was 15 %).
    """
    if not {"esys", "yade"} <= set(static_results):
        pytest.skip("needs both engines")
    esys, yade = static_results["esys"], static_results["yade"]
    assert yade.stiffness_kN == pytest.approx(esys.stiffness_kN, rel=0.11)
    assert yade.peak_force_kN > esys.peak_force_kN


def test_issue_targets_on_one_packing(static_results):
    """108-sphere FCC block, static: the issue's targets (check_targets), Numba vs ESyS
    within 1 % on K_a and F_f, Numba vs YADE within 10 % on K_a; YADE's peak is higher
    (its moments never break).

    Measured (1 m/s platens): ESyS K_a +0.13 %, F_f -0.32 %; YADE K_a +9.5 %, F_f +74 %.
    """
    from shapematters.pipelines import engine_comparison

    if not {"esys", "yade"} <= set(static_results):
        pytest.skip("needs both engines")
    results = list(static_results.values())
    table = engine_comparison.difference_table(results)
    assert engine_comparison.check_targets(table) == []
    rows = table.set_index("backend")
    # README's figures (+0.13 %, -0.32 %) held to 1 %: the same law and time step leave
    # only the engines' platen and damping bookkeeping (the issue's 3 % / 10 % are targets
    # for different engines, far looser than what this pair shows)
    assert abs(rows.loc["esys", "stiffness_rel_diff"]) <= 0.01
    assert abs(rows.loc["esys", "peak_force_rel_diff"]) <= 0.01
    assert abs(rows.loc["yade", "stiffness_rel_diff"]) <= 0.10
    assert rows.loc["yade", "peak_force_rel_diff"] > 0
    assert len({r.provenance["packing_sha256"] for r in results}) == 1


#: Numba's first bonds to break on the FCC block that ESyS must break too, with the same
#: mode, within one record: measured, the first 16 agree (the symmetric groups of the first
#: crack's onset); the 19th breaks 490 steps later in ESyS and from the 21st the modes
#: differ, the two runs diverging inside the first crack (71 bonds break by F_f).
SAME_FIRST_BREAKS = 16
RECORD_EVERY = 50  # static_results' record interval: ESyS sees a break at the next record


def test_esys_and_numba_break_the_same_bonds_in_the_same_order(static_results):
    """Same law, packing, scene and time step: the first bonds to break are the same bonds,
    broken in the same mode, in the same order up to ties within one record (README: "the
    same bonds breaking in the same order"; nothing compared which bonds break before).

    ESyS-Particle reports a break at the record after it (every RECORD_EVERY steps), so each
    of its times lies within one record interval after Numba's; measured 5-36 steps.
    """
    if "esys" not in static_results:
        pytest.skip("esys not installed")
    numba, esys = static_results["numba"], static_results["esys"]
    n = SAME_FIRST_BREAKS
    ours, theirs = numba.events.iloc[:n], esys.events.iloc[:n]
    assert set(theirs["bond"]) == set(ours["bond"])
    by_bond = esys.events.set_index("bond")
    assert by_bond.loc[ours["bond"], "mode"].tolist() == ours["mode"].tolist()
    lag = by_bond.loc[ours["bond"], "time_s"].to_numpy() - ours["time_s"].to_numpy()
    record = RECORD_EVERY * numba.provenance["dt_s"]
    assert (lag >= 0).all() and (lag <= record * (1 + 1e-9)).all()


@pytest.mark.parametrize("name", ENGINES)
def test_dynamic_run_starts_with_the_ball_energy(name):
    cls = _backend_class(name)
    # 20 us: the ball (3.13 m/s) closes in by 63 um on the 32-sphere block, bonds loaded
    res = cls(timeout_s=600).run_dynamic(fcc_block(2), record_every=20, max_duration_s=2e-5)
    from shapematters.backends.scenes import DynamicScene

    scene = DynamicScene()
    radius = scene.ball_diameter_m / 2
    mass = 7850.0 * 4 / 3 * math.pi * radius**3
    assert res.history["kinetic_energy_J"].iloc[0] == pytest.approx(
        0.5 * mass * scene.impact_velocity_m_s**2, rel=1e-9)
    assert res.peak_force_kN > 0
    assert (res.history["displacement_mm"].diff().iloc[1:] > 0).all()  # the ball closes in
    assert res.provenance["stop_reason"] in ("duration", "ball_rebounded")


def _listen_on_first_free_port(start):
    """A socket listening on the first port from ``start`` up that binds, as a live YADE holds.

    With SO_REUSEADDR, as YADE's XML-RPC server: the most permissive listener.
    """
    import socket

    for port in range(start, start + 1000):
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind(("", port))
        except OSError:
            sock.close()
            continue
        sock.listen()
        return sock
    pytest.fail(f"no free port in {start}-{start + 999}")


#: A short YADE run on the bonded pair (frictionless: YADE's platens have no friction).
PAIR_OPTIONS = {"platen_speed_m_s": 1.0, "max_strain": 0.004, "record_every": 20,
                "platen_friction": 0.0}


def test_a_yade_session_never_takes_a_port_that_another_session_holds():
    """Two YADE runs collide only if one listened on a port the other holds: it cannot.

    YADE opens its two servers by trying ports upwards from 9000 and 21000 until a
    ``bind`` succeeds (``yade.remote.GenericTCPServer``, ``runServers``), and Linux
    refuses a bind to a port another socket listens on (the XML-RPC server's
    SO_REUSEADDR does not override a listener).  Here the first free port of each range
    is held by a listening socket, as by a live session, during a YADE run: the run
    takes other ports.  A run reporting a held port would show that two live sessions
    can share one.
    """
    cls = _backend_class("yade")
    held = [_listen_on_first_free_port(9000), _listen_on_first_free_port(21000)]
    try:
        result = cls(timeout_s=300).run_static(pair_specimen(), **PAIR_OPTIONS)
    finally:
        held_ports = [sock.getsockname()[1] for sock in held]
        for sock in held:
            sock.close()
    ports = result.provenance["ports"]
    assert ports["python_console"] >= 9000 and ports["python_console"] != held_ports[0]
    assert ports["xmlrpc_info"] >= 21000 and ports["xmlrpc_info"] != held_ports[1]


def test_parallel_yade_runs_get_their_own_directories_and_agree(tmp_path):
    """Two YADE runs at once, in one parent directory: their own directories, the same result.

    The ports they report are not compared: two sessions that do not overlap in time
    (the first can finish its short run before the second opens its servers, as seen
    once under load) rightly both take 9000; that live sessions never share a port is
    :func:`test_a_yade_session_never_takes_a_port_that_another_session_holds`.
    """
    from shapematters.backends.bpm.simulation import stable_time_step

    cls = _backend_class("yade")
    s = pair_specimen()
    results = [None, None]
    # compile the time-step bound first, so that both threads launch YADE together
    stable_time_step(s, cls().material, "static", StaticScene(**PAIR_OPTIONS))
    start = threading.Barrier(2)

    def run(i):
        engine = cls(timeout_s=300, workdir=tmp_path, keep_workdir=True)
        start.wait()
        try:
            results[i] = engine.run_static(s, **PAIR_OPTIONS)
        except Exception as err:  # re-raised in the test's thread below
            results[i] = err

    threads = [threading.Thread(target=run, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        if isinstance(r, Exception):
            raise r
    dirs = [Path(r.provenance["workdir"]) for r in results]
    assert dirs[0] != dirs[1] and all(d.parent == tmp_path for d in dirs)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(d.name for d in dirs)
    assert all(p.get("python_console") and p.get("xmlrpc_info")
               for p in (r.provenance["ports"] for r in results))
    assert results[0].stiffness_kN == pytest.approx(results[1].stiffness_kN, rel=1e-12)


def test_esys_throughput_is_measured_separately_from_start_up(fcc):
    cls = _backend_class("esys")
    out = cls(timeout_s=300).measure_throughput(fcc, n_steps=200)
    assert out["particle_steps_per_s"] == pytest.approx(
        fcc.n_particles * 200 / out["stepping_s"])
    assert out["startup_s"] > 0 and out["file_exchange_s"] >= 0


@pytest.mark.parametrize("name", ENGINES)
def test_a_kept_work_directory_reads_back_into_the_same_result(name, tmp_path):
    """The three phases apart: write_inputs -> execute -> read_results, and read_results on
    a work directory kept from a run gives that run's numbers again."""
    cls = _backend_class(name)
    engine = cls(timeout_s=300, workdir=tmp_path, keep_workdir=True)
    s = pair_specimen()
    options = {"platen_speed_m_s": 1.0, "max_strain": 0.002, "record_every": 20,
               "platen_friction": 0.0}
    result = engine.run_static(s, **options)
    workdir = Path(result.provenance["workdir"])
    assert workdir.is_dir() and workdir.parent == tmp_path
    scene = engine.effective_scene(StaticScene(**options))
    again = engine.read_results(workdir, s, "static", scene, engine.material)
    pdt.assert_frame_equal(again.history, result.history, check_exact=True)
    assert again.outputs() == result.outputs()


def _break_records(result):
    """Record of each broken bond, {bond: record}: the first record at or after its break.

    Records, not times: ESyS's driver sees a break at the record after it (its bond
    savers run every record), the Numba engine at the step itself.
    """
    every = result.provenance["scene_record_every"]
    record = np.ceil(result.events["time_s"].to_numpy() / (every * result.provenance["dt_s"])
                     - 1e-6).astype(int)
    return dict(zip(result.events["bond"].astype(int).tolist(), record.tolist(), strict=True))


@pytest.mark.slow
def test_numba_and_esys_agree_on_an_impact(gengeo_disk):
    """The SILC impact on a GenGeo disk, 0.11 ms, same dt: the rod force to 1e-4, same breaks.

    The 50.8 mm ball from 0.5 m on GenGeo's 386-particle disk (``conftest.GENGEO_DISK``),
    the impedance rod, no damping, the placeholder siltstone (contact mu 0.6 sliding and
    static).  First measured with the contact law that projected the stored shear force:
    the rod-force histories within 2.7e-5 of their peak, the first 18 bonds breaking at
    the same records, to 0.118 ms; the engines part after, as the disk is crushed to
    fragments whose paths differ by rounding (over 1 ms the peak rod forces were 0.793
    and 0.850 kN after 20 identical breaks).  On the unprojected law (ESyS's) the rod
    force and its peak held 1e-4, the first 12 breaks came at the same records and the
    13th (bond 647) one record later in ESyS (benchmarks/results/esys_plain.md).  Bounds:
    1e-4 of the peak; Numba's first 15 breaks are ESyS's, each within one record.
    """
    from shapematters import backends
    from shapematters.backends.packing_io import read_packing

    _backend_class("esys")
    specimen = read_packing(gengeo_disk, units="mm")
    options = dict(record_every=20, max_duration_s=1.1e-4)
    numba = backends.get("numba", threads=1, material=MAT).run_dynamic(specimen, **options)
    esys = backends.get("esys", timeout_s=1800, material=MAT).run_dynamic(
        specimen, dt_s=numba.provenance["dt_s"], **options)
    ours, theirs = numba.history, esys.history
    assert len(ours) == len(theirs)
    peak = ours["force_kN"].max()
    assert peak > 0.1  # the rod is loaded (0.119 kN measured)
    assert np.max(np.abs(theirs["force_kN"] - ours["force_kN"])) < 1e-4 * peak
    assert esys.peak_force_kN == pytest.approx(numba.peak_force_kN, rel=1e-4)
    assert len(numba.events) >= 15
    # Numba's first 15 breaks are ESyS's, each within one record (measured on this code: the
    # first 12 at the same records, the 13th, bond 647, one record later in ESyS)
    ours, theirs = _break_records(numba), _break_records(esys)
    first = sorted(ours, key=lambda bond: (ours[bond], bond))[:15]
    assert all(bond in theirs and abs(theirs[bond] - ours[bond]) <= 1 for bond in first)
