"""Simple linear regressions of every response on every predictor (the paper's Figure 7).

For each (response y, predictor x) pair the OLS fit y = b0 + b1 x is made with
statsmodels over the rows where both are finite (pairwise deletion, so a
specimen missing one output does not leave the others).  The p-value is the
two-sided t test of b1 = 0 (equal to the F test of the model and to the test
of Pearson's r).  Optionally a permutation p-value is added: the share of
random re-pairings of x and y whose |r| is at least the observed one
(scipy.stats.pearsonr with PermutationMethod), which does not lean on normal
errors, a worry at n = 19.
"""

from __future__ import annotations

import warnings
import zlib
from collections.abc import Sequence

import numpy as np
import pandas as pd

from shapematters.analysis._validate import (
    as_frame,
    check_nan_policy,
    complete_rows,
    dropped_note,
    is_constant,
    join_notes,
    require_columns,
)
from shapematters.analysis.status import Status
from shapematters.errors import InputError

#: RSS at or below this share of the total sum of squares is an exact fit: the
#: t values divide by zero and ln RSS is round-off, so callers state the case instead.
EXACT_FIT_SHARE = 1e-24

#: Significance-star thresholds of the paper's Figure 7, strictest first.
STAR_LEVELS = ((0.001, "***"), (0.01, "**"), (0.05, "*"))

SIMPLE_REGRESSION_COLUMNS = [
    "response",
    "predictor",
    "n",
    "n_dropped",
    "slope",
    "slope_se",
    "intercept",
    "intercept_se",
    "r",
    "r2",
    "adj_r2",
    "pvalue",
    "stars",
    "pvalue_permutation",
    "status",
    "message",
]


def significance_stars(pvalue: float) -> str:
    """'***' if p < 0.001, '**' if p < 0.01, '*' if p < 0.05, else '' (also for NaN)."""
    if pvalue is None or not np.isfinite(pvalue):
        return ""
    for level, stars in STAR_LEVELS:
        if pvalue < level:
            return stars
    return ""


def is_exact_fit(rss, tss):
    """True where a residual sum of squares is round-off of the total (an exact fit)."""
    return rss <= EXACT_FIT_SHARE * tss


def design_matrix(X: np.ndarray) -> np.ndarray:
    """[1, X]: the design of y ~ 1 + X (X of shape (n, p), p may be 0)."""
    return np.column_stack([np.ones(len(X)), X])


def adjusted_r2(r2: float, n: int, n_coef: int) -> float:
    """1 - (1 - R^2)(n - 1)/(n - n_coef), n_coef counting the intercept."""
    return 1.0 - (1.0 - r2) * (n - 1) / (n - n_coef)


def fit_ols(y: np.ndarray, X: np.ndarray, names: Sequence[str] | None = None):
    """statsmodels OLS of y on [1, X]; returns the results wrapper.

    ``X`` may have zero columns (intercept-only model).  Warnings that
    statsmodels raises for degenerate but legal fits (a perfect fit makes
    the standard errors 0 and the t values infinite) are silenced here: the
    callers detect those cases and state them.
    """
    from statsmodels.regression.linear_model import OLS

    y = np.asarray(y, dtype=float)
    X = np.asarray(X, dtype=float).reshape(y.size, -1)
    exog = design_matrix(X)
    if names is not None:
        exog = pd.DataFrame(exog, columns=["const", *names])
    with warnings.catch_warnings(), np.errstate(divide="ignore", invalid="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        result = OLS(y, exog, hasconst=True).fit()
        # touch the cached statistics inside the guard
        _ = result.pvalues, result.rsquared_adj, result.bse
    return result


def _pair_rng_seed(seed: int, response: str, predictor: str) -> list[int]:
    """Seed of one pair's permutation stream: stable across runs and list orders."""
    return [int(seed), zlib.crc32(response.encode()), zlib.crc32(predictor.encode())]


def simple_regressions(
    df: pd.DataFrame,
    responses: str | Sequence[str],
    predictors: str | Sequence[str],
    *,
    nan_policy: str = "omit",
    n_permutations: int = 0,
    seed: int | None = 0,
) -> pd.DataFrame:
    """Every response-predictor OLS fit y = b0 + b1 x, as a tidy table.

    Parameters
    ----------
    df : DataFrame
        specimens as rows.
    responses, predictors : column name or list of names
    nan_policy : {"omit", "raise"}
        "omit" drops, pair by pair, the rows where x or y is NaN/inf and
        counts them in ``n_dropped``; "raise" refuses any such row.
    n_permutations : int
        if > 0, add ``pvalue_permutation`` from that many random re-pairings
        (two-sided, |r|).  Each pair has its own stream seeded by ``seed`` and
        the two column names, so a pair's value does not depend on which
        other pairs are in the table.
    seed : int
        seed of the permutation streams (numpy Generator).

    Returns
    -------
    DataFrame with one row per pair, in ``responses`` x ``predictors`` order:
    response, predictor, n, n_dropped, slope b1, slope_se, intercept b0,
    intercept_se, r = sign(b1) sqrt(R^2), r2, adj_r2 = 1 - (1-R^2)(n-1)/(n-2),
    pvalue (t test of b1 = 0, n - 2 df), stars, pvalue_permutation (NaN if
    not requested), status, message.  A pair whose statistics are undefined
    (n < 3, constant x, constant y) has status "undefined" and NaN values.
    ``attrs`` records nan_policy, n_permutations, seed and the star levels.
    """
    df = as_frame(df)
    check_nan_policy(nan_policy)
    responses = require_columns(df, responses, "responses")
    predictors = require_columns(df, predictors, "predictors")
    if int(n_permutations) < 0:
        raise InputError(f"n_permutations must be >= 0, got {n_permutations}")
    if n_permutations and seed is None:
        raise InputError("permutation p-values need a seed; pass seed=<int>")
    rows = []
    for response in responses:
        for predictor in predictors:
            rows.append(
                _one_pair(df, response, predictor, nan_policy, int(n_permutations), seed)
            )
    out = pd.DataFrame(rows, columns=SIMPLE_REGRESSION_COLUMNS)
    out.attrs.update(
        {
            "nan_policy": nan_policy,
            "n_permutations": int(n_permutations),
            "seed": seed,
            "stars": "*** p < 0.001, ** p < 0.01, * p < 0.05",
        }
    )
    return out


def _one_pair(df, response, predictor, nan_policy, n_permutations, seed) -> dict:
    columns = [response] if response == predictor else [response, predictor]
    clean, dropped = complete_rows(df, columns, nan_policy)
    y = clean[response].to_numpy()
    x = clean[predictor].to_numpy()
    n = int(y.size)
    row = {name: np.nan for name in SIMPLE_REGRESSION_COLUMNS}
    row.update(
        response=response,
        predictor=predictor,
        n=n,
        n_dropped=len(dropped),
        stars="",
        status=Status.OK.value,
        message=dropped_note(dropped),
    )

    def undefined(why: str) -> dict:
        row["status"] = Status.UNDEFINED.value
        row["message"] = join_notes(why, row["message"])
        return row

    if n < 3:
        return undefined(f"n = {n} rows; a slope test needs n >= 3")
    if is_constant(x):
        return undefined(f"predictor {predictor!r} is constant over the rows used; slope undefined")
    if is_constant(y):
        return undefined(f"response {response!r} is constant over the rows used; R2 undefined")
    res = fit_ols(y, x)
    b0, b1 = (float(v) for v in res.params)
    r2 = float(res.rsquared)
    row.update(
        slope=b1,
        slope_se=float(res.bse[1]),
        intercept=b0,
        intercept_se=float(res.bse[0]),
        r=float(np.sign(b1) * np.sqrt(max(r2, 0.0))),
        r2=r2,
        adj_r2=float(res.rsquared_adj),
    )
    if is_exact_fit(res.ssr, res.centered_tss):
        # t = b1 / 0: the p-value is 0 in the limit; say so rather than divide.
        row["pvalue"] = 0.0
        row["message"] = join_notes("perfect fit (RSS = 0)", row["message"])
    else:
        row["pvalue"] = float(res.pvalues[1])
    row["stars"] = significance_stars(row["pvalue"])
    if n_permutations:
        rng = np.random.default_rng(_pair_rng_seed(seed, response, predictor))
        row["pvalue_permutation"] = permutation_pvalue(x, y, n_permutations, rng)
    return row


def permutation_pvalue(x: np.ndarray, y: np.ndarray, n_resamples: int, rng) -> float:
    """Two-sided permutation p-value of the slope (equivalently of Pearson r) of y on x.

    y is re-paired with x at random (scipy.stats.permutation_test,
    ``permutation_type="pairings"``).  The statistic is the cross product
    sum (x_i - xbar) y_i: with x and the multiset of y fixed, r, the slope
    and its t are increasing functions of it, so the p-value is the one of
    ``scipy.stats.pearsonr(x, y, method=PermutationMethod(...))`` for the same
    permutations, without computing a t-distribution p-value for each of
    them.  The two-sided p is 2 min(p_less, p_greater) and a randomised test
    counts the observed pairing, so p >= 2/(B + 1) for B resamples.
    """
    from scipy import stats

    xc = np.asarray(x, dtype=float) - np.mean(x)

    def cross_product(y_perm, axis=-1):
        return np.tensordot(y_perm, xc, axes=([axis], [0]))

    res = stats.permutation_test(
        (np.asarray(y, dtype=float),),
        cross_product,
        permutation_type="pairings",
        vectorized=True,
        n_resamples=int(n_resamples),
        alternative="two-sided",
        rng=rng,
    )
    return float(res.pvalue)


