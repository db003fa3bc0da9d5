"""Helpers shared by the engine drivers (run by Debian's /usr/bin/python3, numpy >= 1.24).

This file is copied next to each driver in the run directory.  It must not
import shapematters: the engines' Python is not the one shapematters is
installed in.  Everything here is plain numpy and the standard library.
"""

import json
import math
import os
import sys
import time
import traceback

import numpy as np

SUMMARY_FILE = "summary.json"
PARAMETER_FILE = "input.json"


def load_inputs(workdir):
    with open(os.path.join(workdir, PARAMETER_FILE), encoding="utf-8") as fh:
        params = json.load(fh)
    arrays = {}
    for name in params["arrays"]:
        arrays[name] = np.load(os.path.join(workdir, name + ".npy"), allow_pickle=False)
    return params, arrays


def atomic_write_json(path, obj):
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(obj, fh, indent=1, sort_keys=True)
    os.replace(tmp, path)


def atomic_savez(path, **arrays):
    tmp = path + ".tmp.npz"
    np.savez(tmp, **arrays)
    os.replace(tmp, path)


def write_summary(workdir, status, **fields):
    fields["status"] = status
    atomic_write_json(os.path.join(workdir, SUMMARY_FILE), fields)


def run_main(main):
    """Run ``main(workdir)``; on any error write a failed summary and exit 1."""
    workdir = os.path.abspath(sys.argv[1])
    try:
        main(workdir)
    except SystemExit:
        raise
    except BaseException as err:  # noqa: BLE001 - report everything to the adapter
        traceback.print_exc()
        sys.stderr.flush()
        message = "%s: %s" % (type(err).__name__, err)
        try:
            write_summary(workdir, "error", message=message)
        except OSError:
            pass
        # Exit hard: under mpirun a master that unwinds normally can leave the
        # ESyS worker waiting forever; a non-zero _exit makes mpirun abort the job.
        os._exit(1)


class Clock:
    """Wall-clock phases of a run (set-up, stepping, output)."""

    def __init__(self):
        self.start = time.perf_counter()
        self.marks = {}
        self._last = self.start

    def mark(self, name):
        now = time.perf_counter()
        self.marks[name + "_s"] = self.marks.get(name + "_s", 0.0) + now - self._last
        self._last = now

    def as_dict(self):
        out = dict(self.marks)
        out["driver_total_s"] = time.perf_counter() - self.start
        return out


def platen_speed(t, params):
    """Top-platen speed (m/s) at time t: linear ramp from 0 over ramp_time_s, then constant."""
    v = params["platen_speed_m_s"]
    ramp = params["ramp_time_s"]
    if ramp <= 0 or t >= ramp:
        return v
    return v * t / ramp


class SnapshotKeeper:
    """Bond-strain snapshots at pre50 / pre90 / peak / end, decided after the run.

    F_f is only known at the end, so on the rising branch we keep a snapshot
    at every record where the force is a new running maximum M and exceeds the
    last kept one by ``step`` (relative): the first record at or above
    ``x F_f`` (x = 0.5, 0.9) is then one of them, within that resolution.
    Snapshots below 0.45 M can never be chosen again and are dropped, so at
    most ~ ln(1/0.45)/ln(1 + step) are held.  ``peak`` is the state at the
    record of the running maximum; ``end`` the last record.
    """

    def __init__(self, labels, step=0.01):
        self.labels = list(labels)
        self.step = step
        self.kept = []  # (force, record index, strain array)
        self.peak = None
        self.peak_force = -math.inf

    def wants(self, force):
        return force > self.peak_force

    def offer(self, force, record, strains):
        if force <= self.peak_force:
            return
        self.peak_force = force
        self.peak = (force, record, strains)
        if not self.kept or force >= self.kept[-1][0] * (1.0 + self.step):
            self.kept.append((force, record, strains))
        floor = 0.45 * force  # below this a snapshot can never be pre50 or pre90
        while self.kept and self.kept[0][0] < floor:
            self.kept.pop(0)

    def result(self, end_strains, peak_force):
        out = {}
        for label in self.labels:
            if label == "end":
                out[label] = end_strains
            elif label == "peak" and self.peak is not None:
                out[label] = self.peak[2]
            elif label.startswith("pre"):
                fraction = float(label[3:]) / 100.0
                chosen = None
                for force, _record, strains in self.kept:
                    if force >= fraction * peak_force:
                        chosen = strains
                        break
                if chosen is not None:
                    out[label] = chosen
        return out


def bond_strain(positions, radii, bonds, intact):
    """(|x_j - x_i| - (r_i + r_j)) / (r_i + r_j) per bond, NaN where broken.

    The rest length r_i + r_j is the one of ESyS-Particle's BrittleBeam law
    (and of YADE's CohFrictPhys with unp = 0), so zero strain = zero force.
    """
    i = bonds[:, 0]
    j = bonds[:, 1]
    rest = radii[i] + radii[j]
    dist = np.linalg.norm(positions[j] - positions[i], axis=1)
    strain = (dist - rest) / rest
    strain = strain.astype(np.float64)
    strain[~intact] = np.nan
    return strain


class StaticStopRule:
    """Static stop rule, the Numba engine's (``shapematters.backends.reduction.failure_index``):
    the platens closed by ``max_strain`` h0, or failure: the force below ``stop_fraction``
    of its running peak for three consecutive records while at least ``stop_min_broken``
    bonds broke after the record that set that peak (a drop that breaks nothing is a
    fragment tipping or sliding between the platens)."""

    def __init__(self, params, records=3):
        self.max_strain = params["max_strain"]
        self.fraction = params["stop_fraction"]
        self.min_broken = params["stop_min_broken"]
        self.records = records
        self.below = 0
        self.peak = 0.0
        self.peak_broken = 0

    def __call__(self, force, broken, strain):
        if force > self.peak:
            self.peak, self.peak_broken = force, broken
        if strain >= self.max_strain:
            return "max_strain"
        if self.peak > 0 and force < self.fraction * self.peak and \
                broken - self.peak_broken >= self.min_broken:
            self.below += 1
            if self.below >= self.records:
                return "force_drop"  # the Numba engine's name for the same stop
        else:
            self.below = 0
        return None


def progress(step, time_s, force_n, broken, every_records, record):
    """One line on stderr every ``every_records`` records (the adapter shows its tail)."""
    if record % every_records == 0:
        sys.stderr.write("progress step=%d t=%.6e s force=%.6e N broken=%d\n"
                         % (step, time_s, force_n, broken))
        sys.stderr.flush()
