"""Bootstrap uncertainty the paper does not report: intervals for R^2 and slopes,
and how often forward stepwise picks each descriptor when the 19 specimens are
resampled.

Case (pairs) resampling (Efron & Tibshirani 1993, ch. 9): each resample draws
n rows with replacement, keeping every specimen's descriptors and outputs
together, so the design is random as it is in the study.  Intervals are
percentile intervals of the bootstrap distribution; at n = 19 they are rough
(R^2 is biased upwards and bounded), which is the point: they show how much
the paper's single numbers could move.

Determinism: all resamples are drawn up front from
``numpy.random.default_rng(seed)`` as an (n_resamples, n) index array, so the
same seed gives the same indices and the same output, byte for byte.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

import numpy as np
import pandas as pd

from shapematters.analysis._validate import (
    as_frame,
    complete_rows,
    constant_columns,
    dropped_note,
    is_constant,
    join_notes,
    require_columns,
    require_response,
)
from shapematters.analysis.regression import adjusted_r2, design_matrix, fit_ols
from shapematters.analysis.results import BootstrapResult
from shapematters.analysis.status import Status
from shapematters.analysis.stepwise import DEFAULT_TOLERANCE, _check_options, forward_select_fast
from shapematters.errors import InputError


def bootstrap(
    df: pd.DataFrame,
    response: str,
    predictors: Sequence[str],
    *,
    candidates: Sequence[str] | None = None,
    n_resamples: int = 1000,
    seed: int | None = 0,
    confidence: float = 0.95,
    alpha_in: float = 0.05,
    tolerance: float = DEFAULT_TOLERANCE,
    nan_policy: str = "omit",
) -> BootstrapResult:
    """Case-resampling bootstrap of y ~ 1 + predictors (and of stepwise selection).

    Parameters
    ----------
    df : DataFrame
        specimens as rows.
    response : str
    predictors : list of str
        the model whose R^2, adjusted R^2 and coefficients get intervals
        (typically the stepwise selection; may be empty: y ~ 1).
    candidates : list of str, optional
        if given, forward stepwise selection (same rule as
        :func:`~shapematters.analysis.stepwise.stepwise`, via
        :func:`~shapematters.analysis.stepwise.forward_select_fast`) is rerun
        on every resample and selection frequencies are reported.
    n_resamples : int
    seed : int
        seed of the numpy Generator that draws the resamples.
    confidence : float
        level of the percentile intervals.
    alpha_in, tolerance : float
        stepwise options.
    nan_policy : {"omit", "raise"}
        rows incomplete in the response, predictors or candidates are
        omitted before resampling, or refused.

    Returns
    -------
    BootstrapResult
        status "undefined" when the full-sample model itself is undefined
        (constant response, n too small); resamples where a statistic is
        undefined are counted in ``intervals["n_valid"]``.
    """
    df = as_frame(df)
    response, predictors, cand = _check_inputs(
        df, response, predictors, candidates, n_resamples, seed, confidence, alpha_in, tolerance
    )
    used = list(dict.fromkeys([response, *predictors, *(cand or [])]))
    clean, dropped = complete_rows(df, used, nan_policy)
    y = clean[response].to_numpy()
    X = clean[predictors].to_numpy() if predictors else np.empty((y.size, 0))
    n_resamples = int(n_resamples)
    indices = draw_specimens(np.random.default_rng(seed), n_resamples, y.size)

    stat_names = ["r2", "adj_r2", "intercept", *[f"slope[{c}]" for c in predictors]]
    estimate = model_statistics(y, X, "statsmodels")
    dist = _resampled_statistics(y, X, indices)
    intervals = percentile_intervals(dist, estimate, stat_names, confidence)
    intervals.attrs["seed"] = seed
    status, message = _outcome(estimate, dist, dropped)
    selection = _selection_frequencies(y, clean, cand, indices, alpha_in, tolerance)
    return BootstrapResult(
        response=response,
        predictors=tuple(predictors),
        intervals=intervals,
        distribution=pd.DataFrame(dist, columns=stat_names),
        **selection,
        indices=indices,
        n_resamples=n_resamples,
        seed=seed,
        confidence=float(confidence),
        n=int(y.size),
        dropped=tuple(dropped),
        status=status,
        message=message,
    )


def _check_inputs(df, response, predictors, candidates, n_resamples, seed, confidence,
                  alpha_in, tolerance):
    """The response, predictor and candidate columns, after the option checks."""
    response = require_response(df, response)
    predictors = [] if len(predictors) == 0 else require_columns(df, predictors, "predictors")
    cand = None if candidates is None else require_columns(df, candidates, "candidates")
    if response in predictors or (cand and response in cand):
        raise InputError(f"the response {response!r} is also a predictor; remove it")
    if int(n_resamples) < 2:
        raise InputError(f"n_resamples must be >= 2, got {n_resamples}")
    if seed is None:
        raise InputError("the bootstrap needs a seed for reproducibility; pass seed=<int>")
    if not 0.0 < float(confidence) < 1.0:
        raise InputError(f"confidence must be in (0, 1), got {confidence}")
    _check_options(alpha_in, tolerance, None)
    return response, predictors, cand


def draw_specimens(rng: np.random.Generator, n_resamples: int, n: int) -> np.ndarray:
    """Case resampling of the specimens: (n_resamples, n) row indices drawn with replacement.

    Drawn up front, in one call of ``rng``, so a seed fixes every resample.
    """
    if not n:
        return np.empty((n_resamples, 0), int)
    return rng.integers(0, n, size=(n_resamples, n))


def _resampled_statistics(y: np.ndarray, X: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """:func:`model_statistics` (the lstsq engine) of every resample, one row each."""
    dist = np.full((len(indices), X.shape[1] + 3), np.nan)
    for b in range(len(indices)):
        idx = indices[b]
        dist[b] = model_statistics(y[idx], X[idx], "lstsq")
    return dist


def percentile_intervals(dist: np.ndarray, estimate: np.ndarray, names: Sequence[str],
                         confidence: float) -> pd.DataFrame:
    """Percentile interval, mean, SE and count of the finite resamples of each statistic.

    ``dist`` holds one row per resample and one column per statistic (NaN: undefined
    on that resample); ``attrs`` record the method, level and number of resamples.
    """
    lo_q, hi_q = (1.0 - confidence) / 2.0, (1.0 + confidence) / 2.0
    rows = []
    for j, name in enumerate(names):
        col = dist[:, j]
        valid = col[np.isfinite(col)]
        rows.append(
            {
                "statistic": name,
                "estimate": estimate[j],
                "mean": float(valid.mean()) if valid.size else np.nan,
                "se": float(valid.std(ddof=1)) if valid.size > 1 else np.nan,
                "lower": float(np.quantile(valid, lo_q)) if valid.size else np.nan,
                "upper": float(np.quantile(valid, hi_q)) if valid.size else np.nan,
                "n_valid": int(valid.size),
            }
        )
    intervals = pd.DataFrame(rows).set_index("statistic")
    intervals.attrs.update(
        {"method": "percentile", "confidence": float(confidence), "n_resamples": len(dist)}
    )
    return intervals


def _outcome(estimate: np.ndarray, dist: np.ndarray, dropped: tuple) -> tuple[Status, str]:
    """Status (undefined when the full-sample model is) and the notes on omitted data."""
    notes = [dropped_note(dropped)]
    n_resamples = dist.shape[0]
    n_invalid = int(n_resamples - np.isfinite(dist[:, 0]).sum())
    if n_invalid:
        notes.append(
            f"{n_invalid} of {n_resamples} resamples had a constant or collinear predictor "
            "and were left out of the intervals"
        )
    status = Status.OK if np.isfinite(estimate[0]) else Status.UNDEFINED
    if status != Status.OK:
        notes.insert(0, "the full-sample model is undefined (constant response or predictor, "
                        "or too few rows)")
    return status, join_notes(*notes)


def _selection_frequencies(y, clean, cand, indices, alpha_in, tolerance) -> dict:
    """Stepwise selection rerun on every resample: per-candidate shares and selected sets.

    Returns the BootstrapResult fields: the selection table (share selected, share entered
    first, in the full-sample selection) and its "selected" column, the table of selected
    sets with their counts and shares, and the share of resamples that select the full
    sample's set (None and NaN without candidates).
    """
    if not cand:
        return {"selection_frequency": None, "selection_table": None, "selected_sets": None,
                "full_sample_set_share": np.nan}
    n_resamples = len(indices)
    Xc = clean[cand].to_numpy()
    full = forward_select_fast(y, Xc, alpha_in, tolerance=tolerance)
    chosen = [forward_select_fast(y[idx], Xc[idx], alpha_in, tolerance=tolerance)
              for idx in indices]
    counts = np.zeros(len(cand))
    first = np.zeros(len(cand))
    for sel in chosen:
        counts[list(sel)] += 1
        if sel:
            first[sel[0]] += 1
    selection_table = pd.DataFrame(
        {
            "selected": counts / n_resamples,
            "entered_first": first / n_resamples,
            "in_full_sample": [j in full for j in range(len(cand))],
        },
        index=pd.Index(cand, name="candidate"),
    )
    keys = [" + ".join(cand[j] for j in sorted(sel)) for sel in chosen]
    tally = Counter(keys)
    selected_sets = pd.DataFrame(
        sorted(tally.items(), key=lambda kv: (-kv[1], kv[0])), columns=["set", "count"]
    )
    selected_sets["share"] = selected_sets["count"] / n_resamples
    full_key = " + ".join(cand[j] for j in sorted(full))
    return {"selection_frequency": selection_table["selected"].copy(),
            "selection_table": selection_table, "selected_sets": selected_sets,
            "full_sample_set_share": float(tally.get(full_key, 0) / n_resamples)}


def model_statistics(y: np.ndarray, X: np.ndarray, engine: str = "statsmodels") -> np.ndarray:
    """[R^2, adj R^2, intercept, slopes...] of y ~ 1 + X, NaN where undefined.

    Undefined: n < p + 2, a constant y or predictor, a rank-deficient design.
    ``engine="statsmodels"`` (the full-sample estimate) fits with statsmodels
    OLS; ``engine="lstsq"`` (the resamples, where statsmodels' ~0.2 ms of
    per-fit overhead would dominate) solves with scipy.linalg.lstsq and
    forms R^2 = 1 - RSS/TSS and adj R^2 = 1 - (1 - R^2)(n - 1)/(n - p - 1);
    the tests check the two agree.
    """
    from scipy import linalg

    n, p = X.shape
    out = np.full(p + 3, np.nan)
    if n < p + 2 or is_constant(y) or constant_columns(X).any():
        return out
    design = design_matrix(X)
    if engine == "statsmodels":
        if p > 1 and np.linalg.matrix_rank(design) < p + 1:
            return out
        res = fit_ols(y, X)
        out[0] = res.rsquared
        out[1] = res.rsquared_adj
        out[2:] = res.params
        return out
    coef, _, rank, _ = linalg.lstsq(design, y, check_finite=False)
    if rank < p + 1:
        return out
    resid = y - design @ coef
    yc = y - y.mean()
    r2 = 1.0 - float(resid @ resid) / float(yc @ yc)
    out[0] = r2
    out[1] = adjusted_r2(r2, n, p + 1)
    out[2:] = coef
    return out

