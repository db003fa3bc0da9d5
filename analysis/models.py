"""Linear, power-law and quadratic fits of one response on one predictor, compared by AICc.

This is the paper's nonlinearity assessment (section 4.2.3, Figure 8).  All
three models are fitted and scored on the response's own scale, so their
residual sums of squares are comparable:

* linear     y = b0 + b1 x              (statsmodels OLS, 2 coefficients)
* power law  y = a x^b                  (scipy curve_fit, non-linear least
  squares in y started from the log-log OLS line; 2 coefficients; needs
  x > 0 and y > 0)
* quadratic  y = b0 + b1 x + b2 x^2     (statsmodels OLS, 3 coefficients)

A log-log fit would minimise a different loss and its likelihood would not be
on the y scale (REFERENCE.md section 5); that is why the power law is fitted
in y.

AICc (Hurvich & Tsai 1989; Burnham & Anderson 2002, eq. 2.14), with the
Gaussian log-likelihood up to the constant n (1 + ln 2 pi), which is the same
for every model on the same rows and cancels in delta AICc:

    AICc = n ln(RSS/n) + 2K + 2K(K+1)/(n - K - 1)

``criterion="paper"`` (default) counts only the mean-function coefficients,
K = k_coef; this reproduces the paper's Figure 8 numbers.
``criterion="burnham-anderson"`` counts the error variance too, K = k_coef + 1,
as Burnham & Anderson prescribe for least squares.  Each returned table says
which convention it used (column ``criterion``).
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd

from shapematters.analysis._validate import (
    check_nan_policy,
    dropped_note,
    dropped_rows,
    is_constant,
    join_notes,
)
from shapematters.analysis.regression import adjusted_r2, design_matrix, fit_ols, is_exact_fit
from shapematters.analysis.results import ModelComparison, ModelFit
from shapematters.analysis.status import Status
from shapematters.errors import InputError

CRITERIA = ("paper", "burnham-anderson")
MODELS = ("linear", "power", "quadratic")
N_COEF = {"linear": 2, "power": 2, "quadratic": 3}

TABLE_COLUMNS = [
    "model",
    "n_coef",
    "k",
    "n",
    "rss",
    "r2",
    "adj_r2",
    "aicc",
    "delta_aicc",
    "akaike_weight",
    "selected",
    "status",
    "message",
    "criterion",
]


def _check_criterion(criterion: str) -> str:
    if criterion not in CRITERIA:
        raise InputError(
            f"unknown criterion {criterion!r}; use one of {', '.join(map(repr, CRITERIA))}"
        )
    return criterion


def parameter_count(n_coef: int, criterion: str = "paper") -> int:
    """K of AICc: ``n_coef`` ("paper") or ``n_coef + 1`` ("burnham-anderson", sigma counted)."""
    _check_criterion(criterion)
    return int(n_coef) + (1 if criterion == "burnham-anderson" else 0)


def aicc(rss: float, n: int, n_coef: int, criterion: str = "paper") -> float:
    """Small-sample Akaike criterion of a least-squares fit.

    AICc = n ln(RSS/n) + 2K + 2K(K+1)/(n - K - 1), K = parameter_count(n_coef, criterion).

    Returns NaN where AICc is undefined: n <= K + 1 (the correction term
    divides by zero or changes sign), RSS <= 0 (ln 0) or RSS not finite.
    """
    k = parameter_count(n_coef, criterion)
    n = int(n)
    rss = float(rss)
    if n <= k + 1 or not np.isfinite(rss) or rss <= 0.0:
        return float("nan")
    return float(n * np.log(rss / n) + 2 * k + 2 * k * (k + 1) / (n - k - 1))


def _as_vector(v, name: str) -> tuple[np.ndarray, str, list]:
    label = str(v.name) if isinstance(v, pd.Series) and v.name is not None else name
    index = list(v.index) if isinstance(v, pd.Series) else None
    arr = np.asarray(v, dtype=float)
    if arr.ndim != 1:
        raise InputError(f"{name} must be one-dimensional, got shape {arr.shape}")
    return arr, label, index


def _fit_polynomial(name: str, x: np.ndarray, y: np.ndarray) -> ModelFit:
    degree = N_COEF[name] - 1
    n_coef = N_COEF[name]
    design = np.column_stack([x**d for d in range(1, degree + 1)])
    empty = dict(name=name, params={}, n_coef=n_coef, rss=np.nan, r2=np.nan, adj_r2=np.nan,
                 result=None)
    distinct = np.unique(x).size
    if distinct < n_coef:
        return ModelFit(
            **empty, status=Status.UNDEFINED,
            message=f"{name} fit needs {n_coef} distinct x values, got {distinct}",
        )
    if np.linalg.matrix_rank(design_matrix(design)) < n_coef:
        return ModelFit(**empty, status=Status.UNDEFINED,
                        message=f"{name} design is rank deficient")
    res = fit_ols(y, design)
    params = {f"b{i}": float(v) for i, v in enumerate(res.params)}
    return _scored(name, params, x, y, res, Status.OK, "")


def _scored(name, params, x, y, result, status, message) -> ModelFit:
    n_coef = N_COEF[name]
    n = x.size
    tmp = ModelFit(name=name, params=params, n_coef=n_coef, rss=np.nan, r2=np.nan,
                   adj_r2=np.nan, result=result, status=Status.OK, message="")
    resid = y - tmp.predict(x)
    rss = float(resid @ resid)
    tss = float(((y - y.mean()) ** 2).sum())
    r2 = 1.0 - rss / tss
    adj = adjusted_r2(r2, n, n_coef) if n > n_coef else np.nan
    return ModelFit(name=name, params=params, n_coef=n_coef, rss=rss, r2=r2, adj_r2=adj,
                    result=result, status=status, message=message)


def _fit_power(x: np.ndarray, y: np.ndarray, max_nfev: int | None) -> ModelFit:
    from scipy.optimize import OptimizeWarning, curve_fit

    empty = dict(name="power", params={}, n_coef=2, rss=np.nan, r2=np.nan, adj_r2=np.nan,
                 result=None)
    bad = [f"{label} <= 0 in {int((v <= 0).sum())} row(s)" for label, v in (("x", x), ("y", y))
           if (v <= 0).any()]
    if bad:
        return ModelFit(**empty, status=Status.UNDEFINED,
                        message="power law needs x > 0 and y > 0: " + ", ".join(bad))
    if is_constant(np.log(x)):
        return ModelFit(**empty, status=Status.UNDEFINED, message="power law needs varying x")
    # start from the log-log line: ln y = ln a + b ln x
    start = fit_ols(np.log(y), np.log(x)).params
    p0 = (float(np.exp(start[0])), float(start[1]))

    def power(xv, a, b):
        return a * np.power(xv, b)

    kwargs = {} if max_nfev is None else {"maxfev": int(max_nfev)}
    note = ""
    try:
        with warnings.catch_warnings(record=True) as caught, np.errstate(all="ignore"):
            warnings.simplefilter("always", OptimizeWarning)
            popt, pcov, info, mesg, ier = curve_fit(
                power, x, y, p0=p0, method="lm", full_output=True, **kwargs
            )
        if any(issubclass(w.category, OptimizeWarning) for w in caught):
            note = "power-law parameter covariance could not be estimated"
    except (RuntimeError, ValueError) as err:
        return ModelFit(**empty, status=Status.FAILED,
                        message=f"power-law fit did not converge: {str(err).splitlines()[0]}")
    if not np.all(np.isfinite(popt)):
        return ModelFit(**empty, status=Status.FAILED,
                        message="power-law fit did not converge: non-finite parameters")
    result = {"popt": popt, "pcov": pcov, "infodict": info, "mesg": mesg, "ier": ier,
              "p0": p0}
    fit = _scored("power", {"a": float(popt[0]), "b": float(popt[1])}, x, y, result,
                  Status.OK, note)
    if not np.isfinite(fit.rss):
        return ModelFit(**empty, status=Status.FAILED,
                        message="power-law fit did not converge: non-finite residuals")
    return fit


def compare_models(
    x,
    y,
    criterion: str = "paper",
    *,
    models: tuple[str, ...] = MODELS,
    nan_policy: str = "omit",
    confidence: float = 0.95,
    grid_points: int = 200,
    power_max_nfev: int | None = None,
) -> ModelComparison:
    """Fit linear, power-law and quadratic curves of y on x and compare them by AICc.

    Parameters
    ----------
    x, y : array-like or Series, shape (n,)
        predictor and response (Series names label the result).
    criterion : {"paper", "burnham-anderson"}
        how AICc counts parameters (module docstring).
    models : tuple of str
        subset of ("linear", "power", "quadratic").
    nan_policy : {"omit", "raise"}
        rows where x or y is NaN/inf are omitted (and counted) or refused.
    confidence : float
        level of the linear fit's confidence band.
    grid_points : int
        x values (spanning the data) at which ``curves`` and ``band`` are given.
    power_max_nfev : int, optional
        cap on function evaluations of the power-law fit (scipy's default
        otherwise; exposed so the non-convergence path can be tested).

    Returns
    -------
    ModelComparison
        ``table`` (one row per model, selected = smallest AICc),
        ``fits``, ``band`` and ``curves``.  A model whose fit or AICc is
        undefined keeps its row with status "undefined" (e.g. n <= K + 1,
        non-positive data for the power law) or "failed" (no convergence) and
        takes no part in the selection.
    """
    _check_options(criterion, nan_policy, models, confidence, grid_points)
    x_arr, x_name, x_index = _as_vector(x, "x")
    y_arr, y_name, _ = _as_vector(y, "y")
    if x_arr.size != y_arr.size:
        raise InputError(f"x has {x_arr.size} values but y has {y_arr.size}; pair them row by row")
    finite = np.isfinite(x_arr) & np.isfinite(y_arr)
    labels = x_index if x_index is not None else list(range(x_arr.size))
    dropped = dropped_rows(labels, finite, nan_policy, "x or y")
    x_arr, y_arr = x_arr[finite], y_arr[finite]
    n = int(x_arr.size)

    fits = {name: _fit_model(name, x_arr, y_arr, power_max_nfev) for name in models}
    table = aicc_table(fits, y_arr, criterion)
    selected = next((str(r.model) for r in table.itertuples() if r.selected), None)
    grid = (
        np.linspace(x_arr.min(), x_arr.max(), int(grid_points)) if n else np.empty(0)
    )
    curves = pd.DataFrame({"x": grid, **{name: fit.predict(grid) for name, fit in fits.items()}})
    band = _linear_band(fits.get("linear"), grid, confidence, n)
    status, message = _outcome(table, selected, dropped_note(dropped))
    return ModelComparison(
        table=table,
        fits=fits,
        selected=selected,
        band=band,
        curves=curves,
        criterion=criterion,
        confidence=float(confidence),
        x=x_arr,
        y=y_arr,
        x_name=x_name,
        y_name=y_name,
        dropped=dropped,
        status=status,
        message=message,
    )


def _check_options(criterion, nan_policy, models, confidence, grid_points) -> None:
    _check_criterion(criterion)
    check_nan_policy(nan_policy)
    unknown = [m for m in models if m not in MODELS]
    if unknown or not models:
        raise InputError(f"unknown model(s) {unknown}; choose from {', '.join(MODELS)}")
    if not 0.0 < float(confidence) < 1.0:
        raise InputError(f"confidence must be in (0, 1), got {confidence}")
    if int(grid_points) < 2:
        raise InputError(f"grid_points must be >= 2, got {grid_points}")


def _fit_model(name: str, x: np.ndarray, y: np.ndarray, power_max_nfev: int | None) -> ModelFit:
    """One model's fit, or its undefined fit when the data cannot determine it."""
    n = int(x.size)
    empty = dict(name=name, params={}, n_coef=N_COEF[name], rss=np.nan, r2=np.nan,
                 adj_r2=np.nan, result=None)
    if n < 2 or is_constant(y):
        why = f"n = {n} rows" if n < 2 else "y is constant: R2 and the fit are undefined"
        return ModelFit(**empty, status=Status.UNDEFINED, message=why)
    if is_constant(x):
        return ModelFit(**empty, status=Status.UNDEFINED,
                        message="x is constant: no slope can be fitted")
    if name == "power":
        return _fit_power(x, y, power_max_nfev)
    return _fit_polynomial(name, x, y)


def aicc_table(fits: dict[str, ModelFit], y: np.ndarray, criterion: str = "paper"
               ) -> pd.DataFrame:
    """The AICc table of fits of the same rows ``y``: one row per model (TABLE_COLUMNS).

    A fit whose AICc is undefined (n <= K + 1, an exact fit) gets status "undefined" and
    no score; delta AICc and Akaike weights are taken over the defined scores, and
    ``selected`` marks the smallest (none when no score is defined).
    """
    n = int(y.size)
    rows = []
    tss = float(((y - y.mean()) ** 2).sum()) if n else 0.0
    for name, fit in fits.items():
        k = parameter_count(fit.n_coef, criterion)
        # RSS at round-off level is an exact fit: ln RSS would be an artefact, not a score
        exact = fit.ok and is_exact_fit(fit.rss, tss)
        value = aicc(fit.rss, n, fit.n_coef, criterion) if fit.ok and not exact else np.nan
        status, message = fit.status, fit.message
        if fit.ok and not np.isfinite(value):
            status = Status.UNDEFINED
            why = (
                f"AICc needs n > K + 1 = {k + 1}, got n = {n}"
                if n <= k + 1
                else "perfect fit (RSS = 0): ln RSS = -inf"
            )
            message = join_notes(why, message)
        rows.append(
            {"model": name, "n_coef": fit.n_coef, "k": k, "n": n, "rss": fit.rss, "r2": fit.r2,
             "adj_r2": fit.adj_r2, "aicc": value, "status": status.value, "message": message,
             "criterion": criterion}
        )
    table = _akaike_weights(pd.DataFrame(rows))[TABLE_COLUMNS]
    table.attrs["criterion"] = criterion
    return table


def _akaike_weights(table: pd.DataFrame) -> pd.DataFrame:
    """Add delta AICc, Akaike weights and the selected model (smallest AICc) to ``table``."""
    defined = np.isfinite(table["aicc"].to_numpy())
    if defined.any():
        best = float(table.loc[defined, "aicc"].min())
        table["delta_aicc"] = table["aicc"] - best
        rel = np.exp(-0.5 * table["delta_aicc"].to_numpy())
        table["akaike_weight"] = np.where(defined, rel / np.nansum(rel), np.nan)
        selected = str(table.loc[table["aicc"] == best, "model"].iloc[0])
    else:
        table["delta_aicc"] = np.nan
        table["akaike_weight"] = np.nan
        selected = None
    table["selected"] = table["model"] == selected
    return table


def _outcome(table: pd.DataFrame, selected: str | None, note: str) -> tuple[Status, str]:
    """The comparison's status and message: each model's problem, the omitted rows."""
    if selected is None:
        return Status.UNDEFINED, join_notes("no model has a defined AICc", note)
    problems = [f"{r.model}: {r.message}" for r in table.itertuples() if r.status != "ok"]
    return Status.OK, join_notes(*problems, note)


def _linear_band(fit: ModelFit | None, grid: np.ndarray, confidence: float, n: int):
    columns = ["x", "fit", "lower", "upper", "pred_lower", "pred_upper"]
    if fit is None or not fit.ok or n < 3:
        return pd.DataFrame({"x": grid, **{c: np.nan for c in columns[1:]}}, columns=columns)
    exog = design_matrix(grid)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        frame = fit.result.get_prediction(exog).summary_frame(alpha=1.0 - confidence)
    return pd.DataFrame(
        {
            "x": grid,
            "fit": frame["mean"].to_numpy(),
            "lower": frame["mean_ci_lower"].to_numpy(),
            "upper": frame["mean_ci_upper"].to_numpy(),
            "pred_lower": frame["obs_ci_lower"].to_numpy(),
            "pred_upper": frame["obs_ci_upper"].to_numpy(),
        },
        columns=columns,
    )
