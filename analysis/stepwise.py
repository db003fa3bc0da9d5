"""Forward stepwise OLS selection (the paper's section 4.2.2 and Table 2).

Rule (Efroymson 1960, forward part only; Draper & Smith 1998, ch. 15):

1. start from the intercept-only model, adjusted R^2 = 0;
2. for every remaining candidate c fit y ~ 1 + selected + c and take the
   partial p-value of c (two-sided t test of its coefficient, the same as
   the partial F test with 1 and n - k - 2 df);
3. enter the candidate with the smallest partial p if p < alpha_in and its
   model's adjusted R^2 exceeds the current one; otherwise stop.

Candidates are skipped (and said so in the trace) when they are constant over
the rows used, or when their tolerance 1 - R^2(c ~ 1 + selected) is below
``tolerance``: a duplicated column or a linear combination of entered
predictors, whose coefficient is not identifiable.  Selection also stops when
another predictor would leave no residual degree of freedom.

Two engines apply the same rule.  ``stepwise`` fits every candidate model with
statsmodels OLS and is the one that reports results.  The bootstrap reruns
the selection on 1 000 resamples, where statsmodels' per-fit overhead
(~0.2 ms, about 40 fits per selection) would dominate the run time, so it
uses :func:`forward_select_fast`: y and all candidates are residualised on
the entered predictors (one Gram-Schmidt projection per step), and the
partial F of each candidate follows from the Frisch-Waugh-Lovell theorem,

    RSS_{S+c} = RSS_S - (e_c . e_y)^2 / (e_c . e_c),
    F = (RSS_S - RSS_{S+c}) / (RSS_{S+c} / (n - |S| - 2)),
    tolerance_c = (e_c . e_c) / sum (x_c - xbar_c)^2,

with e_y, e_c the residuals of the centred y and x_c on the centred entered
predictors.  Tests check that both engines choose the same predictors.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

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
from shapematters.analysis.regression import fit_ols, is_exact_fit
from shapematters.analysis.results import StepwiseResult
from shapematters.analysis.status import Status
from shapematters.errors import InputError

#: default minimum tolerance 1 - R^2(c ~ 1 + selected) for a candidate to be tried
DEFAULT_TOLERANCE = 1e-8

TRACE_COLUMNS = [
    "step",
    "candidate",
    "tolerance",
    "partial_t",
    "partial_p",
    "r2",
    "adj_r2",
    "outcome",
]
STEP_COLUMNS = ["step", "predictor", "partial_p", "partial_t", "r2", "adj_r2", "delta_adj_r2"]


def _check_options(alpha_in: float, tolerance: float, max_predictors: int | None) -> None:
    if not 0.0 < float(alpha_in) <= 1.0:
        raise InputError(f"alpha_in must be in (0, 1], got {alpha_in}")
    if not 0.0 <= float(tolerance) < 1.0:
        raise InputError(f"tolerance must be in [0, 1), got {tolerance}")
    if max_predictors is not None and int(max_predictors) < 1:
        raise InputError(f"max_predictors must be >= 1 or None, got {max_predictors}")


def _choose(pvalues: np.ndarray, adj_r2: np.ndarray, current_adj: float, alpha_in: float):
    """Index of the candidate to enter, or (None, reason). NaN p = not evaluable.

    Ties go to the first candidate in the order given.  p-values within 1e-9
    relative of the smallest count as tied: a duplicated column gets the same
    p up to round-off that depends on memory layout, and the choice must not.
    """
    finite = np.isfinite(pvalues)
    if not finite.any():
        return None, "no candidate could be evaluated"
    masked = np.where(finite, pvalues, np.inf)
    smallest = float(masked.min())
    best = int(np.flatnonzero(masked <= smallest * (1.0 + 1e-9) + 1e-300)[0])
    if not masked[best] < alpha_in:
        return best, f"smallest partial p = {masked[best]:.3g} is not below alpha_in = {alpha_in}"
    if not adj_r2[best] > current_adj:
        return best, "entering the best candidate would not raise the adjusted R2"
    return best, ""


def stepwise(
    df: pd.DataFrame,
    response: str,
    candidates: Sequence[str],
    alpha_in: float = 0.05,
    *,
    nan_policy: str = "omit",
    max_predictors: int | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
) -> StepwiseResult:
    """Forward stepwise OLS of ``response`` on ``candidates`` (see the module docstring).

    Parameters
    ----------
    df : DataFrame
        specimens as rows.
    response : str
    candidates : list of str
    alpha_in : float
        entry threshold for the partial p-value (strict: p < alpha_in).
    nan_policy : {"omit", "raise"}
        rows with a missing value in the response or any candidate are
        omitted (listwise, so every step uses the same rows) or refused.
    max_predictors : int, optional
        stop after this many entries.
    tolerance : float
        minimum 1 - R^2(c ~ 1 + selected) for c to be tried (SPSS uses 1e-4;
        the default 1e-8 only rejects exact collinearity).

    Returns
    -------
    StepwiseResult
        status "undefined" when the response is constant or n < 3 (no model
        can be tested); otherwise "ok", with skipped candidates noted in
        ``message`` and ``trace``.
    """
    df = as_frame(df)
    response = require_response(df, response)
    candidates = require_columns(df, candidates, "candidates")
    if response in candidates:
        raise InputError(
            f"the response {response!r} is also a candidate; remove it from candidates"
        )
    _check_options(alpha_in, tolerance, max_predictors)
    clean, dropped = complete_rows(df, [response, *candidates], nan_policy)
    y = clean[response].to_numpy()
    X = clean[candidates].to_numpy()
    n = int(y.size)
    notes = [dropped_note(dropped)]

    if n < 3 or is_constant(y):
        why = (
            f"n = {n} rows; a stepwise test needs n >= 3"
            if n < 3
            else f"response {response!r} is constant over the rows used"
        )
        return _result(
            response, candidates, (), [], [], why, y, X, n, dropped, alpha_in,
            Status.UNDEFINED, join_notes(why, *notes), clean,
        )

    constant = [j for j in range(len(candidates)) if is_constant(X[:, j])]
    if constant:
        notes.append(
            "constant candidate(s) skipped: " + ", ".join(candidates[j] for j in constant)
        )
    selection = _select(y, X, candidates, constant, alpha_in, tolerance, max_predictors)
    if selection.collinear:
        notes.append(
            "collinear candidate(s) skipped (tolerance < "
            f"{tolerance:g}): " + ", ".join(candidates[j] for j in sorted(selection.collinear))
        )
    return _result(
        response, candidates, tuple(selection.selected), selection.steps, selection.trace,
        selection.stop_reason, y, X, n, dropped, alpha_in, Status.OK, join_notes(*notes),
        clean,
    )


@dataclass
class _Selection:
    """The state of a forward selection: entered columns, the tables, why it stopped."""

    selected: list[int] = field(default_factory=list)
    steps: list[dict] = field(default_factory=list)
    trace: list[dict] = field(default_factory=list)
    collinear: set[int] = field(default_factory=set)
    current_adj: float = 0.0
    stop_reason: str = ""


def _select(y, X, candidates, constant, alpha_in, tolerance, max_predictors) -> _Selection:
    """The selection step, repeated: try every remaining candidate, enter the best or stop."""
    state = _Selection()
    n = int(y.size)
    step = 0
    while True:
        step += 1
        remaining = [j for j in range(len(candidates)) if j not in state.selected]
        state.stop_reason = _stop_before_step(n, len(state.selected), remaining, max_predictors)
        if state.stop_reason:
            return state
        rows, pvals, adj = _try_candidates(
            step, y, X, candidates, remaining, state, constant, tolerance
        )
        state.trace.extend(rows)
        best, state.stop_reason = _choose(pvals, adj, state.current_adj, alpha_in)
        if state.stop_reason:
            return state
        _enter(state, step, remaining[best], rows[best], candidates)


def _stop_before_step(n: int, k: int, remaining: list[int], max_predictors) -> str:
    """Why no further predictor may be tried with ``k`` entered ('' when one may)."""
    if max_predictors is not None and k >= int(max_predictors):
        return f"reached max_predictors = {max_predictors}"
    if n - k - 2 < 1:
        return (
            f"another predictor would leave no residual degree of freedom (n = {n}, "
            f"{k} entered)"
        )
    if not remaining:
        return "every candidate has entered"
    return ""


def _try_candidates(step, y, X, candidates, remaining, state, constant, tolerance):
    """Trace rows of one step, and each remaining candidate's partial p and adjusted R^2.

    NaN p and adjusted R^2 mark a candidate that was not fitted (constant or collinear).
    """
    selected = state.selected
    pvals = np.full(len(remaining), np.nan)
    adj = np.full(len(remaining), np.nan)
    rows = []
    for pos, j in enumerate(remaining):
        row = dict.fromkeys(TRACE_COLUMNS, np.nan)
        row.update(step=step, candidate=candidates[j])
        rows.append(row)
        if j in constant:
            row["outcome"] = "constant"
            continue
        tol = 1.0 if not selected else 1.0 - float(fit_ols(X[:, j], X[:, selected]).rsquared)
        row["tolerance"] = tol
        if tol < tolerance:
            row["outcome"] = "collinear"
            state.collinear.add(j)
            continue
        res = fit_ols(y, X[:, selected + [j]])
        row.update(
            partial_t=float(res.tvalues[-1]),
            partial_p=0.0 if is_exact_fit(res.ssr, res.centered_tss) else float(res.pvalues[-1]),
            r2=float(res.rsquared),
            adj_r2=float(res.rsquared_adj),
            outcome="not entered",
        )
        pvals[pos] = row["partial_p"]
        adj[pos] = row["adj_r2"]
    return rows, pvals, adj


def _enter(state: _Selection, step: int, j: int, row: dict, candidates) -> None:
    """Enter candidate ``j`` (its trace row ``row``) and record the step."""
    row["outcome"] = "entered"
    state.steps.append(
        {
            "step": step,
            "predictor": candidates[j],
            "partial_p": row["partial_p"],
            "partial_t": row["partial_t"],
            "r2": row["r2"],
            "adj_r2": row["adj_r2"],
            "delta_adj_r2": row["adj_r2"] - state.current_adj,
        }
    )
    state.selected.append(j)
    state.current_adj = row["adj_r2"]


def _result(
    response, candidates, selected, steps, trace, stop_reason, y, X, n, dropped, alpha_in,
    status, message, data,
) -> StepwiseResult:
    names = [candidates[j] for j in selected]
    if status == Status.OK:
        model = fit_ols(y, X[:, list(selected)], names)
        # y ~ 1 has R^2 = 0 by definition (statsmodels gives round-off such as -2e-16)
        r2, adj = (float(model.rsquared), float(model.rsquared_adj)) if names else (0.0, 0.0)
    else:
        model = None
        r2 = adj = np.nan
    sd = float(np.std(y, ddof=0)) if n else np.nan
    return StepwiseResult(
        response=response,
        candidates=tuple(candidates),
        selected=tuple(names),
        steps=pd.DataFrame(steps, columns=STEP_COLUMNS),
        trace=pd.DataFrame(trace, columns=TRACE_COLUMNS),
        stop_reason=stop_reason,
        model=model,
        rsquared=r2,
        rsquared_adj=adj,
        response_sd=sd,
        n=n,
        dropped=tuple(dropped),
        data=data,
        alpha_in=float(alpha_in),
        status=status,
        message=message,
    )


def forward_select_fast(
    y: np.ndarray,
    X: np.ndarray,
    alpha_in: float = 0.05,
    *,
    max_predictors: int | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
) -> tuple[int, ...]:
    """Column positions that forward stepwise selection enters, in order.

    The same rule as :func:`stepwise`, for the bootstrap's inner loop.  y and
    the columns of X are centred (absorbing the intercept) and scaled to unit
    norm; E holds their residuals on the entered predictors, updated after
    each entry by projecting out the entered column's normalised residual q
    (modified Gram-Schmidt, E <- E - q (q^T E)).  Then, with e_y and e_c the
    columns of E (module docstring): RSS_S = e_y . e_y,
    tolerance_c = e_c . e_c, RSS_{S+c} = RSS_S - (e_c . e_y)^2 / (e_c . e_c),
    F = (RSS_S - RSS_{S+c}) / (RSS_{S+c} / (n - |S| - 2)), p = P(F_{1, n-|S|-2} > F).
    ``y`` (n,) and ``X`` (n, m) must be finite.  Returns () when the response
    is constant or nothing enters.
    """
    from scipy import special

    y = np.asarray(y, dtype=float)
    X = np.asarray(X, dtype=float)
    n, m = X.shape
    if n < 3 or is_constant(y):
        return ()
    usable = np.flatnonzero(~constant_columns(X))
    Z = np.column_stack([y, X[:, usable]])
    Z = Z - Z.mean(axis=0)
    Z /= np.sqrt(np.einsum("ij,ij->j", Z, Z))
    E = Z  # residuals of [y, candidates] on the entered predictors (none yet)
    open_ = np.ones(usable.size, dtype=bool)  # candidates not yet entered
    selected: list[int] = []
    current_adj = 0.0
    while True:
        k = len(selected)
        df_resid = n - k - 2
        if df_resid < 1 or not open_.any() or (max_predictors is not None and k >= max_predictors):
            break
        ey, Ec = E[:, 0], E[:, 1:]
        rss_s = float(ey @ ey)  # TSS = 1 after scaling
        if is_exact_fit(rss_s, 1.0):  # the current model already fits exactly: nothing enters
            break
        tol = np.einsum("ij,ij->j", Ec, Ec)  # 1 - R^2(c ~ 1 + S): columns had unit norm
        usable_now = open_ & (tol >= tolerance)
        with np.errstate(divide="ignore", invalid="ignore"):
            gain = np.where(usable_now, (Ec.T @ ey) ** 2 / tol, np.nan)
            rss_new = np.clip(rss_s - gain, 0.0, None)
            F = gain / (rss_new / df_resid)
            pvals = np.where(usable_now, special.fdtrc(1, df_resid, F), np.nan)
            pvals = np.where(usable_now & is_exact_fit(rss_new, 1.0), 0.0, pvals)
        adj = 1.0 - rss_new * (n - 1) / df_resid
        best, reason = _choose(pvals, adj, current_adj, alpha_in)
        if reason:
            break
        q = Ec[:, best] / np.sqrt(tol[best])
        E = E - np.outer(q, q @ E)
        open_[best] = False
        selected.append(int(usable[best]))
        current_adj = float(adj[best])
    return tuple(selected)
