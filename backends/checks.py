"""The contract every backend must honour: a suite of checks (after scikit-learn's check_estimator).

>>> from shapematters import backends
>>> backends.check_backend(backends.get("numba"))        # raises AssertionError on a failure

Each check is a plain function ``check_xxx(backend, specimen, runs=None)`` that tests
behaviour seen through the protocol, never internals: results carry every
history column with its unit, the outputs are finite, positive and mutually
consistent (sigma_f = F_f / h0^2, E = K_a / h0^2), the same seed gives the same
result, the specimen is not mutated, bad options and bad packings are refused
with a one-line :class:`~shapematters.errors.InputError`, provenance is
complete, and, for backends implementing ESyS-Particle's BrittleBeam law
(``backend.bond_law == "brittle_beam"``), two bonded particles between the
platens have the stiffness of their three springs in series.

:func:`backend_checks` yields ``(name, check)`` pairs for ``pytest.mark.parametrize``;
:func:`check_backend` runs them all.  They run on :func:`tiny_specimen`, a few
hundred particles, so external adapters can pass them in CI too.

Runs are shared between checks through a :class:`RunCache` (one per
:func:`check_backend` call; pass the same one to every check when calling them
one by one): an external engine pays a subprocess start-up per run, and six
of the checks read the same static run.  No check loses its teeth: the
determinism check compares the shared run with a *fresh* one, and every run
made through the cache is checked for mutation of the specimen (packing
arrays copied before, compared after), which is what
:func:`check_specimen_not_mutated` asserts.  A whole :func:`check_backend`
makes four runs: the shared static run, its fresh repeat, one dynamic run
and the two-particle run.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Iterator

import numpy as np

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
TWO_PARTICLE_OPTIONS = {"platen_speed_m_s": 0.1, "max_strain": 0.004, "record_every": 20,
                        "ramp_time_fraction": 0.02}


def tiny_specimen(radius_mm: float = 0.5, diameter_mm: float = 8.0,
                  thickness_mm: float = 4.0) -> Specimen:
    """A small bonded disk: an FCC lattice of equal spheres clipped to a cylinder.

    The cylinder axis is x (the disk stands on its rim and is loaded across its
    diameter along z); every bonded pair touches exactly, so no bond starts
    stressed whatever the rest-length convention.  About 300 particles with the
    defaults.
    """
    a = math.sqrt(2.0) * radius_mm  # half the FCC cube side: nearest neighbours at 2 r
    n = int(math.ceil(max(diameter_mm, thickness_mm) / a)) + 2
    grid = np.stack(np.meshgrid(*(np.arange(-n, n + 1),) * 3, indexing="ij"), -1).reshape(-1, 3)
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
    run made here is recorded in :attr:`log` with ``mutated``: the packing
    arrays and h0 are copied before the run and compared after it.
    """

    def __init__(self) -> None:
        self._results: dict[tuple, Result] = {}
        #: One entry per run made: {"mode", "specimen", "options", "mutated": str or ""}.
        self.log: list[dict] = []

    def get(self, backend, mode: str, specimen: Specimen, fresh: bool = False,
            **options) -> Result:
        key = (id(backend), mode, specimen.name, specimen.fingerprint(),
               tuple(sorted(options.items())))
        if not fresh and key in self._results:
            return self._results[key]
        before = copy.deepcopy((specimen.centres_m, specimen.radii_m, specimen.bonds))
        h0_before = specimen.h0_mm
        result = _run(backend, mode, specimen, **options)
        changed = [label for label, old, new in zip(
            ("centres_m", "radii_m", "bonds"), before,
            (specimen.centres_m, specimen.radii_m, specimen.bonds), strict=True)
            if not np.array_equal(old, new)]
        if specimen.h0_mm != h0_before:
            changed.append("h0_mm")
        self.log.append({"mode": mode, "specimen": specimen.name, "options": dict(options),
                         "mutated": ", ".join(changed)})
        if not fresh:
            self._results[key] = result
        return result


def _shared_static(backend, specimen, runs: RunCache | None) -> Result:
    """The static run most checks read (seed :func:`_check_seed`)."""
    return (runs or RunCache()).get(backend, "static", specimen, seed=_check_seed(backend))


def _one_line(err: Exception) -> None:
    text = str(err)
    assert text and "\n" not in text, f"error message must be one non-empty line, got {text!r}"


# ----------------------------------------------------------------------------- checks
def check_identity(backend, specimen, runs=None) -> None:
    """name and version are non-empty strings; implemented_modes is a subset of static/dynamic."""
    assert isinstance(backend.name, str) and backend.name, "backend.name must be a non-empty str"
    assert isinstance(backend.version, str) and backend.version, \
        "backend.version must be a non-empty str"
    modes = tuple(getattr(backend, "implemented_modes", ("static", "dynamic")))
    assert modes and set(modes) <= {"static", "dynamic"}, f"bad implemented_modes {modes!r}"


def _check_result(backend, specimen, mode, runs) -> None:
    if mode == "static":
        result = _shared_static(backend, specimen, runs)
    else:
        result = (runs or RunCache()).get(backend, "dynamic", specimen)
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
    for name, value in result.outputs().items():
        assert math.isfinite(value) and value > 0, f"{mode} {name} must be finite and > 0: {value}"
    h0 = result.h0_mm
    assert math.isclose(result.strength_MPa, result.peak_force_kN / h0**2 * 1e3, rel_tol=1e-9), \
        "strength_MPa must be F_f / h0^2 (kN/mm^2 -> MPa)"
    assert math.isclose(result.modulus_GPa, result.stiffness_kN / h0**2, rel_tol=1e-9), \
        "modulus_GPa must be K_a / h0^2 (kN/mm^2 -> GPa)"
    assert math.isclose(result.peak_force_kN, result.history["force_kN"].max(), rel_tol=1e-12), \
        "peak_force_kN must be the peak of the force history"
    strain = result.history["strain"].to_numpy()
    displacement = result.history["displacement_mm"].to_numpy()
    np.testing.assert_allclose(strain, displacement / h0, rtol=1e-9, atol=1e-15,
                               err_msg="strain must be displacement / h0")
    assert list(result.events.columns) == list(EVENT_COLUMNS), "events columns"
    assert set(result.events["mode"]) <= {"tensile", "shear"}, "event modes: tensile or shear"
    broken = result.history["bonds_broken"].to_numpy()
    assert (np.diff(broken) >= 0).all(), "bonds_broken must be cumulative"
    assert broken[-1] <= len(result.events) <= specimen.n_bonds
    for label, strains in result.snapshots.items():
        assert np.shape(strains) == (specimen.n_bonds,), f"snapshot {label} must hold every bond"


def check_static_result(backend, specimen, runs=None) -> None:
    """A static run returns a complete, consistent Result."""
    if "static" in backend.implemented_modes:
        _check_result(backend, specimen, "static", runs)


def check_dynamic_result(backend, specimen, runs=None) -> None:
    """A dynamic (SILC) run returns a complete, consistent Result."""
    if "dynamic" in backend.implemented_modes:
        _check_result(backend, specimen, "dynamic", runs)


def check_determinism(backend, specimen, runs=None) -> None:
    """Same specimen, options and seed: identical outputs, histories and events.

    The shared static run is compared with a fresh run of the same key.
    """
    import pandas.testing as pdt

    runs = runs or RunCache()
    first = _shared_static(backend, specimen, runs)
    second = runs.get(backend, "static", specimen, fresh=True, seed=_check_seed(backend))
    assert first.outputs() == second.outputs(), "same seed must give identical outputs"
    pdt.assert_frame_equal(first.history, second.history)
    pdt.assert_frame_equal(first.events, second.events)


def check_specimen_not_mutated(backend, specimen, runs=None) -> None:
    """No run leaves a trace on the specimen's packing (centres, radii, bonds, h0).

    Every run the checks made through ``runs`` was watched (see
    :class:`RunCache`); with none made yet, the shared static run is made here.
    """
    runs = runs or RunCache()
    if not runs.log:
        _shared_static(backend, specimen, runs)
    assert runs.log, "no run was made to watch"
    for entry in runs.log:
        assert not entry["mutated"], \
            f"the {entry['mode']} run of {entry['specimen']!r} changed its {entry['mutated']}"


def check_bad_option_refused(backend, specimen, runs=None) -> None:
    """An unknown option is refused with a one-line InputError naming it."""
    try:
        backend.run_static(specimen, not_an_option=1.0)
    except InputError as err:
        _one_line(err)
        assert "not_an_option" in str(err), f"the message must name the option: {err}"
    else:
        raise AssertionError("an unknown option must raise InputError")
    try:
        backend.run_static(specimen, platen_speed_m_s=-1.0)
    except InputError as err:
        _one_line(err)
        assert "platen_speed_m_s" in str(err), f"the message must name the option: {err}"
    else:
        raise AssertionError("a negative platen speed must raise InputError")


def check_nan_packing_refused(backend, specimen, runs=None) -> None:
    """A packing with a NaN centre is refused with a one-line error before any work."""
    broken = copy.copy(specimen)
    broken.centres_m = specimen.centres_m.copy()
    broken.centres_m[0, 0] = np.nan
    try:
        backend.run_static(broken, scene=CONTRACT_STATIC)
    except ShapemattersError as err:
        _one_line(err)
        assert "nan" in str(err).lower(), f"the message must say NaN: {err}"
    else:
        raise AssertionError("a NaN packing must be refused")


def check_provenance(backend, specimen, runs=None) -> None:
    """Provenance names backend, version, parameters, seed, steps, dt, counts and wall time."""
    result = _shared_static(backend, specimen, runs)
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
    assert "scene_platen_speed_m_s" in scene_keys, "provenance must record the scene parameters"
    assert "material_bond_youngs_modulus_Pa" in material_keys, \
        "provenance must record the material parameters"


def check_two_particle_elastic(backend, specimen=None, runs=None) -> None:
    """BrittleBeam backends: two bonded spheres between platens are three springs in series.

    Wall, bond, wall: ``1/K = 2/k_w + 1/Kr`` with ``Kr = pi E R^2 / L``
    (R = L/2 = r) and ``k_w = wall_stiffness_factor pi E r / 2``; the force-strain
    slope is ``K h0``.  Pure compression never breaks a BrittleBeam bond, so the
    run goes to ``max_strain``; the stiffness must match within
    :data:`ELASTIC_TOLERANCE`.
    """
    if getattr(backend, "bond_law", None) != "brittle_beam":
        return
    two = two_particle_specimen()
    material = backend.material
    r = two.radii_m[0]
    length = 2.0 * r
    kr = math.pi * material.bond_youngs_modulus_Pa * r**2 / length
    kw = material.wall_stiffness_factor * math.pi * material.bond_youngs_modulus_Pa * r / 2.0
    k_series = 1.0 / (2.0 / kw + 1.0 / kr)
    expected_kN = k_series * two.h0_mm * 1e-3 / 1e3  # N/m * mm -> kN per unit strain
    result = (runs or RunCache()).get(backend, "static", two, **TWO_PARTICLE_OPTIONS)
    assert math.isclose(result.stiffness_kN, expected_kN, rel_tol=ELASTIC_TOLERANCE), \
        f"two-particle stiffness {result.stiffness_kN:.6g} kN, expected {expected_kN:.6g} kN"
    assert len(result.events) == 0, "pure compression must not break a BrittleBeam bond"


CHECKS: tuple[Callable, ...] = (
    check_identity, check_static_result, check_dynamic_result, check_determinism,
    check_specimen_not_mutated, check_bad_option_refused, check_nan_packing_refused,
    check_provenance, check_two_particle_elastic,
)


def backend_checks(backend=None) -> Iterator[tuple[str, Callable]]:
    """Yield ``(name, check)`` for every check (for ``pytest.mark.parametrize``)."""
    for check in CHECKS:
        yield check.__name__, check


def check_backend(backend, specimen: Specimen | None = None, quick: bool = True,
                  runs: RunCache | None = None) -> dict:
    """Run every check on ``backend``; returns {check name: "passed"}, raises on the first failure.

    ``specimen`` defaults to :func:`tiny_specimen`.  ``quick`` is accepted for
    forward compatibility: the suite always runs its quick scenes.  The checks
    share runs through ``runs`` (a new :class:`RunCache` by default).
    """
    specimen = specimen or tiny_specimen()
    runs = RunCache() if runs is None else runs
    report = {}
    for name, check in backend_checks(backend):
        try:
            check(backend, specimen, runs=runs)
        except AssertionError as err:
            raise AssertionError(f"{type(backend).__name__} failed {name}: {err}") from err
        report[name] = "passed"
    return report
