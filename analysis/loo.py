"""Leave-one-out cross-validation of OLS models, with PRESS as an independent check.

For OLS the leave-one-out residual of row i is e_i / (1 - h_ii) (Allen 1974;
Cook & Weisberg 1982), so sqrt(PRESS/n) must equal the RMSE that
scikit-learn's LeaveOneOut loop measures by refitting n times.  Both are
computed and compared: a mismatch is reported as status "failed" rather than
silently trusting either.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from shapematters.analysis._validate import (
    check_nan_policy,
    dropped_note,
    dropped_rows,
    join_notes,
)
from shapematters.analysis.regression import design_matrix, fit_ols
from shapematters.analysis.results import LooResult
from shapematters.analysis.status import Status
from shapematters.errors import InputError

#: relative tolerance between the scikit-learn LOO RMSE and sqrt(PRESS/n)
AGREEMENT_RTOL = 1e-8


def _as_design(X, y) -> tuple[np.ndarray, np.ndarray, list]:
    y_arr = np.asarray(y, dtype=float)
    if y_arr.ndim != 1:
        raise InputError(f"y must be one-dimensional, got shape {y_arr.shape}")
    if X is None:
        X_arr = np.empty((y_arr.size, 0))
    else:
        X_arr = np.asarray(X, dtype=float)
        if X_arr.ndim == 1:
            X_arr = X_arr[:, None]
        if X_arr.ndim != 2:
            raise InputError(f"X must be one- or two-dimensional, got shape {X_arr.shape}")
    if X_arr.shape[0] != y_arr.size:
        raise InputError(
            f"X has {X_arr.shape[0]} rows but y has {y_arr.size}; pass one row per specimen"
        )
    index = list(y.index) if isinstance(y, pd.Series) else list(range(y_arr.size))
    return X_arr, y_arr, index


def loo_rmse(X, y, *, nan_policy: str = "omit") -> LooResult:
    """Leave-one-out CV RMSE of the OLS model y ~ 1 + X.

    Parameters
    ----------
    X : array-like, shape (n, p) or (n,), or None
        predictors (None or p = 0: the intercept-only model, predicting the
        mean of the other n - 1 rows).
    y : array-like, shape (n,)
    nan_policy : {"omit", "raise"}

    Returns
    -------
    LooResult
        rmse = sqrt(mean((y_i - yhat_(-i))^2)) from scikit-learn
        (``LinearRegression`` refitted on each ``LeaveOneOut`` split); press and
        rmse_press = sqrt(PRESS/n) from statsmodels' OLSInfluence.
        status "undefined" when n < p + 2 (a training fold cannot determine
        the p + 1 coefficients), the design [1, X] is rank deficient, or a row
        has leverage 1 (its LOO fit is rank deficient); "failed" when the
        two computations disagree beyond 1e-8 relative.
    """
    check_nan_policy(nan_policy)
    X_arr, y_arr, index = _as_design(X, y)
    finite = np.isfinite(y_arr) & np.isfinite(X_arr).all(axis=1)
    dropped = dropped_rows(index, finite, nan_policy, "X or y")
    X_arr, y_arr = X_arr[finite], y_arr[finite]
    n, p = X_arr.shape
    note = dropped_note(dropped)

    why = _undetermined(X_arr)
    if why:
        return _outcome(n, p, note, Status.UNDEFINED, why)
    press, why = press_statistic(y_arr, X_arr)
    if why:
        return _outcome(n, p, note, Status.UNDEFINED, why)
    pred = loo_predictions(X_arr, y_arr)
    rmse = float(np.sqrt(np.mean((y_arr - pred) ** 2)))
    rmse_press = float(np.sqrt(press / n))
    scale = max(abs(rmse), abs(rmse_press), np.finfo(float).tiny)
    if abs(rmse - rmse_press) > AGREEMENT_RTOL * scale:
        return _outcome(
            n, p, note, Status.FAILED,
            f"LOO RMSE {rmse:.6g} (refits) and sqrt(PRESS/n) {rmse_press:.6g} disagree: "
            "the design is too ill-conditioned to trust either",
            rmse, press, pred,
        )
    return _outcome(n, p, note, Status.OK, "", rmse, press, pred)


def _outcome(n: int, p: int, note: str, status: Status, why: str, rmse=np.nan,
             press=np.nan, pred=None) -> LooResult:
    return LooResult(
        rmse=float(rmse),
        press=float(press),
        rmse_press=float(np.sqrt(press / n)) if np.isfinite(press) and n else np.nan,
        predictions=np.full(n, np.nan) if pred is None else pred,
        n=n,
        n_predictors=p,
        status=status,
        message=join_notes(why, note),
    )


def _undetermined(X: np.ndarray) -> str:
    """Why the fits of y ~ 1 + X on n - 1 rows are not determined ('' when they are)."""
    n, p = X.shape
    if n < p + 2:
        return f"LOO needs n >= p + 2 = {p + 2} rows for {p} predictor(s), got n = {n}"
    rank = int(np.linalg.matrix_rank(design_matrix(X)))
    if rank < p + 1:
        return (
            f"the design [1, X] is rank deficient (rank {rank} < {p + 1}): "
            "a constant or perfectly collinear predictor"
        )
    return ""


def press_statistic(y: np.ndarray, X: np.ndarray) -> tuple[float, str]:
    """PRESS = sum (e_i / (1 - h_ii))^2 of y ~ 1 + X, from statsmodels' OLSInfluence.

    Returns (PRESS, '') or (NaN, why) when a row has leverage 1: it alone fixes a
    coefficient, so the fit without it is undetermined.
    """
    influence = fit_ols(y, X).get_influence()
    leverage = influence.hat_matrix_diag
    if np.max(leverage) > 1.0 - 1e-10:
        worst = int(np.argmax(leverage))
        return np.nan, (
            f"row {worst} has leverage 1 (it alone fixes a coefficient), so its "
            "leave-one-out fit is undetermined"
        )
    return float(influence.ess_press), ""


def loo_predictions(X: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The LOO refit: each y_i predicted by y ~ 1 + X fitted without row i (scikit-learn).

    ``LinearRegression`` (``DummyRegressor`` predicting the mean when X has no column)
    refitted on each split of ``LeaveOneOut``.  Inputs must be finite.
    """
    import sklearn
    from sklearn.base import clone
    from sklearn.dummy import DummyRegressor
    from sklearn.linear_model import LinearRegression
    from sklearn.model_selection import LeaveOneOut

    n, p = X.shape
    estimator = DummyRegressor(strategy="mean") if p == 0 else LinearRegression()
    features = np.zeros((n, 1)) if p == 0 else X
    # the plain loop over LeaveOneOut's splits is what cross_val_predict does, without
    # its joblib set-up (~50 ms per call, most of a stepwise run at n = 19)
    pred = np.empty(n)
    # inputs were checked finite: skip scikit-learn's per-call re-validation
    with sklearn.config_context(assume_finite=True, skip_parameter_validation=True):
        for train, test in LeaveOneOut().split(features):
            fitted = clone(estimator).fit(features[train], y[train])
            pred[test] = fitted.predict(features[test])
    return pred
