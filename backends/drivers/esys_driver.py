"""ESyS-Particle driver of shapematters (fixed script shipped with the package).

Run by the adapter as::

    mpirun --allow-run-as-root --oversubscribe -np 2 esysparticle esys_driver.py WORKDIR

(one master + one worker process).  Every input is read from data files in
WORKDIR written by :mod:`shapematters.backends.esys`: ``input.json``
(parameters) and ``.npy`` arrays (centres, radii, masses, bonds, bond
constants).  Nothing in here is generated from user input.  Outputs, written
atomically into WORKDIR: ``history.npz``, ``events.npz``, ``snapshots.npz``,
and last ``summary.json`` (status, steps, dt, timings, stop reason).

Units: SI throughout (m, kg, s, N, Pa).

Per-bond state comes from ESyS's own field savers written every
``record_every`` steps: ``e_pot_normal`` with particle positions
(RAW_WITH_POS_ID) and ``e_pot_shear``, ``e_pot_bend``, ``e_pot_twist``
(RAW_WITH_ID).  Their row count gives the intact bonds; from the energies and
the known bond stiffnesses, |F_n| = sqrt(2 K_r E_n) etc.  Histories of kinetic
and stored energy are ESyS SUM savers.
"""

import glob
import os
import sys

sys.path.insert(0, os.getcwd())  # _common.py sits next to this script in WORKDIR

import numpy as np  # noqa: E402
from _common import (Clock, SnapshotKeeper, atomic_savez, bond_strain,  # noqa: E402
                     StaticStopRule, load_inputs, platen_speed, progress, run_main,
                     write_summary)
from esys.lsm import (BrittleBeamPrms, FrictionPrms, InteractionScalarFieldSaverPrms,  # noqa: E402
                      LocalDampingPrms, LsmMpi, NRotElasticSphereBodyPrms,
                      NRotElasticWallPrms, ParticleScalarFieldSaverPrms, RotLocalDampingPrms,
                      RotSphere)
from esys.lsm.geometry import TaggedIdConnection  # noqa: E402
from esys.lsm.util import BoundingBox, Vec3  # noqa: E402

BOND_TAG = 1
#: getWallForce / getSphereBodyForce return the force the body exerts on the particles
#: (measured on 2.3.5: a ball or wall resting on a particle reports -z), i.e. minus the
#: force on the body; this factor turns the report into the force on the body.
BODY_FORCE_SIGN = -1.0
FIELDS_DIR = "fields"


def build_model(params, arrays):
    """Particles, bonds, contacts and damping common to every scene."""
    centres = arrays["centres"]
    radii = arrays["radii"]
    masses = arrays["masses"]
    bonds = arrays["bonds"]
    sim = LsmMpi(numWorkerProcesses=1, mpiDimList=[1, 1, 1])
    r_max = float(radii.max())
    r_min = float(radii.min())
    verlet = 0.2 * r_min
    sim.initNeighbourSearch(particleType="RotSphere", gridSpacing=2.0 * r_max + 2.0 * verlet,
                            verletDist=verlet)
    sim.setTimeStepSize(float(params["dt_s"]))
    lo = centres.min(axis=0) - radii.max()
    hi = centres.max(axis=0) + radii.max()
    margin = np.maximum(0.5 * (hi - lo), 10.0 * r_max)
    lo = lo - margin
    hi = hi + margin
    sim.setSpatialDomain(BoundingBox(Vec3(*map(float, lo)), Vec3(*map(float, hi))))
    for index in range(len(radii)):
        sim.createParticle(RotSphere(id=index, posn=Vec3(*map(float, centres[index])),
                                     radius=float(radii[index]), mass=float(masses[index])))
    if len(bonds) == 0:  # createConnections([]) never returns in ESyS 2.3.5
        raise ValueError("no bonds to create")
    sim.createConnections([TaggedIdConnection(int(i), int(j), BOND_TAG) for i, j in bonds])
    bond = params["esys"]["bond"]
    sim.createInteractionGroup(BrittleBeamPrms(
        name="bonds", youngsModulus=bond["youngsModulus"], poissonsRatio=bond["poissonsRatio"],
        cohesion=bond["cohesion"], tanAngle=bond["tanAngle"], tag=BOND_TAG,
        meanR_scaling=bond["meanR_scaling"], truncated=bond["truncated"],
        beta1=bond["beta1"], beta2=bond["beta2"]))
    friction = params["esys"]["friction"]
    sim.createInteractionGroup(FrictionPrms(
        name="friction", youngsModulus=friction["youngsModulus"],
        poissonsRatio=friction["poissonsRatio"], dynamicMu=friction["dynamicMu"],
        staticMu=friction["staticMu"], rigid=friction["rigid"],
        meanR_scaling=friction["meanR_scaling"]))
    sim.createExclusion(interactionName1="bonds", interactionName2="friction")
    return sim


def add_damping(sim, coefficient):
    if coefficient > 0:
        sim.createInteractionGroup(LocalDampingPrms(name="damping", viscosity=coefficient))
        sim.createInteractionGroup(RotLocalDampingPrms(name="rot_damping", viscosity=coefficient))


def add_savers(sim, params, workdir):
    """Per-bond RAW savers every record step, SUM savers for the energy histories."""
    folder = os.path.join(workdir, FIELDS_DIR)
    os.makedirs(folder, exist_ok=True)
    every = int(params["record_every"])
    last = int(params["max_steps"]) + every
    if params["record_bonds"]:
        sim.createFieldSaver(InteractionScalarFieldSaverPrms(
            interactionName="bonds", fieldName="e_pot_normal",
            fileName=os.path.join(folder, "normal"), fileFormat="RAW_WITH_POS_ID",
            beginTimeStep=0, endTimeStep=last, timeStepIncr=every))
        for field, stem in (("e_pot_shear", "shear"), ("e_pot_bend", "bend"),
                            ("e_pot_twist", "twist")):
            sim.createFieldSaver(InteractionScalarFieldSaverPrms(
                interactionName="bonds", fieldName=field, fileName=os.path.join(folder, stem),
                fileFormat="RAW_WITH_ID", beginTimeStep=0, endTimeStep=last,
                timeStepIncr=every))
    for group, stem in (("bonds", "epot_bonds.dat"), ("friction", "epot_friction.dat")):
        sim.createFieldSaver(InteractionScalarFieldSaverPrms(
            interactionName=group, fieldName="potential_energy",
            fileName=os.path.join(folder, stem), fileFormat="SUM", beginTimeStep=0,
            endTimeStep=last, timeStepIncr=every))
    sim.createFieldSaver(ParticleScalarFieldSaverPrms(
        fieldName="e_kin", fileName=os.path.join(folder, "ekin.dat"), fileFormat="SUM",
        beginTimeStep=0, endTimeStep=last, timeStepIncr=every))


class BondTracker:
    """Intact bonds, break events and strain snapshots from ESyS's per-bond savers."""

    def __init__(self, params, arrays, workdir):
        self.folder = os.path.join(workdir, FIELDS_DIR)
        self.enabled = bool(params["record_bonds"])
        self.bonds = arrays["bonds"]
        self.radii = arrays["radii"]
        self.constants = arrays["bond_constants"]  # kr ks kb kt fn_max fs_max mb_max mt_max
        self.n_bonds = len(self.bonds)
        self.key_base = int(len(self.radii))
        self.keys = self.bonds[:, 0] * self.key_base + self.bonds[:, 1]
        if np.any(np.diff(self.keys) <= 0):
            raise ValueError("bond list must be sorted with i < j (Specimen guarantees it)")
        self.intact = np.ones(self.n_bonds, dtype=bool)
        self.positions = arrays["centres"].copy()
        self.previous = None  # raw texts of the last record
        self.events = {"time_s": [], "x_m": [], "y_m": [], "z_m": [], "bond": [], "tensile": []}
        self.broken = 0

    def _read(self, record):
        texts = {}
        for stem in ("normal", "shear", "bend", "twist"):
            path = os.path.join(self.folder, "%s.%d.dat" % (stem, record))
            with open(path, encoding="ascii") as fh:
                texts[stem] = fh.read()
            os.remove(path)
        return texts

    def _parse(self, texts):
        """Rows (bond indices), energies (n, 4) and positions (n, 2, 3) of one record."""
        normal = np.loadtxt(texts["normal"].splitlines(), ndmin=2)
        if normal.size == 0:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 4)), np.zeros((0, 2, 3))
        rows = self._bond_rows(normal[:, 0], normal[:, 1])
        # ESyS may list a pair as (j, i): put particle positions in bond order
        swapped = normal[:, 0].astype(np.int64) != self.bonds[rows, 0]
        p1 = np.where(swapped[:, None], normal[:, 5:8], normal[:, 2:5])
        p2 = np.where(swapped[:, None], normal[:, 2:5], normal[:, 5:8])
        energies = np.zeros((len(rows), 4))
        energies[:, 0] = normal[:, 11]
        where = np.full(self.n_bonds, -1, dtype=np.int64)
        where[rows] = np.arange(len(rows))
        for column, stem in ((1, "shear"), (2, "bend"), (3, "twist")):
            data = np.loadtxt(texts[stem].splitlines(), ndmin=2)
            if data.size:
                energies[where[self._bond_rows(data[:, 0], data[:, 1])], column] = data[:, -1]
        return rows, energies, np.stack([p1, p2], axis=1)

    def _bond_rows(self, first, second):
        """Bond indices of particle pairs (either order); the bond list is sorted, i < j."""
        first = first.astype(np.int64)
        second = second.astype(np.int64)
        lo = np.minimum(first, second)
        hi = np.maximum(first, second)
        keys = lo * self.key_base + hi
        rows = np.searchsorted(self.keys, keys)
        if np.any(rows >= self.n_bonds) or np.any(self.keys[np.minimum(rows, self.n_bonds - 1)]
                                                  != keys):
            raise RuntimeError("ESyS reported a bond that is not in the bond list")
        return rows

    def _update_positions(self, rows, positions):
        bonds = self.bonds[rows]
        self.positions[bonds[:, 0]] = positions[:, 0]
        self.positions[bonds[:, 1]] = positions[:, 1]

    def record(self, record, time_s, want_snapshot):
        """Process the savers of one record; return the strain array if asked (else None)."""
        if not self.enabled:
            return None
        if record == 0:  # before the first step ESyS has written nothing yet
            return self.final_strains() if want_snapshot else None
        texts = self._read(record)
        count = texts["normal"].count("\n")
        if count != self.n_bonds - self.broken or want_snapshot or self.previous is None:
            rows, energies, positions = self._parse(texts)
            now = np.zeros(self.n_bonds, dtype=bool)
            now[rows] = True
            newly = np.nonzero(self.intact & ~now)[0]
            if len(newly):
                self._events(newly, time_s)
            self.intact = now
            self.broken = int(self.n_bonds - now.sum())
            self._update_positions(rows, positions)
        self.previous = texts
        if want_snapshot:
            return bond_strain(self.positions, self.radii, self.bonds, self.intact)
        return None

    def _events(self, newly, time_s):
        """Classify the bonds that broke since the last record from their last state."""
        if self.previous is None:  # broke within the first record interval: no state yet
            state = {}
        else:
            rows, energies, positions = self._parse(self.previous)
            state = {int(r): n for n, r in enumerate(rows)}
        for k in newly:
            k = int(k)
            i, j = self.bonds[k]
            if k in state:
                n = state[k]
                p1, p2 = positions[n]
                kr, ks, kb, kt, fn_max, fs_max, mb_max, mt_max = self.constants[k]
                dist = float(np.linalg.norm(p2 - p1))
                sign = 1.0 if dist > self.radii[i] + self.radii[j] else -1.0
                e_n, e_s, e_b, e_t = np.maximum(energies[n], 0.0)
                sigma = sign * np.sqrt(2 * kr * e_n) / fn_max + np.sqrt(2 * kb * e_b) / mb_max
                tau = np.sqrt(2 * ks * e_s) / fs_max + np.sqrt(2 * kt * e_t) / mt_max
                tensile = bool(sigma >= tau)
                mid = 0.5 * (p1 + p2)
            else:  # broke before its first record: a bond stretched from the start (a gap
                # wider than the break strain under rest length r_i + r_j) fails in tension
                tensile = True
                mid = 0.5 * (self.positions[i] + self.positions[j])
            self.events["time_s"].append(time_s)
            for axis, value in zip(("x_m", "y_m", "z_m"), mid):
                self.events[axis].append(float(value))
            self.events["bond"].append(k)
            self.events["tensile"].append(tensile)

    def final_strains(self):
        return bond_strain(self.positions, self.radii, self.bonds, self.intact)


def read_sum(folder, name, n_records):
    path = os.path.join(folder, name)
    try:
        values = np.loadtxt(path, ndmin=1)
    except (OSError, ValueError):
        return np.full(n_records, np.nan)
    out = np.full(n_records, np.nan)
    out[: min(n_records, len(values))] = values[:n_records]
    return out


def run_static(sim, params, arrays, workdir, clock):
    scene = params["static"]
    z_bottom, z_top = params["extent_z_m"]
    k_wall = params["esys"]["wall_normal_k"]
    sim.createWall(name="bottom", posn=Vec3(0.0, 0.0, z_bottom), normal=Vec3(0.0, 0.0, 1.0))
    sim.createWall(name="top", posn=Vec3(0.0, 0.0, z_top), normal=Vec3(0.0, 0.0, -1.0))
    sim.createInteractionGroup(NRotElasticWallPrms(name="bottom_contact", wallName="bottom",
                                                   normalK=k_wall))
    sim.createInteractionGroup(NRotElasticWallPrms(name="top_contact", wallName="top",
                                                   normalK=k_wall))
    add_damping(sim, scene["local_damping"])
    add_savers(sim, params, workdir)
    dt = float(params["dt_s"])
    every = int(params["record_every"])
    max_steps = int(params["max_steps"])
    h0 = float(params["h0_m"])
    sim.setNumTimeSteps(max_steps + every)
    tracker = BondTracker(params, arrays, workdir)
    keeper = SnapshotKeeper(params["snapshot_labels"])
    rec = {"time_s": [], "displacement_m": [], "force_top_N": [], "force_bottom_N": [],
           "bonds_broken": []}
    clock.mark("setup")

    def record(k, step):
        f_top = BODY_FORCE_SIGN * sim.getWallForce("top")[2]  # pushed up: compressive
        f_bottom = -BODY_FORCE_SIGN * sim.getWallForce("bottom")[2]  # pushed down
        z_t = sim.getWallPosition("top")[2]
        z_b = sim.getWallPosition("bottom")[2]
        disp = (z_top - z_t) + (z_b - z_bottom)
        force = 0.5 * (f_top + f_bottom)
        strains = tracker.record(k, step * dt, keeper.wants(force))
        if strains is not None:
            keeper.offer(force, k, strains)
        rec["time_s"].append(step * dt)
        rec["displacement_m"].append(disp)
        rec["force_top_N"].append(f_top)
        rec["force_bottom_N"].append(f_bottom)
        rec["bonds_broken"].append(tracker.broken)
        return force, disp

    step = 0
    k = 0
    stop_reason = "max_steps"
    stop_rule = StaticStopRule(scene)
    record(k, step)
    while step < max_steps:
        v = platen_speed((step + 0.5) * dt, scene)
        sim.moveWallBy("top", Vec3(0.0, 0.0, -v * dt))
        sim.runTimeStep()
        step += 1
        if step % every == 0:
            k += 1
            force, disp = record(k, step)
            progress(step, step * dt, force, tracker.broken, 50, k)
            reason = stop_rule(force, tracker.broken, disp / h0)
            if reason:
                stop_reason = reason
                break
    clock.mark("stepping")
    return finish(sim, params, workdir, clock, rec, tracker, keeper, step, stop_reason,
                  extra_kinetic=None)


def run_dynamic(sim, params, arrays, workdir, clock):
    scene = params["dynamic"]
    z_bottom, _z_top = params["extent_z_m"]
    k_wall = params["esys"]["wall_normal_k"]
    k_ball = params["esys"]["ball_normal_k"]
    ball_centre = scene["ball_centre_m"]
    ball_radius = float(scene["ball_radius_m"])
    ball_mass = float(scene["ball_mass_kg"])
    sim.createWall(name="rod", posn=Vec3(0.0, 0.0, z_bottom), normal=Vec3(0.0, 0.0, 1.0))
    sim.createInteractionGroup(NRotElasticWallPrms(name="rod_contact", wallName="rod",
                                                   normalK=k_wall))
    sim.createSphereBody(name="ball", posn=Vec3(*map(float, ball_centre)), radius=ball_radius)
    sim.createInteractionGroup(NRotElasticSphereBodyPrms(name="ball_contact", sphereName="ball",
                                                         normalK=k_ball))
    add_savers(sim, params, workdir)
    dt = float(params["dt_s"])
    every = int(params["record_every"])
    max_steps = int(params["max_steps"])
    duration = scene["duration_s"]
    t_end = float(duration) if duration is not None else float(scene["max_duration_s"])
    impedance = scene["rod_impedance_N_s_m"] if scene["rod_model"] == "impedance" else None
    sim.setNumTimeSteps(max_steps + every)
    tracker = BondTracker(params, arrays, workdir)
    keeper = SnapshotKeeper(params["snapshot_labels"])
    rec = {"time_s": [], "displacement_m": [], "force_top_N": [], "force_bottom_N": [],
           "bonds_broken": []}
    ball_ke = []
    state = {"v_ball": -float(scene["v0_m_s"]), "u_ball": 0.0, "u_rod": 0.0,
             "f_ball": 0.0, "f_rod": 0.0, "touched": False, "clear_steps": 0}
    clock.mark("setup")

    def record(k, step):
        force = state["f_rod"]
        strains = tracker.record(k, step * dt, keeper.wants(force))
        if strains is not None:
            keeper.offer(force, k, strains)
        rec["time_s"].append(step * dt)
        rec["displacement_m"].append(state["u_ball"] - state["u_rod"])
        rec["force_top_N"].append(state["f_ball"])
        rec["force_bottom_N"].append(force)
        rec["bonds_broken"].append(tracker.broken)
        ball_ke.append(0.5 * ball_mass * state["v_ball"] ** 2)

    step = 0
    k = 0
    stop_reason = "max_steps"
    record(k, step)
    while step < max_steps:
        # leapfrog for the rigid ball: the force of step n gives v(n + 1/2)
        dz_ball = state["v_ball"] * dt
        sim.moveSphereBodyBy("ball", Vec3(0.0, 0.0, dz_ball))
        state["u_ball"] -= dz_ball
        if impedance is not None:
            v_rod = -state["f_rod"] / impedance  # the rod end moves down at F / Z
            sim.moveWallBy("rod", Vec3(0.0, 0.0, v_rod * dt))
            state["u_rod"] -= v_rod * dt
        sim.runTimeStep()
        step += 1
        state["f_ball"] = BODY_FORCE_SIGN * sim.getSphereBodyForce("ball")[2]  # up: > 0
        state["f_rod"] = -BODY_FORCE_SIGN * sim.getWallForce("rod")[2]  # pushed down: > 0
        state["v_ball"] += state["f_ball"] / ball_mass * dt
        if state["f_ball"] > 0:
            state["touched"] = True
            state["clear_steps"] = 0
        elif state["touched"] and state["v_ball"] > 0:
            state["clear_steps"] += 1
        if step % every == 0:
            k += 1
            record(k, step)
            progress(step, step * dt, state["f_rod"], tracker.broken, 50, k)
            if duration is None and state["clear_steps"] >= every:
                stop_reason = "ball_rebounded"
                break
            if step * dt >= t_end:
                stop_reason = "duration"
                break
    clock.mark("stepping")
    return finish(sim, params, workdir, clock, rec, tracker, keeper, step, stop_reason,
                  extra_kinetic=np.asarray(ball_ke))


def finish(sim, params, workdir, clock, rec, tracker, keeper, steps, stop_reason,
           extra_kinetic):
    sim.exit()
    folder = os.path.join(workdir, FIELDS_DIR)
    n = len(rec["time_s"])
    kinetic = read_sum(folder, "ekin.dat", n)
    if extra_kinetic is not None:
        kinetic = kinetic + extra_kinetic
    stored = read_sum(folder, "epot_bonds.dat", n) + np.nan_to_num(
        read_sum(folder, "epot_friction.dat", n))
    history = {name: np.asarray(values, dtype=float) for name, values in rec.items()}
    history["bonds_broken"] = np.asarray(rec["bonds_broken"], dtype=np.int64)
    history["kinetic_energy_J"] = kinetic
    history["stored_energy_J"] = stored
    atomic_savez(os.path.join(workdir, "history.npz"), **history)
    events = {name: np.asarray(values, dtype=np.int64 if name == "bond" else
                               (bool if name == "tensile" else float))
              for name, values in tracker.events.items()}
    atomic_savez(os.path.join(workdir, "events.npz"), **events)
    forces = np.asarray(rec["force_bottom_N"]) if params["mode"] == "dynamic" else 0.5 * (
        np.asarray(rec["force_top_N"]) + np.asarray(rec["force_bottom_N"]))
    peak = float(np.nanmax(forces)) if len(forces) else 0.0
    snapshots = keeper.result(tracker.final_strains(), peak) if tracker.enabled else {}
    atomic_savez(os.path.join(workdir, "snapshots.npz"), **snapshots)
    for leftover in glob.glob(os.path.join(folder, "*.dat")):
        if not leftover.endswith(("ekin.dat", "epot_bonds.dat", "epot_friction.dat")):
            os.remove(leftover)
    clock.mark("output")
    write_summary(workdir, "ok", steps=int(steps), dt_s=float(params["dt_s"]),
                  records=n, stop_reason=stop_reason, timings=clock.as_dict(),
                  engine="ESyS-Particle", engine_version=ESYS_VERSION[0])


ESYS_VERSION = ["unknown"]


def run_throughput(sim, params, arrays, workdir, clock):
    """Stepping cost only: the static scene without savers, n_steps steps, timed."""
    import time

    z_bottom, z_top = params["extent_z_m"]
    k_wall = params["esys"]["wall_normal_k"]
    sim.createWall(name="bottom", posn=Vec3(0.0, 0.0, z_bottom), normal=Vec3(0.0, 0.0, 1.0))
    sim.createWall(name="top", posn=Vec3(0.0, 0.0, z_top), normal=Vec3(0.0, 0.0, -1.0))
    sim.createInteractionGroup(NRotElasticWallPrms(name="bottom_contact", wallName="bottom",
                                                   normalK=k_wall))
    sim.createInteractionGroup(NRotElasticWallPrms(name="top_contact", wallName="top",
                                                   normalK=k_wall))
    add_damping(sim, params["static"]["local_damping"])
    n_steps = int(params["n_steps"])
    dt = float(params["dt_s"])
    v = float(params["static"]["platen_speed_m_s"])
    sim.setNumTimeSteps(2 * n_steps + 10)
    clock.mark("setup")
    sim.runTimeStep()  # first step builds the neighbour lists
    start = time.perf_counter()
    for _ in range(n_steps):
        sim.moveWallBy("top", Vec3(0.0, 0.0, -v * dt))
        sim.runTimeStep()
    stepping = time.perf_counter() - start
    clock.mark("stepping")
    sim.exit()
    write_summary(workdir, "ok", steps=n_steps, dt_s=dt, stepping_s=stepping,
                  timings=clock.as_dict(), engine="ESyS-Particle",
                  engine_version=ESYS_VERSION[0])


def main(workdir):
    clock = Clock()
    params, arrays = load_inputs(workdir)
    sim = build_model(params, arrays)
    try:
        ESYS_VERSION[0] = str(sim.getLsmVersion())
    except Exception:  # noqa: BLE001 - the version is informative only
        pass
    mode = params["mode"]
    if mode == "static":
        run_static(sim, params, arrays, workdir, clock)
    elif mode == "dynamic":
        run_dynamic(sim, params, arrays, workdir, clock)
    elif mode == "throughput":
        run_throughput(sim, params, arrays, workdir, clock)
    else:
        raise ValueError("unknown mode %r" % mode)


run_main(main)
