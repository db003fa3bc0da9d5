"""YADE driver of shapematters (fixed script shipped with the package).

Run by the adapter as::

    yade -n -x -j 1 yade_driver.py WORKDIR

Every input is read from data files in WORKDIR written by
:mod:`shapematters.backends.yade`: ``input.json`` (parameters) and ``.npy``
arrays (centres, radii, masses, bonds, per-bond CohFrictPhys attributes).
Nothing here is generated from user input.  Outputs, written atomically:
``history.npz``, ``events.npz``, ``snapshots.npz`` and last ``summary.json``.

Model (see :mod:`shapematters.backends.mapping`): CohFrictMat spheres,
``Law2_ScGeom6D_CohFrictPhys_CohesionMoment`` with total-rotation moments;
each bond of the list is created by hand and its stiffnesses and adhesions
overwritten with the ESyS values of that bond; platens, rod: FrictMat walls
(frictionless); SILC ball: a dynamic FrictMat sphere whose contact stiffness
is reset to the platen law on every contact.  Units: SI.

Break modes are YADE's own: a bond whose interaction was erased broke in
tension (-Fn > normalAdhesion); one still present with ``cohesionBroken``
broke in shear.
"""

import os
import sys

sys.path.insert(0, os.getcwd())  # _common.py sits next to this script in WORKDIR

import numpy as np  # noqa: E402
from _common import (Clock, SnapshotKeeper, atomic_savez, bond_strain,  # noqa: E402
                     StaticStopRule, load_inputs, platen_speed, progress, run_main,
                     write_summary)
from yade import O, utils  # noqa: E402
from yade.wrapper import (Bo1_Sphere_Aabb, Bo1_Wall_Aabb, CohFrictMat, CohFrictPhys,  # noqa: E402
                          ForceResetter, FrictMat, Ig2_Sphere_Sphere_ScGeom6D,
                          Ig2_Wall_Sphere_ScGeom, InsertionSortCollider, InteractionLoop,
                          Ip2_CohFrictMat_CohFrictMat_CohFrictPhys,
                          Ip2_FrictMat_FrictMat_FrictPhys,
                          Law2_ScGeom6D_CohFrictPhys_CohesionMoment,
                          Law2_ScGeom_FrictPhys_CundallStrack, NewtonIntegrator, PyRunner)

BOND_ATTRIBUTES = ("kn", "ks", "kr", "ktw", "normalAdhesion", "shearAdhesion",
                   "tangensOfFrictionAngle")
CONTROL = {}  # state shared with the per-step PyRunner (see step_control)


def build_model(params, arrays):
    """Spheres, hand-made bonds with per-bond physics, engines (walls added by the scenes)."""
    centres = arrays["centres"]
    radii = arrays["radii"]
    bonds = arrays["bonds"]
    yp = params["yade"]
    mat = yp["material"]
    O.reset()
    O.dt = float(params["dt_s"])
    particle_mat = O.materials.append(CohFrictMat(
        young=mat["young"], poisson=mat["poisson"],
        density=mat["density"] * params["density_scaling"], frictionAngle=mat["frictionAngle"],
        alphaKr=mat["alphaKr"], alphaKtw=mat["alphaKtw"], normalCohesion=mat["normalCohesion"],
        shearCohesion=mat["shearCohesion"], momentRotationLaw=mat["momentRotationLaw"],
        isCohesive=mat["isCohesive"], fragile=mat["fragile"], label="rock"))
    wall_mat = O.materials.append(FrictMat(young=yp["wall_young"], poisson=0.0,
                                           density=7850.0, frictionAngle=0.0, label="steel"))
    ids = []
    for index in range(len(radii)):
        ids.append(O.bodies.append(utils.sphere(tuple(map(float, centres[index])),
                                                float(radii[index]), material=particle_mat)))
    if ids != list(range(len(radii))):
        raise RuntimeError("YADE body ids do not follow the particle order")
    law = Law2_ScGeom6D_CohFrictPhys_CohesionMoment(
        useIncrementalForm=False, always_use_moment_law=False, label="bond_law")
    O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()], label="collider"),
        InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D(), Ig2_Wall_Sphere_ScGeom()],
                        [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=False,
                                                                   setCohesionOnNewContacts=False),
                         Ip2_FrictMat_FrictMat_FrictPhys()],
                        [law, Law2_ScGeom_FrictPhys_CundallStrack()]),
        PyRunner(command="step_control()", iterPeriod=1, label="control"),
        NewtonIntegrator(damping=0.0, gravity=(0, 0, 0), label="newton"),
    ]
    physics = {name: arrays["bond_" + name] for name in BOND_ATTRIBUTES}
    for k, (i, j) in enumerate(bonds):
        inter = utils.createInteraction(int(i), int(j))
        phys = inter.phys
        if not isinstance(phys, CohFrictPhys):
            raise RuntimeError("bond %d-%d did not get CohFrictPhys" % (i, j))
        for name in BOND_ATTRIBUTES:
            setattr(phys, name, float(physics[name][k]))
        phys.cohesionBroken = False
        phys.fragile = True
        phys.momentRotationLaw = True
    return particle_mat, wall_mat, law


def add_wall(z, sense, wall_mat):
    return O.bodies.append(utils.wall((0.0, 0.0, float(z)), axis=2, sense=sense,
                                      material=wall_mat))


def step_control():
    """Per-step control (called by a PyRunner before the integrator)."""
    mode = CONTROL.get("mode")
    t = O.time
    if mode == "static":
        v = platen_speed(t + 0.5 * O.dt, CONTROL["scene"])
        O.bodies[CONTROL["top"]].state.vel = (0.0, 0.0, -v)
    elif mode == "dynamic":
        ball = CONTROL["ball"]
        radii = CONTROL["radii"]
        k_per_r = CONTROL["k_ball_per_radius"]
        for inter in O.interactions.withBody(ball):
            if inter.isReal:
                other = inter.id1 if inter.id2 == ball else inter.id2
                inter.phys.kn = k_per_r * radii[other]
                inter.phys.ks = 0.0
        rod = CONTROL["rod"]
        force = -force_z(rod)  # compressive force on the rod (particles push it down)
        if CONTROL["impedance"] is not None:
            O.bodies[rod].state.vel = (0.0, 0.0, -force / CONTROL["impedance"])


class BondTracker:
    """Intact bonds, YADE's own break modes, strain snapshots."""

    def __init__(self, arrays):
        self.bonds = arrays["bonds"]
        self.radii = arrays["radii"]
        self.n_bonds = len(self.bonds)
        self.intact = np.ones(self.n_bonds, dtype=bool)
        self.events = {"time_s": [], "x_m": [], "y_m": [], "z_m": [], "bond": [], "tensile": []}
        self.broken = 0

    def positions(self):
        return np.array([tuple(O.bodies[i].state.pos) for i in range(len(self.radii))])

    def record(self, time_s, want_snapshot):
        alive = np.nonzero(self.intact)[0]
        pos = None
        newly = []
        for k in alive:
            i, j = int(self.bonds[k, 0]), int(self.bonds[k, 1])
            inter = O.interactions[i, j] if O.interactions.has(i, j) else None
            if inter is None or not inter.isReal:
                newly.append((int(k), True))  # erased: broke in tension
            elif inter.phys.cohesionBroken:
                newly.append((int(k), False))  # still touching, cohesion lost: shear
        if newly:
            pos = self.positions()
            for k, tensile in newly:
                self.intact[k] = False
                i, j = self.bonds[k]
                mid = 0.5 * (pos[i] + pos[j])
                self.events["time_s"].append(time_s)
                for axis, value in zip(("x_m", "y_m", "z_m"), mid):
                    self.events[axis].append(float(value))
                self.events["bond"].append(k)
                self.events["tensile"].append(tensile)
            self.broken = int(self.n_bonds - self.intact.sum())
        if want_snapshot:
            if pos is None:
                pos = self.positions()
            return bond_strain(pos, self.radii, self.bonds, self.intact)
        return None

    def final_strains(self):
        return bond_strain(self.positions(), self.radii, self.bonds, self.intact)


def force_z(body):
    """z force on a body from the last step (0 before the first: YADE's force
    container is empty until then and reading it crashes)."""
    if O.iter == 0:
        return 0.0
    return O.forces.f(body)[2]


def energies(law, extra_kinetic=0.0):
    """(kinetic, stored) energy in J; zero before the first step (no forces computed yet,
    and YADE crashes if the law's energy is asked for before it has run)."""
    if O.iter == 0:
        kinetic = sum(0.5 * b.state.mass * b.state.vel.squaredNorm() for b in O.bodies
                      if b.dynamic)
        return kinetic + extra_kinetic, 0.0
    kinetic = utils.kineticEnergy() + extra_kinetic
    # Summed here: the law's own energy functions static_cast every interaction to
    # CohFrictPhys, which reads garbage (NaN) on the walls' FrictPhys contacts.
    stored = 0.0
    for inter in O.interactions:
        phys = inter.phys
        if phys is None or not inter.isReal:
            continue
        if phys.kn > 0:
            stored += 0.5 * phys.normalForce.squaredNorm() / phys.kn
        if phys.ks > 0:
            stored += 0.5 * phys.shearForce.squaredNorm() / phys.ks
        if isinstance(phys, CohFrictPhys) and not phys.cohesionBroken:
            if phys.kr > 0:
                stored += 0.5 * phys.moment_bending.squaredNorm() / phys.kr
            if phys.ktw > 0:
                stored += 0.5 * phys.moment_twist.squaredNorm() / phys.ktw
    return kinetic, stored


def run_static(params, arrays, workdir, clock):
    scene = params["static"]
    particle_mat, wall_mat, law = build_model(params, arrays)
    z_bottom, z_top = params["extent_z_m"]
    bottom = add_wall(z_bottom, 1, wall_mat)
    top = add_wall(z_top, -1, wall_mat)
    O.engines[-1].damping = float(scene["local_damping"])
    CONTROL.update(mode="static", scene=scene, top=top)
    dt = float(params["dt_s"])
    every = int(params["record_every"])
    max_steps = int(params["max_steps"])
    h0 = float(params["h0_m"])
    tracker = BondTracker(arrays)
    keeper = SnapshotKeeper(params["snapshot_labels"])
    rec = {"time_s": [], "displacement_m": [], "force_top_N": [], "force_bottom_N": [],
           "bonds_broken": [], "kinetic_energy_J": [], "stored_energy_J": []}
    clock.mark("setup")

    def record(step):
        f_top = force_z(top)  # particles push the top platen up
        f_bottom = -force_z(bottom)
        disp = (z_top - O.bodies[top].state.pos[2]) + (O.bodies[bottom].state.pos[2] - z_bottom)
        force = 0.5 * (f_top + f_bottom)
        t = step * dt
        strains = tracker.record(t, keeper.wants(force))
        if strains is not None:
            keeper.offer(force, len(rec["time_s"]), strains)
        kinetic, stored = energies(law)
        rec["time_s"].append(t)
        rec["displacement_m"].append(disp)
        rec["force_top_N"].append(f_top)
        rec["force_bottom_N"].append(f_bottom)
        rec["bonds_broken"].append(tracker.broken)
        rec["kinetic_energy_J"].append(kinetic)
        rec["stored_energy_J"].append(stored)
        return force, disp

    step = 0
    stop_reason = "max_steps"
    stop_rule = StaticStopRule(scene)
    record(step)
    while step < max_steps:
        O.run(every, True)
        step += every
        force, disp = record(step)
        progress(step, step * dt, force, tracker.broken, 50, len(rec["time_s"]) - 1)
        reason = stop_rule(force, tracker.broken, disp / h0)
        if reason:
            stop_reason = reason
            break
    clock.mark("stepping")
    finish(params, workdir, clock, rec, tracker, keeper, step, stop_reason)


def run_dynamic(params, arrays, workdir, clock):
    scene = params["dynamic"]
    particle_mat, wall_mat, law = build_model(params, arrays)
    z_bottom, _z_top = params["extent_z_m"]
    rod = add_wall(z_bottom, 1, wall_mat)
    radius = float(scene["ball_radius_m"])
    ball = O.bodies.append(utils.sphere(tuple(map(float, scene["ball_centre_m"])), radius,
                                        material=wall_mat))
    ball_state = O.bodies[ball].state
    ball_state.mass = float(scene["ball_mass_kg"])
    ball_state.blockedDOFs = "XYZ"  # a rigid ball that does not spin
    ball_state.vel = (0.0, 0.0, -float(scene["v0_m_s"]))
    O.engines[-1].damping = 0.0
    impedance = scene["rod_impedance_N_s_m"] if scene["rod_model"] == "impedance" else None
    CONTROL.update(mode="dynamic", ball=ball, rod=rod, radii=arrays["radii"],
                   k_ball_per_radius=float(params["yade"]["ball_stiffness_per_radius"]),
                   impedance=impedance)
    dt = float(params["dt_s"])
    every = int(params["record_every"])
    max_steps = int(params["max_steps"])
    duration = scene["duration_s"]
    t_end = float(duration) if duration is not None else float(scene["max_duration_s"])
    z_ball0 = float(scene["ball_centre_m"][2])
    tracker = BondTracker(arrays)
    keeper = SnapshotKeeper(params["snapshot_labels"])
    rec = {"time_s": [], "displacement_m": [], "force_top_N": [], "force_bottom_N": [],
           "bonds_broken": [], "kinetic_energy_J": [], "stored_energy_J": []}
    clock.mark("setup")

    def record(step):
        f_rod = -force_z(rod)
        f_ball = force_z(ball)
        u_ball = z_ball0 - ball_state.pos[2]
        u_rod = z_bottom - O.bodies[rod].state.pos[2]
        t = step * dt
        strains = tracker.record(t, keeper.wants(f_rod))
        if strains is not None:
            keeper.offer(f_rod, len(rec["time_s"]), strains)
        kinetic, stored = energies(law)  # kineticEnergy() includes the ball
        rec["time_s"].append(t)
        rec["displacement_m"].append(u_ball - u_rod)
        rec["force_top_N"].append(f_ball)
        rec["force_bottom_N"].append(f_rod)
        rec["bonds_broken"].append(tracker.broken)
        rec["kinetic_energy_J"].append(kinetic)
        rec["stored_energy_J"].append(stored)
        return f_ball

    step = 0
    touched = False
    clear_records = 0
    stop_reason = "max_steps"
    record(step)
    while step < max_steps:
        O.run(every, True)
        step += every
        f_ball = record(step)
        progress(step, step * dt, rec["force_bottom_N"][-1], tracker.broken, 50,
                 len(rec["time_s"]) - 1)
        if f_ball > 0:
            touched = True
            clear_records = 0
        elif touched and ball_state.vel[2] > 0:
            clear_records += 1
        if duration is None and clear_records >= 2:
            stop_reason = "ball_rebounded"
            break
        if step * dt >= t_end:
            stop_reason = "duration"
            break
    clock.mark("stepping")
    finish(params, workdir, clock, rec, tracker, keeper, step, stop_reason)


def finish(params, workdir, clock, rec, tracker, keeper, steps, stop_reason):
    history = {name: np.asarray(values, dtype=float) for name, values in rec.items()}
    history["bonds_broken"] = np.asarray(rec["bonds_broken"], dtype=np.int64)
    atomic_savez(os.path.join(workdir, "history.npz"), **history)
    events = {name: np.asarray(values, dtype=np.int64 if name == "bond" else
                               (bool if name == "tensile" else float))
              for name, values in tracker.events.items()}
    atomic_savez(os.path.join(workdir, "events.npz"), **events)
    forces = (np.asarray(rec["force_bottom_N"]) if params["mode"] == "dynamic" else
              0.5 * (np.asarray(rec["force_top_N"]) + np.asarray(rec["force_bottom_N"])))
    peak = float(np.nanmax(forces)) if len(forces) else 0.0
    snapshots = keeper.result(tracker.final_strains(), peak)
    atomic_savez(os.path.join(workdir, "snapshots.npz"), **snapshots)
    clock.mark("output")
    import yade.config

    write_summary(workdir, "ok", steps=int(steps), dt_s=float(params["dt_s"]),
                  records=len(rec["time_s"]), stop_reason=stop_reason,
                  timings=clock.as_dict(), engine="YADE",
                  engine_version=str(yade.config.version))


def run_throughput(params, arrays, workdir, clock):
    """Stepping cost only: the static scene (platens moving), n_steps steps, timed."""
    import time

    import yade.config

    scene = params["static"]
    particle_mat, wall_mat, law = build_model(params, arrays)
    z_bottom, z_top = params["extent_z_m"]
    add_wall(z_bottom, 1, wall_mat)
    top = add_wall(z_top, -1, wall_mat)
    O.engines[-1].damping = float(scene["local_damping"])
    CONTROL.update(mode="static", scene=dict(scene, ramp_time_s=0.0), top=top)
    n_steps = int(params["n_steps"])
    clock.mark("setup")
    O.run(1, True)  # first step: collider initialisation
    start = time.perf_counter()
    O.run(n_steps, True)
    stepping = time.perf_counter() - start
    clock.mark("stepping")
    write_summary(workdir, "ok", steps=n_steps, dt_s=float(params["dt_s"]),
                  stepping_s=stepping, timings=clock.as_dict(), engine="YADE",
                  engine_version=str(yade.config.version))


def main(workdir):
    clock = Clock()
    params, arrays = load_inputs(workdir)
    mode = params["mode"]
    if mode == "static":
        run_static(params, arrays, workdir, clock)
    elif mode == "dynamic":
        run_dynamic(params, arrays, workdir, clock)
    elif mode == "throughput":
        run_throughput(params, arrays, workdir, clock)
    else:
        raise ValueError("unknown mode %r" % mode)


run_main(main)
