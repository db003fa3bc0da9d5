"""Data reduction shared by every backend: from a force-displacement history to the paper's outputs.

One function per output, used by every backend, so that engines differ only in
their physics, never in how a curve is read.

* F_f (kN): the failure force.  Static: the first crack, the first running
  maximum of the mean platen force followed by a fall of ``FAILURE_DROP`` (5 %)
  below it during which at least ``min_broken`` bonds broke (0.5 % of the
  bonds, the failure rule's count, :func:`failure_min_broken`): a load drop
  that breaks nothing, a fragment seating, tipping or sliding, or a few broken
  contact bonds, is not a crack.  The largest force when no such fall occurs.
  After the first crack a coarse packing under flat platens crushes and
  reloads, so the later maxima depend on the loading rate; the first crack
  does not (the disk at 12 particles across: 1.2515 and 1.2371 kN at 0.1 and
  0.05 m/s, while the largest force of the run is 1.56 and 2.06 kN;
  backends/scenes.py has the whole table).  Without a bond count (histories of other
  tools) the crack is the first such fall from a maximum of at least
  ``FAILURE_LEVEL`` (half) of the largest force.  Dynamic: the peak of the
  rod force.
  A static history is read up to the failure that ends the run
  (:func:`failure_index`, the stop rule of every engine), so the first crack
  of a run continued past failure is the same as that of a run stopped there.
* sigma_f (MPa) = F_f / h0^2 (the paper, after Jaeger 1967).
* K_a (kN): slope of force against axial strain eps = du / h0 (du the relative
  displacement of the loading bodies), taken by least squares on the pre-peak
  points whose force lies in ``STIFFNESS_WINDOW`` = [0.25, 0.75] of F_f.  The
  window skips the initial seating (toe) of point contacts on irregular
  specimens and the pre-peak softening; it is the "average modulus of the
  linear portion" of ISRM practice, on force instead of stress.
* E (GPa) = slope of sigma against strain = K_a / h0^2.
"""

from __future__ import annotations

import math

import numpy as np

#: Fractions of the peak force bounding the pre-peak points used for the stiffness slope.
STIFFNESS_WINDOW = (0.25, 0.75)
#: A fall of this fraction below a running maximum marks the first crack (static F_f).
FAILURE_DROP = 0.05
#: ... provided that maximum is at least this fraction of the largest force of the run.
FAILURE_LEVEL = 0.5


#: Consecutive records below the stop fraction that make a failure (every engine's stop rule).
FAILURE_RECORDS = 3


def failure_min_broken(n_bonds: int, fraction: float) -> int:
    """Bonds that must break after the running peak for a load drop to count as failure."""
    return max(1, int(math.ceil(fraction * n_bonds)))


def failure_index(force: np.ndarray, bonds_broken: np.ndarray, stop_fraction: float,
                  min_broken: int, records: int = FAILURE_RECORDS) -> int:
    """Record at which a static run fails (every engine stops there); -1 if it never does.

    Failure: for ``records`` consecutive records the force is below
    ``stop_fraction`` times the running peak while at least ``min_broken`` bonds
    have broken since the record that set that peak.  A drop without that
    breakage is not failure: an irregular fragment seated on a point tips or
    slides between the platens (rock_012 at 12 across: the force falls from
    12 N to zero three times in the first 0.8 % strain, two bonds broken), and
    a crushed asperity breaks a few bonds before the platen reaches the body.
    The running peak is set by a force strictly above every earlier one.  This
    is the reference implementation: the Numba loop and the external drivers'
    ``StaticStopRule`` are tested against it.
    """
    force = np.asarray(force, dtype=float)
    broken = np.asarray(bonds_broken, dtype=float)
    peak, peak_broken, below = 0.0, 0.0, 0
    for k in range(len(force)):
        if force[k] > peak:
            peak, peak_broken = force[k], broken[k]
        if peak > 0.0 and force[k] < stop_fraction * peak and \
                broken[k] - peak_broken >= min_broken:
            below += 1
            if below >= records:
                return k
        else:
            below = 0
    return -1


def peak_force(force: np.ndarray) -> tuple[float, int]:
    """(peak value, index of the first maximum) of a force history."""
    force = np.asarray(force, dtype=float)
    if force.size == 0 or not np.isfinite(force).any():
        return float("nan"), -1
    index = int(np.nanargmax(force))
    return float(force[index]), index


def first_crack(force: np.ndarray, bonds_broken: np.ndarray | None = None,
                min_broken: int = 1, drop: float = FAILURE_DROP,
                level: float = FAILURE_LEVEL) -> tuple[float, int]:
    """(value, index) of the first running maximum followed by a fall of ``drop`` below it.

    With ``bonds_broken`` (the cumulative count per record) the fall must break at
    least ``min_broken`` bonds after the maximum; without it the maximum must be at
    least ``level`` times the largest force.  The largest force of the history
    (:func:`peak_force`) when no such fall occurs.
    """
    force = np.asarray(force, dtype=float)
    top, i_top = peak_force(force)
    if i_top < 0:
        return top, i_top
    broken = None if bonds_broken is None else np.asarray(bonds_broken, dtype=float)
    best, i_best = -np.inf, -1
    for i, value in enumerate(force):
        if not np.isfinite(value):
            continue
        if value > best:
            best, i_best = value, i
        elif value < (1.0 - drop) * best:
            if broken is None:
                if best >= level * top:
                    return float(best), i_best
            elif broken[i] - broken[i_best] >= min_broken:
                return float(best), i_best
    return top, i_top


def stiffness_slope(strain: np.ndarray, force: np.ndarray,
                    window: tuple[float, float] = STIFFNESS_WINDOW,
                    peak: tuple[float, int] | None = None) -> float:
    """Slope dF/d(strain) on the pre-peak points with window[0] F_f <= F <= window[1] F_f.

    ``peak`` is (F_f, its index), by default the largest force.  Units are those
    of ``force`` per unit strain.  Returns NaN when fewer than three points fall
    in the window (a curve too coarse to read).
    """
    strain = np.asarray(strain, dtype=float)
    force = np.asarray(force, dtype=float)
    f_peak, i_peak = peak if peak is not None else peak_force(force)
    if i_peak < 0 or not f_peak > 0:
        return float("nan")
    pre_strain, pre_force = strain[: i_peak + 1], force[: i_peak + 1]
    lo, hi = window
    # Only the rising branch up to the *first* crossing of the upper bound, so that
    # a load drop and reload before the peak does not enter twice.
    above = np.nonzero(pre_force >= hi * f_peak)[0]
    end = above[0] + 1 if len(above) else len(pre_force)
    below = np.nonzero(pre_force[:end] < lo * f_peak)[0]
    start = below[-1] + 1 if len(below) else 0
    x, y = pre_strain[start:end], pre_force[start:end]
    if len(x) < 3 or np.ptp(x) == 0:
        return float("nan")
    slope = np.polyfit(x, y, 1)[0]
    return float(slope)


def paper_outputs(strain: np.ndarray, force_kN: np.ndarray, h0_mm: float,
                  mode: str = "static", bonds_broken: np.ndarray | None = None,
                  min_broken: int = 1) -> dict[str, float]:
    """The paper's four outputs from a force (kN) vs axial strain (-) history of a mode.

    ``bonds_broken`` and ``min_broken``: the static first crack's breakage test
    (:func:`first_crack`).
    """
    peak = (first_crack(force_kN, bonds_broken, min_broken) if mode == "static"
            else peak_force(force_kN))
    f_peak = peak[0]
    k_a = stiffness_slope(strain, force_kN, peak=peak)
    # kN / mm^2 = 1e3 N / 1e-6 m^2 = 1e9 Pa = 1e3 MPa = 1 GPa
    return {"peak_force_kN": f_peak,
            "strength_MPa": f_peak / h0_mm**2 * 1e3,
            "stiffness_kN": k_a,
            "modulus_GPa": k_a / h0_mm**2}
