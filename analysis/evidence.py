"""The data a claim of the paper is judged on, and the resampling that gives its uncertainty.

:class:`Evidence` holds a campaign's specimens: their shape descriptors (one value per
specimen) and their mechanical outputs, one value per specimen and *replicate* (a packing
seed: the same specimen packed again and run again; one replicate when the cube has no
``replicate`` dimension).  Every statistic a claim needs is computed twice:

* on the **full sample**, once per replicate (every specimen, that replicate's runs);
  "ours" is the median over replicates of a number, the most frequent answer of a
  choice, and the spread over replicates is reported beside it;
* on each of ``n_resamples`` **resamples**: n specimens drawn with replacement and, for
  each draw, one replicate drawn uniformly (its static and dynamic runs together).
  A resample is therefore the paper's design, one packing per specimen, repeated on
  another draw of specimens and packings: the 95 % percentile interval of a statistic
  over the resamples is "our uncertainty", and it covers both the choice of specimens
  (case resampling, Efron & Tibshirani 1993 ch. 9) and the packing seed (the second
  stage of a two-stage bootstrap, Davison & Hinkley 1997 section 3.8).  With a single
  replicate it is exactly the case resampling of :func:`~shapematters.analysis.bootstrap`
  with the same seed (the specimen draws come first from the same generator).

Every draw is made up front from ``numpy.random.default_rng(seed)``: same seed, same
resamples, same numbers.  Statistics are cached by name, so the claims that share one
(the stepwise model behind four Table 2 claims) compute it once.

Rows where a value is missing (a run that failed) are left out of each statistic that
needs them (complete cases, as :func:`~shapematters.analysis.stepwise.stepwise` does).
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from shapematters.analysis.bootstrap import draw_specimens
from shapematters.analysis.stepwise import forward_select_fast
from shapematters.errors import InputError

#: Fewest valid resamples for an interval: below it the interval is undefined.
MIN_VALID_RESAMPLES = 20


@dataclasses.dataclass(frozen=True)
class Rows:
    """Which rows a statistic sees: specimen positions and, per row, the replicate."""

    specimen: np.ndarray
    replicate: np.ndarray
    full: bool = False


@dataclasses.dataclass(frozen=True)
class Estimate:
    """A statistic on the full sample (per replicate) and on every resample.

    Values are numbers (NaN where undefined) or other objects (a selected set, a model
    name; None where undefined).
    """

    replicates: np.ndarray
    resamples: np.ndarray
    confidence: float

    def map(self, f: Callable[[Any], Any]) -> Estimate:
        """The estimate of ``f(statistic)`` (undefined values stay undefined)."""
        def apply(values):
            return _array([None if _undefined(v) else f(v) for v in values])
        return Estimate(apply(self.replicates), apply(self.resamples), self.confidence)

    @property
    def value(self) -> float:
        """Median over replicates of the full-sample value (NaN when none is defined)."""
        v = np.asarray(self.replicates, dtype=float)
        v = v[np.isfinite(v)]
        return float(np.median(v)) if v.size else float("nan")

    @property
    def replicate_range(self) -> tuple[float, float]:
        v = np.asarray(self.replicates, dtype=float)
        v = v[np.isfinite(v)]
        return (float(v.min()), float(v.max())) if v.size else (float("nan"), float("nan"))

    @property
    def n_replicates(self) -> int:
        return len(self.replicates)

    @property
    def n_valid(self) -> int:
        v = np.asarray(self.resamples, dtype=float)
        return int(np.isfinite(v).sum())

    @property
    def interval(self) -> tuple[float, float]:
        """Percentile interval at ``confidence`` over the valid resamples (NaN if too few)."""
        v = np.asarray(self.resamples, dtype=float)
        v = v[np.isfinite(v)]
        if v.size < MIN_VALID_RESAMPLES:
            return float("nan"), float("nan")
        lo, hi = (1.0 - self.confidence) / 2.0, (1.0 + self.confidence) / 2.0
        return float(np.quantile(v, lo)), float(np.quantile(v, hi))

    def share(self, predicate: Callable[[Any], bool]) -> float:
        """Share of all resamples where ``predicate(value)`` holds (undefined ones count no)."""
        if not len(self.resamples):
            return float("nan")
        return float(np.mean([v is not None and bool(predicate(v)) for v in self.resamples]))

    def modal(self) -> Any:
        """The most frequent full-sample value over replicates (ties: the earliest)."""
        values = [v for v in self.replicates if v is not None]
        if not values:
            return None
        counts = Counter(values)
        best = max(counts.values())
        return next(v for v in values if counts[v] == best)


class Evidence:
    """Specimens, their descriptors and outputs, the analysis settings and the resamples.

    Parameters
    ----------
    descriptors : DataFrame
        specimens as rows, descriptor keys as columns.
    outputs : mapping column -> array (n_specimens, n_replicates) or (n_specimens,)
        e.g. ``peak_force_kN_static``; NaN where a run is missing.
    candidates : list of str
        the descriptors the stepwise models and the dominant-predictor claims may use
        (the paper's seven, or our screen's survivors: :mod:`~shapematters.analysis.settings`).
    label : str
        a name for tables (the engine, the descriptor set).
    """

    def __init__(self, descriptors: pd.DataFrame, outputs: Mapping[str, np.ndarray], *,
                 candidates: Sequence[str], label: str = "", n_resamples: int = 1000,
                 seed: int = 0, confidence: float = 0.95, alpha_in: float = 0.05,
                 criterion: str = "paper", screen_threshold: float = 0.85,
                 descriptor_set: str = "screen") -> None:
        if not isinstance(descriptors, pd.DataFrame) or descriptors.shape[0] < 3:
            raise InputError("evidence needs a descriptor table with at least 3 specimens")
        missing = [c for c in candidates if c not in descriptors.columns]
        if missing:
            raise InputError(f"candidate descriptor(s) {', '.join(missing)} are not in the "
                             "descriptor table")
        if int(n_resamples) < MIN_VALID_RESAMPLES:
            raise InputError(f"n_resamples must be >= {MIN_VALID_RESAMPLES}, got {n_resamples}")
        n = descriptors.shape[0]
        self.descriptors = descriptors.astype(float)
        self._x = {c: self.descriptors[c].to_numpy() for c in self.descriptors.columns}
        self.specimens = [str(s) for s in descriptors.index]
        self.outputs: dict[str, np.ndarray] = {}
        for column, values in outputs.items():
            array = np.asarray(values, dtype=float)
            array = array[:, None] if array.ndim == 1 else array
            if array.ndim != 2 or array.shape[0] != n:
                raise InputError(f"output {column!r} must have one row per specimen ({n}), "
                                 f"got shape {np.shape(values)}")
            self.outputs[column] = array
        replicates = {a.shape[1] for a in self.outputs.values()} or {1}
        if len(replicates) != 1:
            raise InputError("every output needs the same number of replicates, got "
                             f"{sorted(replicates)}")
        self.n_replicates = replicates.pop()
        self.candidates = tuple(candidates)
        self.label = label
        self.n_resamples = int(n_resamples)
        self.seed = int(seed)
        self.confidence = float(confidence)
        self.alpha_in = float(alpha_in)
        self.criterion = criterion
        self.screen_threshold = float(screen_threshold)
        self.descriptor_set = descriptor_set
        rng = np.random.default_rng(self.seed)
        self._draw_specimen = draw_specimens(rng, self.n_resamples, n)
        self._draw_replicate = rng.integers(0, self.n_replicates, size=(self.n_resamples, n))
        self._cache: dict[str, Estimate] = {}

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_table(cls, table: pd.DataFrame, outputs: Sequence[str] | None = None,
                   settings=None, **options) -> Evidence:
        """Evidence from a flat analysis table (one replicate): descriptor columns are those
        of the catalogue, outputs the ``{output}_{mode}`` columns (or ``outputs``)."""
        from shapematters.analysis.settings import PAPER
        from shapematters.descriptors.catalogue import BY_KEY

        settings = settings or PAPER
        keys = [c for c in table.columns if c in BY_KEY]
        outputs = list(outputs) if outputs is not None else \
            [c for c in table.columns if c not in BY_KEY]
        return cls(table[keys], {c: table[c].to_numpy(dtype=float) for c in outputs},
                   candidates=settings.candidates(table[keys]),
                   **{**_settings_options(settings), **options})

    @classmethod
    def from_cube(cls, cube, backend: str, settings=None, label: str | None = None,
                  **options) -> Evidence:
        """Evidence from a results cube: its descriptors, the four outputs of ``backend``
        per mode (``{output}_{mode}``, per replicate when the cube has a ``replicate``
        dimension), and two derived per-run values the failure claims read:
        ``failure_strain_{mode}`` (the axial strain at the F_f record: the first record of
        the history whose force reaches F_f) and ``tensile_share_{mode}`` (the share of
        the broken bonds that broke in tension)."""
        from shapematters import schema
        from shapematters.analysis.settings import PAPER

        settings = settings or PAPER
        held = [str(b) for b in cube["backend"].values]
        if backend not in held:
            raise InputError(f"backend {backend!r} is not in the cube; it holds "
                             f"{', '.join(held)}")
        specimens = pd.Index([str(s) for s in cube["specimen"].values], name="specimen")
        descriptors = pd.DataFrame({name.removeprefix("descriptor_"): cube[name].values
                                    for name in cube.data_vars
                                    if name.startswith("descriptor_")}, index=specimens)
        if descriptors.shape[1] == 0:
            raise InputError("the cube holds no shape descriptors; build it with the "
                             "descriptor table (`shapematters paper` does)")
        outputs = {}
        for mode in [str(m) for m in cube["mode"].values]:
            run = {"mode": mode, "backend": backend}
            for output, attr in schema.OUTPUT_ATTRIBUTES.items():
                outputs[f"{attr}_{mode}"] = _by_replicate(cube[output].sel(run))
            if "force" in cube and "strain" in cube:
                outputs[f"failure_strain_{mode}"] = _failure_strain(
                    _by_replicate(cube["force"].sel(run), "sample"),
                    _by_replicate(cube["strain"].sel(run), "sample"),
                    outputs[f"peak_force_kN_{mode}"])
            if "tensile_breaks" in cube and "bonds_broken" in cube:
                broken = _by_replicate(cube["bonds_broken"].sel(run))
                tensile = _by_replicate(cube["tensile_breaks"].sel(run))
                with np.errstate(invalid="ignore", divide="ignore"):
                    outputs[f"tensile_share_{mode}"] = np.where(broken > 0, tensile / broken,
                                                                np.nan)
        return cls(descriptors, outputs, candidates=settings.candidates(descriptors),
                   label=label if label is not None else backend,
                   **{**_settings_options(settings), **options})

    def with_candidates(self, candidates: Sequence[str], descriptor_set: str,
                        label: str | None = None) -> Evidence:
        """The same specimens, resamples and cached statistics with another candidate set
        (the paper's seven against our screen's survivors): only the statistics that
        depend on the candidates are computed again."""
        other = object.__new__(Evidence)
        other.__dict__.update(self.__dict__)
        missing = [c for c in candidates if c not in self.descriptors.columns]
        if missing:
            raise InputError(f"candidate descriptor(s) {', '.join(missing)} are not in the "
                             "descriptor table")
        other.candidates = tuple(candidates)
        other.descriptor_set = descriptor_set
        other.label = label if label is not None else self.label
        return other  # shares self._cache: candidate-dependent names carry the candidates

    @property
    def _candidate_key(self) -> str:
        return ",".join(self.candidates)

    # ------------------------------------------------------------------ rows
    @property
    def n_specimens(self) -> int:
        return len(self.specimens)

    def has(self, *columns: str) -> bool:
        """True when every column is an output or descriptor with at least 3 finite values."""
        for c in columns:
            values = self.outputs.get(c) if c in self.outputs else \
                self.descriptors[c].to_numpy() if c in self.descriptors.columns else None
            if values is None or np.isfinite(values).sum() < 3:
                return False
        return True

    def x(self, rows: Rows, key: str) -> np.ndarray:
        return self._x[key][rows.specimen]

    def y(self, rows: Rows, column: str) -> np.ndarray:
        return self.outputs[column][rows.specimen, rows.replicate]

    def full_rows(self, replicate: int = 0) -> Rows:
        n = self.n_specimens
        return Rows(np.arange(n), np.full(n, replicate), full=True)

    def resample_rows(self, b: int) -> Rows:
        return Rows(self._draw_specimen[b], self._draw_replicate[b])

    # ------------------------------------------------------------------ estimates
    def estimate(self, name: str, statistic: Callable[[Evidence, Rows], Any],
                 replicates: bool = True, n_resamples: int | None = None) -> Estimate:
        """``statistic(self, rows)`` on the full sample and every resample (cached by name).

        ``replicates=False``: a statistic of the descriptors alone, computed once on the
        full sample (the packing seed does not change a shape).  ``n_resamples``: use only
        the first so many resamples (a slow statistic whose interval needs no more).
        """
        if name not in self._cache:
            full_reps = range(self.n_replicates) if replicates else range(1)
            full = [statistic(self, self.full_rows(r)) for r in full_reps]
            count = self.n_resamples if n_resamples is None else min(n_resamples,
                                                                     self.n_resamples)
            resampled = [statistic(self, self.resample_rows(b)) for b in range(count)]
            self._cache[name] = Estimate(_array(full), _array(resampled), self.confidence)
        return self._cache[name]

    def stepwise(self, column: str) -> Estimate:
        """Forward stepwise selection of ``column`` on the candidates (the paper's rule,
        :func:`~shapematters.analysis.stepwise.forward_select_fast`) on complete cases:
        {"selected"}, and on the full sample also the final model's :func:`ols_summary`."""
        return self.estimate(f"stepwise:{column}:{self._candidate_key}",
                             lambda ev, rows: ev._stepwise(rows, column))

    def _stepwise(self, rows: Rows, column: str) -> dict | None:
        if not self.candidates:
            return None
        y = self.y(rows, column)
        X = np.column_stack([self.x(rows, c) for c in self.candidates])
        keep = np.isfinite(y) & np.isfinite(X).all(axis=1)
        if keep.sum() < 3:
            return None
        y, X = y[keep], X[keep]
        chosen = forward_select_fast(y, X, self.alpha_in)
        names = tuple(self.candidates[j] for j in chosen)
        if not rows.full:  # the resamples need the choice only (the claims refit models)
            return {"selected": names}
        return {"selected": names, **ols_summary(y, X[:, list(chosen)], rows.specimen[keep])}

    def model(self, column: str, predictors: Sequence[str]) -> Estimate:
        """The fixed model ``column ~ 1 + predictors`` on complete cases: its
        :func:`ols_summary` (None where undefined)."""
        predictors = tuple(predictors)

        def fit(ev, rows):
            y = ev.y(rows, column)
            X = np.column_stack([ev.x(rows, c) for c in predictors]) if predictors else \
                np.empty((y.size, 0))
            keep = np.isfinite(y) & np.isfinite(X).all(axis=1)
            if keep.sum() < len(predictors) + 2:
                return None
            summary = ols_summary(y[keep], X[keep], rows.specimen[keep])
            return summary if np.isfinite(summary["r2"]) else None

        return self.estimate(f"model:{column}:{','.join(predictors)}", fit)

    def simple_fit(self, column: str, predictor: str) -> Estimate:
        """y ~ 1 + x: {"r2", "slope", "n"} (None where undefined)."""
        def fit(ev, rows):
            r2, slope, n = simple_regressions(ev.y(rows, column), ev.x(rows, predictor)[:, None])
            return {"r2": float(r2[0]), "slope": float(slope[0]), "n": int(n[0])} \
                if np.isfinite(r2[0]) else None
        return self.estimate(f"simple:{column}:{predictor}", fit)

    def dominant(self, column: str) -> Estimate:
        """The candidate with the largest simple-regression R2 of ``column`` (Figure 7)."""
        def best(ev, rows):
            X = np.column_stack([ev.x(rows, c) for c in ev.candidates])
            r2 = simple_regressions(ev.y(rows, column), X)[0]
            return ev.candidates[int(np.nanargmax(r2))] if np.isfinite(r2).any() else None
        return self.estimate(f"dominant:{column}:{self._candidate_key}", best)

    def model_choice(self, column: str, predictor: str) -> Estimate:
        """Linear, power and quadratic fits of ``column`` on ``predictor`` by AICc (Figure 8):
        {"aicc": {model: value}, "selected": model}."""
        def choose(ev, rows):
            y, x = ev.y(rows, column), ev.x(rows, predictor)
            keep = np.isfinite(y) & np.isfinite(x)
            return aicc_models(x[keep], y[keep], ev.criterion)
        return self.estimate(f"aicc:{column}:{predictor}", choose)

    def correlation(self, a: str, b: str) -> Estimate:
        """Pearson r of two descriptors."""
        def r(ev, rows):
            xa, xb = ev.x(rows, a), ev.x(rows, b)
            keep = np.isfinite(xa) & np.isfinite(xb)
            if keep.sum() < 3 or np.ptp(xa[keep]) == 0 or np.ptp(xb[keep]) == 0:
                return float("nan")
            return float(np.corrcoef(xa[keep], xb[keep])[0, 1])
        return self.estimate(f"r:{a}:{b}", r, replicates=False)


def _undefined(value) -> bool:
    return value is None or (isinstance(value, float) and not np.isfinite(value))


def _array(values: list) -> np.ndarray:
    """Numbers as a float array (None -> NaN), anything else as an object array."""
    defined = [v for v in values if v is not None]
    if all(isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool)
           for v in defined):
        return np.array([np.nan if v is None else v for v in values], dtype=float)
    out = np.empty(len(values), dtype=object)
    out[:] = values
    return out


def _by_replicate(da, *trailing: str) -> np.ndarray:
    """Values of a cube variable as (specimen, replicate, *trailing) (one replicate if none)."""
    if "replicate" in da.dims:
        return da.transpose("specimen", "replicate", *trailing).values.astype(float)
    return da.transpose("specimen", *trailing).values.astype(float)[:, None]


def _failure_strain(force: np.ndarray, strain: np.ndarray, f_f: np.ndarray) -> np.ndarray:
    """Axial strain at the first record whose force reaches F_f, per (specimen, replicate)."""
    with np.errstate(invalid="ignore"):
        reached = force >= (f_f * (1.0 - 1e-9))[..., None]
    first = np.argmax(reached, axis=-1)
    out = np.take_along_axis(strain, first[..., None], axis=-1)[..., 0]
    return np.where(reached.any(axis=-1), out, np.nan)


def _settings_options(settings) -> dict:
    return {"n_resamples": settings.n_bootstrap, "seed": settings.seed,
            "alpha_in": settings.alpha_in, "criterion": settings.criterion,
            "screen_threshold": settings.screen_threshold,
            "descriptor_set": settings.descriptor_set}


def simple_regressions(y: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(R2, slope, n) of y ~ 1 + x for every column x of X, on the rows where both are
    finite: R2 = r^2 and slope = cov(x, y) / var(x) (the OLS identities of one predictor;
    :func:`~shapematters.analysis.regression.simple_regressions` fits the same with
    statsmodels, a test checks they agree).  NaN where x or y is constant or n < 3."""
    y = np.asarray(y, dtype=float)
    X = np.asarray(X, dtype=float).reshape(y.size, -1)
    keep = np.isfinite(X) & np.isfinite(y)[:, None]
    n = keep.sum(axis=0)
    w = keep.astype(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        Xz, yz = np.where(keep, X, 0.0), np.where(keep, y[:, None], 0.0)
        mx, my = (Xz * w).sum(axis=0) / n, (yz * w).sum(axis=0) / n
        dx, dy = (Xz - mx) * w, (yz - my) * w
        sxx, syy, sxy = (dx * dx).sum(axis=0), (dy * dy).sum(axis=0), (dx * dy).sum(axis=0)
        scale = np.maximum(np.abs(mx), 1.0) ** 2 * n
        ok = (n >= 3) & (sxx > 1e-24 * scale) & (syy > 1e-24 * np.maximum(my**2, 1.0) * n)
        r2 = np.where(ok, sxy * sxy / (sxx * syy), np.nan)
        slope = np.where(ok, sxy / sxx, np.nan)
    return r2, slope, n


def ols_summary(y: np.ndarray, X: np.ndarray, groups: np.ndarray | None = None) -> dict:
    """The OLS model y ~ 1 + X: R2, adjusted R2 (0 for y ~ 1), coefficients (intercept
    first), n, and the leave-one-specimen-out RMSE over the population SD of y
    (``loo_over_sd``, :func:`grouped_loo_rmse`; NaN without ``groups``).  R2 and the
    coefficients are NaN when a predictor is constant or the design is rank deficient
    (as :func:`~shapematters.analysis.bootstrap.model_statistics`, which a test compares)."""
    y = np.asarray(y, dtype=float)
    X = np.asarray(X, dtype=float).reshape(y.size, -1)
    n, k = X.shape
    sd = float(np.std(y))
    out = {"r2": float("nan"), "adj_r2": float("nan"), "coef": np.full(k + 1, np.nan),
           "n": int(n), "loo_over_sd": float("nan")}
    if n < k + 2 or sd == 0:
        return out
    if k == 0:
        out.update(r2=0.0, adj_r2=0.0, coef=np.array([y.mean()]))
    else:
        centre = X.mean(axis=0)
        D = np.column_stack([np.ones(n), X - centre])
        if np.any(np.ptp(X, axis=0) <= 1e-12 * np.maximum(np.abs(centre), 1.0)) or \
                np.linalg.cond(D.T @ D) > 1e12:
            return out
        beta = np.linalg.solve(D.T @ D, D.T @ y)
        r2 = 1.0 - float(((y - D @ beta) ** 2).sum()) / (sd * sd * n)
        coef = np.concatenate([[beta[0] - centre @ beta[1:]], beta[1:]])
        out.update(r2=r2, adj_r2=1.0 - (1.0 - r2) * (n - 1) / (n - k - 1), coef=coef)
    if groups is not None:
        out["loo_over_sd"] = grouped_loo_rmse(y, X, groups) / sd
    return out


def grouped_loo_rmse(y: np.ndarray, X: np.ndarray, groups: np.ndarray) -> float:
    """RMSE of y ~ 1 + X when each group of rows is predicted by the fit without it.

    On a bootstrap resample a specimen drawn twice would otherwise help predict itself;
    leaving out every copy (a group) keeps the prediction honest.  Without duplicates it
    is the ordinary leave-one-out RMSE (:func:`~shapematters.analysis.loo.loo_rmse`).  Each
    fit solves the normal equations of the rows left in, A_g = D'D - D_g'D_g (D = [1, X],
    centred); NaN when a fit is rank deficient.
    """
    y = np.asarray(y, dtype=float)
    X = np.asarray(X, dtype=float).reshape(y.size, -1)
    centred = X - X.mean(axis=0)
    D = np.column_stack([np.ones(y.size), centred])
    labels, group = np.unique(groups, return_inverse=True)
    if labels.size < 2:
        return float("nan")
    Z = np.zeros((y.size, labels.size))
    Z[np.arange(y.size), group] = 1.0
    A = D.T @ D - np.einsum("mg,mi,mj->gij", Z, D, D)
    b = D.T @ y - np.einsum("mg,mi,m->gi", Z, D, y)
    try:
        conditions = np.linalg.cond(A)
        if not np.all(conditions < 1e12):
            return float("nan")
        beta = np.linalg.solve(A, b[..., None])[..., 0]
    except np.linalg.LinAlgError:
        return float("nan")
    prediction = np.einsum("mi,mi->m", D, beta[group])
    return float(np.sqrt(np.mean((y - prediction) ** 2)))


def aicc_models(x: np.ndarray, y: np.ndarray, criterion: str = "paper") -> dict | None:
    """AICc of the linear, power-law and quadratic fits of y on x and the model it selects.

    The fits and AICc of :func:`~shapematters.analysis.models.compare_models` (least
    squares on the y scale; the power law by Levenberg-Marquardt from the log-log line),
    solved with ``scipy.linalg.lstsq`` instead of statsmodels, whose per-fit overhead
    would dominate a thousand resamples, and without the confidence band and curves the
    resamples do not need; a test checks both give the same AICc.  None when no AICc is
    defined.
    """
    import warnings

    from scipy import linalg
    from scipy.optimize import curve_fit

    from shapematters.analysis.models import N_COEF, aicc

    n = x.size
    if n < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return None
    tss = float(((y - y.mean()) ** 2).sum())
    rss = {}
    for name, degree in (("linear", 1), ("quadratic", 2)):
        design = np.vander(x, degree + 1, increasing=True)
        coef, _, rank, _ = linalg.lstsq(design, y, check_finite=False)
        rss[name] = float(((y - design @ coef) ** 2).sum()) if rank == degree + 1 else np.nan
    rss["power"] = np.nan
    if (x > 0).all() and (y > 0).all():
        design = np.column_stack([np.ones(n), np.log(x)])
        start, *_ = linalg.lstsq(design, np.log(y), check_finite=False)
        try:
            with warnings.catch_warnings(), np.errstate(all="ignore"):
                warnings.simplefilter("ignore")
                (a, b), _ = curve_fit(lambda v, a, b: a * np.power(v, b), x, y,
                                      p0=(float(np.exp(start[0])), float(start[1])),
                                      method="lm")
            rss["power"] = float(((y - a * np.power(x, b)) ** 2).sum())
        except (RuntimeError, ValueError):
            pass
    scores = {name: aicc(value, n, N_COEF[name], criterion)
              if np.isfinite(value) and value > 1e-24 * tss else float("nan")
              for name, value in rss.items()}
    scores = {name: scores[name] for name in ("linear", "power", "quadratic")}
    defined = {k: v for k, v in scores.items() if np.isfinite(v)}
    if not defined:
        return None
    best = min(defined.values())
    selected = next(k for k, v in defined.items() if v == best)
    return {"aicc": scores, "selected": selected}
