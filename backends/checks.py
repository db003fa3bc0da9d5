"""The contract every backend must honour: a suite of checks (after scikit-learn's check_estimator).

>>> from shapematters import backends
>>> backends.check_backend(backends.get("numba"))        # raises AssertionError on a failure

Each check is a plain function ``check_xxx(backend, specimen, runs=None)`` that tests
behaviour seen through the protocol, never internals: results carry every
history column with its unit, the outputs are the shared reduction of the run's
own history (static F_f the first crack, ``reduction.failure_force``, not the
largest force; K_a the slope on its window) and mutually consistent
(sigma_f = F_f / h0^2, E = K_a / h0^2), the same seed gives the same result, the
specimen is not mutated, bad options and bad packings are refused with a
one-line :class:`~shapematters.errors.InputError`, provenance is complete, the
platen friction asked for is honoured or its absence declared, and, for
backends implementing ESyS-Particle's BrittleBeam law, two bonded particles
between the platens have the stiffness of their three springs in series.

Checks are chosen by the backend's :class:`~shapematters.backends.protocol.Capabilities`
(its modes, bond law, frictional platens), as scikit-learn chooses checks by an
estimator's tags: :func:`backend_checks` yields ``(name, check)`` for every check,
and a check the backend's capabilities rule out raises :class:`unittest.SkipTest`
with the reason (pytest reports it as skipped; :func:`check_backend` reports
``"skipped: <reason>"``).  They run on :func:`tiny_specimen`, a few hundred
particles, so external adapters can pass them in CI too.

Runs are shared between checks through a :class:`RunCache` (one per
:func:`check_backend` call; pass the same one to every check when calling them
one by one): an external engine pays a subprocess start-up per run, and six
of the checks read the same static run.  No check loses its teeth: the
determinism check compares the shared run with a *fresh* one, and every run
made through the cache is checked for mutation of the specimen (packing
arrays copied before, compared after), which is what
:func:`check_specimen_not_mutated` asserts.  A whole :func:`check_backend` of a
backend with both modes makes four runs: the shared static run, its fresh
repeat, one dynamic run and the two-particle run.
"""

from __future__ import annotations

import copy
import functools
import math
import unittest
import warnings
from collections.abc import Callable, Iterator

import numpy as np

from shapematters.backends.protocol import Capabilities, EngineLimitationWarning
from shapematters.backends.reduction import (
    GATE_NOT_QUASI_STATIC,
    GATE_OK,
    GATE_UNREADABLE,
    GATE_UNSTABLE,
    failure_min_broken,
    reduce_history,
)
from shapematters.backends.result import EVENT_COLUMNS, HISTORY_COLUMNS, Result
from shapematters.backends.scenes import DynamicScene, StaticScene
from shapematters.backends.specimen import Specimen
from shapematters.errors import InputError, ShapemattersError

#: Quick scenes for engine tests: faster loading, coarse records, short impacts.
QUICK_STATIC = StaticScene(platen_speed_m_s=0.2, record_every=20)
QUICK_DYNAMIC = DynamicScene(max_duration_s=2.0e-4, record_every=20)
#: Scenes of the contract checks, which test the protocol, not the physics: platens at
#: 2 m/s (on the 5 mm contract disk of 53 spheres the peak comes at 1.2 % strain after
#: ~2 600 Numba steps, bonds broken, the force halved by 1.5 %) and a 30 us impact (the
#: ball has loaded the disk past its peak force and broken bonds by then); 50-100 history
#: rows.  An external engine pays a few ms per step in its Python driver, so steps count.
#: Frictionless platens: the only kind the external engines' drivers have (ESyS 2.3.5).
CONTRACT_STATIC = StaticScene(platen_speed_m_s=2.0, record_every=50, platen_friction=0.0)
CONTRACT_DYNAMIC = DynamicScene(max_duration_s=3.0e-5, record_every=20)
#: Relative tolerance of the two-particle stiffness check (quasi-static dynamics, damping).
ELASTIC_TOLERANCE = 0.02
#: Scene overrides of the two-particle check: 0.1 m/s with a short ramp to 0.4 % strain
#: (~2000 steps); the engines' own tests measured their inertial lag here at < 3e-5.
#: Platen friction 0.3 (the default scene's): a pair loaded along its axis slides on
#: neither platen, so friction leaves its stiffness alone, and the run shows whether the
#: friction asked for is honoured (frictional platens) or declared absent (the others).
TWO_PARTICLE_OPTIONS = {"platen_speed_m_s": 0.1, "max_strain": 0.004, "record_every": 20,
                        "ramp_time_fraction": 0.02, "platen_friction": 0.3}
#: Relative tolerance of outputs against the shared reduction of the run's own history:
#: the same floating-point operations on the same numbers, up to summation order.
REDUCTION_TOLERANCE = 1e-12
#: The gates of ``reduction.run_quality``.
GATES = (GATE_OK, GATE_NOT_QUASI_STATIC, GATE_UNSTABLE, GATE_UNREADABLE)


def tiny_specimen(radius_mm: float = 0.5, diameter_mm: float = 8.0,
                  thickness_mm: float = 4.0) -> Specimen:
    """A small bonded disk: an FCC lattice of equal spheres clipped to a cylinder.

    The cylinder axis is x (the disk stands on its rim and is loaded across its
    diameter along z); every bonded pair touches exactly, so no bond starts
    stressed whatever the rest-length convention.  175 particles (764 bonds) with
    the defaults; a long ``thickness_mm`` makes a rod of any size at the same strain
    rate.
    """
    a = math.sqrt(2.0) * radius_mm  # half the FCC cube side: nearest neighbours at 2 r
    nx = int(math.ceil(thickness_mm / a)) + 2  # lattice cells spanning the disk, each axis
    nd = int(math.ceil(diameter_mm / a)) + 2
    axes = (np.arange(-nx, nx + 1), np.arange(-nd, nd + 1), np.arange(-nd, nd + 1))
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    grid = grid[grid.sum(axis=1) % 2 == 0]
    centres = grid * a
    inside = ((np.abs(centres[:, 0]) <= 0.5 * thickness_mm - radius_mm)
              & (np.hypot(centres[:, 1], centres[:, 2]) <= 0.5 * diameter_mm - radius_mm))
    centres = centres[inside]
    centres[:, 2] -= (centres[:, 2] - radius_mm).min()
    return Specimen.from_packing(centres, np.full(len(centres), radius_mm), name="tiny_fcc_disk",
                                 info={"algorithm": "fcc lattice in a cylinder"})


def two_particle_specimen(radius_mm: float = 0.5) -> Specimen:
    """Two touching spheres on the z axis, one bond."""
    centres = np.array([[0.0, 0.0, radius_mm], [0.0, 0.0, 3.0 * radius_mm]])
    return Specimen.from_packing(centres, np.full(2, radius_mm), name="two_particles")


# ----------------------------------------------------------------------------- run sharing
#: Seed of the shared static run; a backend whose own seed is this one gets the next.
CHECK_SEED = 3


def _check_seed(backend) -> int:
    """A seed different from the backend's default, so provenance shows the run's own seed."""
    return CHECK_SEED if getattr(backend, "seed", None) != CHECK_SEED else CHECK_SEED + 1


def _run(backend, mode: str, specimen: Specimen, **options) -> Result:
    scene = CONTRACT_STATIC if mode == "static" else CONTRACT_DYNAMIC
    run = backend.run_static if mode == "static" else backend.run_dynamic
    return run(specimen, scene=scene, **options)


class RunCache:
    """Results of the contract scenes, shared between the checks of one backend.

    ``get(backend, mode, specimen, **options)`` returns the stored result for
    the key (backend object, mode, specimen fingerprint, options) or makes the
    run; ``fresh=True`` always makes a new run (and does not store it).  Every
    run made here is recorded in :attr:`log` with ``mutated`` (the packing
    arrays and h0 are copied before the run and compared after it) and
    ``warnings``, the (category name, message) of every warning the run issued.
    """

    def __init__(self) -> None:
        self._results: dict[tuple, Result] = {}
        self._warnings: dict[tuple, list[tuple[str, str]]] = {}
        #: One entry per run made: {"mode", "specimen", "options", "mutated", "warnings"}.
        self.log: list[dict] = []

    @staticmethod
    def _key(backend, mode, specimen, options) -> tuple:
        return (id(backend), mode, specimen.name, specimen.fingerprint(),
                tuple(sorted(options.items())))

    def get(self, backend, mode: str, specimen: Specimen, fresh: bool = False,
            **options) -> Result:
        key = self._key(backend, mode, specimen, options)
        if not fresh and key in self._results:
            return self._results[key]
        before = copy.deepcopy((specimen.centres_m, specimen.radii_m, specimen.bonds))
        h0_before = specimen.h0_mm
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = _run(backend, mode, specimen, **options)
        issued = [(w.category.__name__, str(w.message)) for w in caught]
        changed = [label for label, old, new in zip(
            ("centres_m", "radii_m", "bonds"), before,
            (specimen.centres_m, specimen.radii_m, specimen.bonds), strict=True)
            if not np.array_equal(old, new)]
        if specimen.h0_mm != h0_before:
            changed.append("h0_mm")
        self.log.append({"mode": mode, "specimen": specimen.name, "options": dict(options),
                         "mutated": ", ".join(changed), "warnings": issued})
        if not fresh:
            self._results[key] = result
            self._warnings[key] = issued
        return result

    def warnings_of(self, backend, mode: str, specimen: Specimen,
                    **options) -> list[tuple[str, str]]:
        """The warnings the stored run of this key issued ((category name, message) pairs)."""
        return self._warnings.get(self._key(backend, mode, specimen, options), [])


def capabilities_of(backend) -> Capabilities:
    """The backend's :class:`Capabilities`, or what its attributes say when it declares none."""
    caps = getattr(backend, "capabilities", None)
    if isinstance(caps, Capabilities):
        return caps
    return Capabilities(modes=tuple(getattr(backend, "implemented_modes",
                                            ("static", "dynamic"))),
                        bond_law=str(getattr(backend, "bond_law", "")),
                        frictional_platens=bool(getattr(backend, "frictional_platens", False)))


def primary_mode(backend) -> str:
    """The mode of the shared run: static when the backend has it, else its first mode."""
    modes = capabilities_of(backend).modes
    return "static" if "static" in modes else modes[0]


def _shared_run(backend, specimen, runs: RunCache | None) -> Result:
    """The run most checks read (:func:`primary_mode`, seed :func:`_check_seed`)."""
    return (runs or RunCache()).get(backend, primary_mode(backend), specimen,
                                    seed=_check_seed(backend))


def _one_line(err: Exception) -> None:
    text = str(err)
    assert text and "\n" not in text, f"error message must be one non-empty line, got {text!r}"


def requires(*, mode: str | None = None, bond_law: str | None = None) -> Callable:
    """Mark a check as applying only to backends with that mode or that bond law.

    The check raises :class:`unittest.SkipTest` naming the capability it lacks when
    called on another backend (:func:`unmet_requirement` gives the reason).
    """
    def mark(check: Callable) -> Callable:
        @functools.wraps(check)
        def guarded(backend, specimen=None, runs=None):
            reason = unmet_requirement(guarded, backend)
            if reason:
                raise unittest.SkipTest(reason)
            return check(backend, specimen, runs=runs)

        guarded.requirement = {"mode": mode, "bond_law": bond_law}
        return guarded

    return mark


def unmet_requirement(check: Callable, backend) -> str:
    """Why ``check`` does not apply to ``backend`` ("" when it does)."""
    need = getattr(check, "requirement", {})
    caps = capabilities_of(backend)
    name = getattr(backend, "name", type(backend).__name__)
    if need.get("mode") and need["mode"] not in caps.modes:
        return (f"{check.__name__}: backend {name!r} does not implement {need['mode']} runs "
                f"(capabilities.modes = {caps.modes!r})")
    if need.get("bond_law") and caps.bond_law != need["bond_law"]:
        return (f"{check.__name__}: backend {name!r} implements the bond law "
                f"{caps.bond_law!r}, not {need['bond_law']!r} (capabilities.bond_law)")
    return ""


# ----------------------------------------------------------------------------- checks
def check_identity(backend, specimen, runs=None) -> None:
    """name and version are non-empty strings; the capabilities name known modes."""
    assert isinstance(backend.name, str) and backend.name, "backend.name must be a non-empty str"
    assert isinstance(backend.version, str) and backend.version, \
        "backend.version must be a non-empty str"
    modes = capabilities_of(backend).modes
    assert modes and set(modes) <= {"static", "dynamic"}, f"bad capabilities.modes {modes!r}"
    assert tuple(getattr(backend, "implemented_modes", modes)) == tuple(modes), \
        "implemented_modes must be capabilities.modes"


def expected_outputs(result: Result, specimen: Specimen) -> tuple[dict[str, float], int]:
    """The shared reduction of a contract run's own history: (four outputs, F_f record).

    Static: the first crack with the contract scene's breakage count
    (``failure_min_broken`` of the specimen's bonds), not the largest force; impact: the
    peak rod force.  ``reduction.reduce_history`` is the one definition.
    """
    history = result.history
    min_broken = failure_min_broken(specimen.n_bonds, CONTRACT_STATIC.stop_min_broken_fraction)
    return reduce_history(history["strain"].to_numpy(dtype=float),
                          history["force_kN"].to_numpy(dtype=float), result.h0_mm,
                          result.mode, history["bonds_broken"].to_numpy(dtype=float),
                          min_broken)


def _check_outputs(result: Result, specimen: Specimen, mode: str) -> None:
    h0 = result.h0_mm
    for name, value in result.outputs().items():
        assert math.isfinite(value) and value > 0, f"{mode} {name} must be finite and > 0: {value}"
    assert math.isclose(result.strength_MPa, result.peak_force_kN / h0**2 * 1e3, rel_tol=1e-9), \
        "strength_MPa must be F_f / h0^2 (kN/mm^2 -> MPa)"
    assert math.isclose(result.modulus_GPa, result.stiffness_kN / h0**2, rel_tol=1e-9), \
        "modulus_GPa must be K_a / h0^2 (kN/mm^2 -> GPa)"
    expected, index = expected_outputs(result, specimen)
    what = ("the first crack (reduction.failure_force: the first running maximum followed by a "
            "5 % fall that breaks bonds), not the largest force" if mode == "static"
            else "the peak rod force")
    assert math.isclose(result.peak_force_kN, expected["peak_force_kN"],
                        rel_tol=REDUCTION_TOLERANCE), (
        f"peak_force_kN must be {what}: {result.peak_force_kN:.6g} kN reported, the history "
        f"gives {expected['peak_force_kN']:.6g} kN (record {index})")
    assert math.isclose(result.stiffness_kN, expected["stiffness_kN"],
                        rel_tol=REDUCTION_TOLERANCE), (
        f"stiffness_kN must be the slope of the history between 25 and 75 % of F_f "
        f"(reduction.stiffness_slope): {result.stiffness_kN:.6g} kN reported, "
        f"{expected['stiffness_kN']:.6g} kN from the history")
    gate = result.quality.get("gate")
    assert gate in GATES, f"quality must carry reduction.run_quality's gate, got {gate!r}"


def _check_result(backend, specimen, mode, runs) -> None:
    runs = runs or RunCache()
    if mode == primary_mode(backend):
        result = _shared_run(backend, specimen, runs)
    else:
        result = runs.get(backend, mode, specimen)
    assert isinstance(result, Result), f"{mode} run must return a Result"
    assert result.mode == mode and result.backend == backend.name
    assert result.specimen == specimen.name
    assert list(result.history.columns) == list(HISTORY_COLUMNS), \
        f"history columns {list(result.history.columns)} != {list(HISTORY_COLUMNS)}"
    assert len(result.history) >= 3, "history needs at least three rows"
    for column in HISTORY_COLUMNS:
        values = result.history[column].to_numpy(dtype=float)
        assert np.isfinite(values).all(), f"history column {column} has NaN or inf"
    time = result.history["time_s"].to_numpy()
    assert (np.diff(time) > 0).all(), "history time must increase"
    assert math.isclose(result.h0_mm, specimen.h0_mm, rel_tol=1e-12), "h0 must be the specimen's"
    _check_outputs(result, specimen, mode)
    strain = result.history["strain"].to_numpy()
    displacement = result.history["displacement_mm"].to_numpy()
    np.testing.assert_allclose(strain, displacement / result.h0_mm, rtol=1e-9, atol=1e-15,
                               err_msg="strain must be displacement / h0")
    assert list(result.events.columns) == list(EVENT_COLUMNS), "events columns"
    assert set(result.events["mode"]) <= {"tensile", "shear"}, "event modes: tensile or shear"
    broken = result.history["bonds_broken"].to_numpy()
    assert (np.diff(broken) >= 0).all(), "bonds_broken must be cumulative"
    assert broken[-1] <= len(result.events) <= specimen.n_bonds
    for label, strains in result.snapshots.items():
        assert np.shape(strains) == (specimen.n_bonds,), f"snapshot {label} must hold every bond"


@requires(mode="static")
def check_static_result(backend, specimen, runs=None) -> None:
    """A static run returns a complete Result whose outputs are the shared reduction's."""
    _check_result(backend, specimen, "static", runs)


@requires(mode="dynamic")
def check_dynamic_result(backend, specimen, runs=None) -> None:
    """A dynamic (SILC) run returns a complete Result whose outputs are the shared reduction's."""
    _check_result(backend, specimen, "dynamic", runs)


def check_determinism(backend, specimen, runs=None) -> None:
    """Same specimen, options and seed: identical outputs, histories and events.

    The shared run is compared with a fresh run of the same key.
    """
    import pandas.testing as pdt

    runs = runs or RunCache()
    first = _shared_run(backend, specimen, runs)
    second = runs.get(backend, primary_mode(backend), specimen, fresh=True,
                      seed=_check_seed(backend))
    assert first.outputs() == second.outputs(), "same seed must give identical outputs"
    pdt.assert_frame_equal(first.history, second.history)
    pdt.assert_frame_equal(first.events, second.events)


def check_specimen_not_mutated(backend, specimen, runs=None) -> None:
    """No run leaves a trace on the specimen's packing (centres, radii, bonds, h0).

    Every run the checks made through ``runs`` was watched (see
    :class:`RunCache`); with none made yet, the shared run is made here.
    """
    runs = runs or RunCache()
    if not runs.log:
        _shared_run(backend, specimen, runs)
    assert runs.log, "no run was made to watch"
    for entry in runs.log:
        assert not entry["mutated"], \
            f"the {entry['mode']} run of {entry['specimen']!r} changed its {entry['mutated']}"


#: An option each mode's scene refuses, with the name the message must carry.
_BAD_VALUE = {"static": ("platen_speed_m_s", -1.0), "dynamic": ("drop_height_m", -1.0)}


def check_bad_option_refused(backend, specimen, runs=None) -> None:
    """An unknown option or a bad value is refused with a one-line InputError naming it."""
    mode = primary_mode(backend)
    run = backend.run_static if mode == "static" else backend.run_dynamic
    field, value = _BAD_VALUE[mode]
    for options, name in (({"not_an_option": 1.0}, "not_an_option"), ({field: value}, field)):
        try:
            run(specimen, **options)
        except InputError as err:
            _one_line(err)
            assert name in str(err), f"the message must name the option: {err}"
        else:
            raise AssertionError(f"{mode} run with {options} must raise InputError")


def check_nan_packing_refused(backend, specimen, runs=None) -> None:
    """A packing with a NaN centre is refused with a one-line error before any work."""
    broken = copy.copy(specimen)
    broken.centres_m = specimen.centres_m.copy()
    broken.centres_m[0, 0] = np.nan
    try:
        _run(backend, primary_mode(backend), broken)
    except ShapemattersError as err:
        _one_line(err)
        assert "nan" in str(err).lower(), f"the message must say NaN: {err}"
    else:
        raise AssertionError("a NaN packing must be refused")


def check_provenance(backend, specimen, runs=None) -> None:
    """Provenance names backend, version, parameters, seed, steps, dt, counts and wall time."""
    result = _shared_run(backend, specimen, runs)
    seed = _check_seed(backend)  # not the backend's default: the run's own seed is recorded
    prov = result.provenance
    for key in ("backend", "version", "seed", "steps", "dt_s", "n_particles", "n_bonds",
                "wall_time_s"):
        assert key in prov, f"provenance lacks {key!r}"
    assert prov["backend"] == backend.name and prov["version"] == backend.version
    assert int(prov["seed"]) == seed, "provenance must record the seed of the run"
    assert int(prov["n_particles"]) == specimen.n_particles
    assert int(prov["n_bonds"]) == specimen.n_bonds
    assert int(prov["steps"]) > 0 and float(prov["dt_s"]) > 0 and float(prov["wall_time_s"]) >= 0
    scene_keys = [k for k in prov if k.startswith("scene_")]
    material_keys = [k for k in prov if k.startswith("material_")]
    field = "scene_platen_speed_m_s" if primary_mode(backend) == "static" else \
        "scene_drop_height_m"
    assert field in scene_keys, "provenance must record the scene parameters"
    assert "material_bond_youngs_modulus_Pa" in material_keys, \
        "provenance must record the material parameters"


def _two_particle_run(backend, runs) -> tuple[Specimen, Result, list]:
    two = two_particle_specimen()
    runs = runs or RunCache()
    result = runs.get(backend, "static", two, **TWO_PARTICLE_OPTIONS)
    return two, result, runs.warnings_of(backend, "static", two, **TWO_PARTICLE_OPTIONS)


@requires(mode="static")
def check_platen_friction(backend, specimen=None, runs=None) -> None:
    """A static run asked for platen friction 0.3 runs with it, or says it cannot.

    ``capabilities.frictional_platens``: the provenance records the friction asked
    for.  Without it: the run warns (:class:`EngineLimitationWarning`, naming
    ``platen_friction``) and its provenance records the frictionless platens it ran
    with, so no result claims a friction it did not have.
    """
    _, result, issued = _two_particle_run(backend, runs)
    asked = TWO_PARTICLE_OPTIONS["platen_friction"]
    recorded = result.provenance.get("scene_platen_friction")
    assert recorded is not None, "provenance must record scene_platen_friction"
    limitation = [message for category, message in issued
                  if category == EngineLimitationWarning.__name__]
    if capabilities_of(backend).frictional_platens:
        assert float(recorded) == asked, \
            f"frictional platens: asked for friction {asked}, the run records {recorded}"
        assert not limitation, f"frictional platens must not warn: {limitation}"
    else:
        assert float(recorded) == 0.0, \
            f"frictionless platens: the run must record the friction it ran with (0), " \
            f"not {recorded}"
        assert any("platen_friction" in message for message in limitation), \
            "frictionless platens: a run asked for friction must say so in an " \
            f"EngineLimitationWarning naming platen_friction; got {issued}"


@requires(mode="static", bond_law="brittle_beam")
def check_two_particle_elastic(backend, specimen=None, runs=None) -> None:
    """BrittleBeam backends: two bonded spheres between platens are three springs in series.

    Wall, bond, wall: ``1/K = 2/k_w + 1/Kr`` with ``Kr = pi E R^2 / L``
    (R = L/2 = r) and ``k_w = wall_stiffness_factor pi E r / 2``; the force-strain
    slope is ``K h0``.  Pure compression never breaks a BrittleBeam bond, so the
    run goes to ``max_strain``; the stiffness must match within
    :data:`ELASTIC_TOLERANCE`.
    """
    two, result, _ = _two_particle_run(backend, runs)
    material = backend.material
    r = two.radii_m[0]
    length = 2.0 * r
    kr = math.pi * material.bond_youngs_modulus_Pa * r**2 / length
    kw = material.wall_stiffness_factor * math.pi * material.bond_youngs_modulus_Pa * r / 2.0
    k_series = 1.0 / (2.0 / kw + 1.0 / kr)
    expected_kN = k_series * two.h0_mm * 1e-3 / 1e3  # N/m * mm -> kN per unit strain
    assert math.isclose(result.stiffness_kN, expected_kN, rel_tol=ELASTIC_TOLERANCE), \
        f"two-particle stiffness {result.stiffness_kN:.6g} kN, expected {expected_kN:.6g} kN"
    assert len(result.events) == 0, "pure compression must not break a BrittleBeam bond"


CHECKS: tuple[Callable, ...] = (
    check_identity, check_static_result, check_dynamic_result, check_determinism,
    check_specimen_not_mutated, check_bad_option_refused, check_nan_packing_refused,
    check_provenance, check_platen_friction, check_two_particle_elastic,
)


def backend_checks(backend) -> Iterator[tuple[str, Callable]]:
    """Yield ``(name, check)`` for every check of ``backend`` (for ``pytest.mark.parametrize``).

    A check that the backend's capabilities rule out is still yielded; calling it raises
    :class:`unittest.SkipTest` with the reason (:func:`unmet_requirement`), which pytest
    reports as a skip.
    """
    for check in CHECKS:
        reason = unmet_requirement(check, backend)
        yield check.__name__, (_skipping(check, reason) if reason else check)


def _skipping(check: Callable, reason: str) -> Callable:
    """``check`` ruled out by a capability: calling it raises SkipTest(reason)."""
    @functools.wraps(check)
    def skip(backend, specimen=None, runs=None):
        raise unittest.SkipTest(reason)

    return skip


def check_backend(backend, specimen: Specimen | None = None,
                  runs: RunCache | None = None) -> dict[str, str]:
    """Run every check on ``backend``; returns {check name: "passed" or "skipped: <reason>"}.

    Raises AssertionError on the first failure.  ``specimen`` defaults to
    :func:`tiny_specimen`; the checks share runs through ``runs`` (a new
    :class:`RunCache` by default).
    """
    specimen = specimen or tiny_specimen()
    runs = RunCache() if runs is None else runs
    report = {}
    for name, check in backend_checks(backend):
        try:
            check(backend, specimen, runs=runs)
        except unittest.SkipTest as skip:
            report[name] = f"skipped: {skip}"
            continue
        except AssertionError as err:
            raise AssertionError(f"{type(backend).__name__} failed {name}: {err}") from err
        report[name] = "passed"
    return report
