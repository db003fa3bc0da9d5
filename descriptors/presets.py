"""Rock presets: the ranges of :class:`~shapematters.descriptors.generator.RockParams`
that a library's design samples.

A preset (:class:`RockPreset`) gives each design factor (:data:`DESIGN_FACTORS`)
a range and a curve from the design coordinate ``u`` in [0, 1] to it;
:func:`shapematters.descriptors.library.design` chooses the ``u`` of every
rock.  ``default``, ``river_rock`` and ``asteroid`` follow Blender's Rock
Generator presets of those names (deform/rough 5.0/2.5, 3.0/2.0 and 7.5/3.0:
ordered alike in relief and roughness); ``shard`` makes elongated angular
chips; ``paper`` is the library's designed experiment, whose ranges and
curves make an 18-rock design reproduce the mean, spread and range of the
paper's Table 1 (see its description and ``docs/decisions.md``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from shapematters.errors import InputError

#: Factors a preset varies over the library's design, in the order of the
#: design's columns: the first has two levels, the other seven three (the
#: L18 orthogonal array, see :func:`shapematters.descriptors.library.design`).
DESIGN_FACTORS = (
    "skew",
    "moment_ratio",
    "flatness",
    "worley_relief",
    "cage_jitter",
    "scoop_depth_mm",
    "flat_subdivisions",
    "fbm_relief",
)

#: Design factors mapped through ``u^2`` (see :class:`RockPreset`).
SQUARED_FACTORS = ("worley_relief", "scoop_depth_mm", "fbm_relief")
#: Design factors mapped geometrically (log-uniform; see :class:`RockPreset`).
GEOMETRIC_FACTORS = ("moment_ratio",)


def axis_ratios(moment_ratio: float, flatness: float,
                c_bounds: tuple[float, float]) -> tuple[float, float]:
    """Semi-axis ratios ``(b, c)`` (of ``a = 1``) with a given ``I3/I1`` and flatness.

    For a solid ellipsoid (and for any body, of its inertia-equivalent
    ellipsoid) ``I3/I1 = (1 + b^2) / (b^2 + c^2)`` with ``1 >= b >= c``.  For a
    target ``T = I3/I1`` that allows ``c`` in ``[sqrt(2/T - 1), 1/sqrt(2T - 1)]``
    (``b = 1`` at the lower end, ``b = c`` at the upper), intersected with
    ``c_bounds = (c_min, c_max)``; ``flatness`` in [0, 1] picks ``c`` from the
    upper (thickest) end to the lower, and then
    ``b = sqrt((1 - T c^2) / (T - 1))``.
    """
    c_min, c_max = c_bounds
    t = float(moment_ratio)
    if t <= 1.0:
        raise InputError(f"I3/I1 must exceed 1, got {t}")
    upper = min(c_max, 1.0 / np.sqrt(2.0 * t - 1.0))
    lower = max(c_min, np.sqrt(max(0.0, 2.0 / t - 1.0)))
    if lower > upper:
        raise InputError(
            f"no axis ratios with I3/I1 = {t:.3g} and c in [{c_min}, {c_max}]; widen the "
            "preset's axis_ratio_c_bounds or narrow its moment_ratio range"
        )
    c = upper + flatness * (lower - upper)
    b = float(np.sqrt(np.clip((1.0 - t * c * c) / (t - 1.0), c * c, 1.0)))
    return b, float(c)


@dataclass(frozen=True)
class RockPreset:
    """A family of rocks: ranges from which each rock's :class:`RockParams` is drawn.

    A library takes a space-filling design over :data:`DESIGN_FACTORS` (see
    :func:`shapematters.descriptors.library.design`) and maps each rock's design
    coordinate ``u`` in [0, 1] of a factor onto the factor's range ``(at u = 0,
    at u = 1)``: linearly, except the amplitudes in :data:`SQUARED_FACTORS`,
    which go as ``u^2`` so that a third of the rocks sit in the lowest ninth of
    the range (smooth rocks as common as rough ones, as with the log-spaced
    levels of a designed experiment), and the ratio in
    :data:`GEOMETRIC_FACTORS`, log-uniform.  Integer ranges map onto
    equal-width bins.  Ranges run from the compact, smooth end to the
    irregular end, so the design's all-low run is the smoothest compact rock.

    Proportions are designed in the paper's own terms: ``moment_ratio`` is the
    target I3/I1 and ``flatness`` places the short axis within what that target
    allows (:func:`axis_ratios`, bounded by ``axis_ratio_c_bounds``); since
    :func:`proportion_stretch` stretches every rock to its designed ratios at
    the end, I3/I1 comes out exactly and Zingg c/a close to ``axis_ratio_c``.
    ``worley_cells``, ``scoop_count`` and ``scoop_radius_mm`` are not design
    factors: each rock draws them uniformly from their ranges.
    """

    name: str
    description: str
    skew: tuple[float, float] = (0.0, 0.2)
    moment_ratio: tuple[float, float] = (1.3, 2.2)
    flatness: tuple[float, float] = (0.2, 0.8)
    cage_jitter: tuple[float, float] = (0.08, 0.16)
    worley_relief: tuple[float, float] = (0.15, 0.35)
    scoop_depth_mm: tuple[float, float] = (0.0, 4.0)
    fbm_relief: tuple[float, float] = (0.015, 0.035)
    flat_subdivisions: tuple[int, int] = (0, 1)
    axis_ratio_c_bounds: tuple[float, float] = (0.45, 0.8)
    worley_cells: tuple[int, int] = (10, 18)
    scoop_count: tuple[int, int] = (1, 2)
    scoop_radius_mm: tuple[float, float] = (4.0, 6.0)
    #: Parameters every rock of the preset shares (RockParams field -> value).
    fixed: dict = field(default_factory=dict)
    #: Design factor -> its quantile function, in place of the default curve
    #: (``u^2``, log-uniform or linear, see above): an exponent ``e`` maps
    #: ``u ** e`` onto the range; a tuple of ``(u, f)`` knots maps ``u`` to the
    #: fraction ``f`` of the range by linear interpolation (a designed distribution).
    curves: dict = field(default_factory=dict)

    def params_at(self, u, rng: np.random.Generator):
        """:class:`RockParams` at design point ``u`` (one value in [0, 1] per factor).

        ``rng`` draws the non-design parameters (Worley cells, scoop count and
        radius).
        """
        u = np.asarray(u, dtype=float)
        if u.shape != (len(DESIGN_FACTORS),) or not np.all((u >= 0) & (u <= 1)):
            raise InputError(f"a design point needs {len(DESIGN_FACTORS)} coordinates in [0, 1]")
        values = {}
        for name, ui in zip(DESIGN_FACTORS, u, strict=True):
            bounds = getattr(self, name)
            if name in self.curves:
                values[name] = _on_range(bounds, _curve(self.curves[name], ui))
            elif name in SQUARED_FACTORS:
                values[name] = _on_range(bounds, ui**2)
            elif name in GEOMETRIC_FACTORS:
                values[name] = float(bounds[0] * (bounds[1] / bounds[0]) ** ui)
            else:
                values[name] = _on_range(bounds, ui)
        values["worley_cells"] = _on_range(self.worley_cells, rng.random())
        values["scoop_count"] = _on_range(self.scoop_count, rng.random())
        values["scoop_radius_mm"] = _on_range(self.scoop_radius_mm, rng.random())
        from shapematters.descriptors.generator import RockParams

        b, c = axis_ratios(values.pop("moment_ratio"), values.pop("flatness"),
                           self.axis_ratio_c_bounds)
        return RockParams(axis_ratio_b=b, axis_ratio_c=c, **{**values, **self.fixed})

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def _curve(spec, u: float) -> float:
    """``u`` through a preset's curve: an exponent, or ``(u, fraction)`` knots."""
    if isinstance(spec, int | float):
        return float(u ** spec)
    knots = np.asarray(spec, dtype=float)
    return float(np.interp(u, knots[:, 0], knots[:, 1]))


def _quantile_knots(bounds, points) -> tuple[tuple[float, float], ...]:
    """``(u, value)`` points of a quantile curve as the ``(u, fraction of bounds)``
    knots :func:`_curve` takes."""
    start, end = bounds
    return tuple((float(u), (float(v) - start) / (end - start)) for u, v in points)


def _on_range(bounds, u: float):
    """Map ``u`` in [0, 1] onto ``bounds = (at 0, at 1)``: linear, or equal bins for ints."""
    start, end = bounds
    if isinstance(start, int) and isinstance(end, int):
        step = 1 if end >= start else -1
        bins = abs(end - start) + 1
        return int(start + step * min(bins - 1, int(np.floor(u * bins))))
    return float(start + u * (end - start))


PRESETS: dict[str, RockPreset] = {
    preset.name: preset
    for preset in (
        RockPreset(
            name="paper",
            description="the library's designed experiment: reproduces the mean, spread and "
            "range of the paper's Table 1 (a near-sphere, compact to rod- and disc-like rocks, "
            "smooth to deeply pitted)",
            skew=(0.0, 0.35),
            moment_ratio=(1.08, 3.54),
            flatness=(0.15, 1.0),
            cage_jitter=(0.02, 0.08),
            worley_relief=(0.0, 0.35),
            scoop_depth_mm=(0.0, 13.0),
            fbm_relief=(0.002, 0.035),
            flat_subdivisions=(0, 1),
            axis_ratio_c_bounds=(0.40, 0.94),
            worley_cells=(6, 20),
            scoop_count=(1, 3),
            scoop_radius_mm=(3.5, 5.0),
            # I3/I1 on a designed quantile curve (paper 1.89 +- 0.51, 1.22-3.54, a long
            # right tail): the design's lowest level (the smooth convex rock_011) a
            # near-sphere at 1.08, so that Sq about the least-squares sphere reaches the
            # paper's range from near 0; the next at 1.40, half the rocks below 1.80, the
            # last but one at 2.38 and the last at the paper's 3.54.  Scoops linear in u
            # (mean depth half the range).  Chosen on seed 7 against Table 1:
            # benchmarks/results/table1_library.md.
            curves={"moment_ratio": _quantile_knots((1.08, 3.54), (
                (0.0, 1.08), (1 / 17, 1.40), (0.5, 1.80), (16 / 17, 2.38), (1.0, 3.54))),
                "scoop_depth_mm": 1.0},
        ),
        RockPreset(
            name="default",
            description="like Blender's Default rock (deform 5, rough 2.5): moderately "
            "ridged and pitted, moderately rough",
            skew=(0.0, 0.2),
            moment_ratio=(1.3, 2.2),
            flatness=(0.0, 0.8),
            cage_jitter=(0.05, 0.15),
            worley_relief=(0.1, 0.3),
            scoop_depth_mm=(0.0, 6.0),
            fbm_relief=(0.01, 0.03),
            flat_subdivisions=(0, 1),
            axis_ratio_c_bounds=(0.45, 0.8),
            worley_cells=(8, 16),
            scoop_count=(1, 2),
            scoop_radius_mm=(4.0, 6.0),
        ),
        RockPreset(
            name="river_rock",
            description="like Blender's River Rock (deform 3, rough 2): rounded, smooth, "
            "shallow dimples",
            skew=(0.0, 0.1),
            moment_ratio=(1.25, 1.8),
            flatness=(0.0, 1.0),
            cage_jitter=(0.02, 0.08),
            worley_relief=(0.0, 0.08),
            scoop_depth_mm=(0.0, 1.5),
            fbm_relief=(0.002, 0.01),
            flat_subdivisions=(0, 0),
            axis_ratio_c_bounds=(0.45, 0.8),
            worley_cells=(8, 14),
            scoop_count=(1, 2),
            scoop_radius_mm=(6.0, 9.0),
            fixed={"smoothing_iterations": 6},
        ),
        RockPreset(
            name="asteroid",
            description="like Blender's Asteroid (deform 7.5, rough 3): compact, deeply "
            "cratered, rough",
            skew=(0.0, 0.2),
            moment_ratio=(1.25, 1.8),
            flatness=(0.0, 0.6),
            cage_jitter=(0.1, 0.2),
            worley_relief=(0.25, 0.5),
            scoop_depth_mm=(4.0, 12.0),
            fbm_relief=(0.025, 0.045),
            flat_subdivisions=(0, 1),
            axis_ratio_c_bounds=(0.55, 0.85),
            worley_cells=(8, 16),
            scoop_count=(2, 4),
            scoop_radius_mm=(3.5, 6.0),
        ),
        RockPreset(
            name="shard",
            description="elongated, flattened, angular chips (drill cuttings of a brittle "
            "rock)",
            skew=(0.1, 0.3),
            moment_ratio=(1.8, 3.6),
            flatness=(0.3, 1.0),
            cage_jitter=(0.1, 0.2),
            worley_relief=(0.1, 0.35),
            scoop_depth_mm=(0.0, 4.0),
            fbm_relief=(0.01, 0.03),
            flat_subdivisions=(1, 2),
            axis_ratio_c_bounds=(0.35, 0.6),
            worley_cells=(8, 16),
            scoop_count=(1, 2),
            scoop_radius_mm=(4.0, 6.0),
        ),
    )
}


def get_preset(name: str) -> RockPreset:
    try:
        return PRESETS[name]
    except KeyError:
        raise InputError(
            f"unknown preset {name!r}; choose one of {', '.join(sorted(PRESETS))}"
        ) from None
