"""Input checks shared by the analysis functions (private).

Every function of :mod:`shapematters.analysis` takes a pandas table with
specimens as rows.  These helpers turn the two kinds of bad input into the
right outcome:

* a user error (not a table, an unknown or non-numeric column, a column listed
  twice, an unknown option) raises :class:`~shapematters.errors.InputError`
  with one line naming the problem and the fix;
* missing data (NaN or +-inf) is a property of the data, handled by
  ``nan_policy``: ``"omit"`` drops the incomplete rows and reports how many
  and which, ``"raise"`` refuses them with an InputError.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
import pandas as pd

from shapematters.errors import InputError

NAN_POLICIES = ("omit", "raise")


def _preview(items: Iterable[object], limit: int = 8) -> str:
    items = [str(i) for i in items]
    if len(items) <= limit:
        return ", ".join(items)
    return ", ".join(items[:limit]) + f", ... ({len(items)} in all)"


def as_frame(df: object, what: str = "table") -> pd.DataFrame:
    """Return ``df`` if it is a non-empty DataFrame, else raise InputError."""
    if not isinstance(df, pd.DataFrame):
        raise InputError(
            f"{what} must be a pandas DataFrame with specimens as rows, got {type(df).__name__}"
        )
    if df.shape[0] == 0:
        raise InputError(f"{what} has no rows; pass a table with one row per specimen")
    if df.columns.has_duplicates:
        dup = df.columns[df.columns.duplicated()].unique()
        raise InputError(f"{what} has duplicated column names ({_preview(dup)}); rename them")
    return df


def column_list(columns: str | Sequence[str], role: str) -> list[str]:
    """Normalise a column argument (one name or a list) to a list of names."""
    if isinstance(columns, str):
        return [columns]
    try:
        names = list(columns)
    except TypeError:
        raise InputError(f"{role} must be a column name or a list of column names") from None
    if not names:
        raise InputError(f"{role} is empty; name at least one column")
    seen: set[str] = set()
    for name in names:
        if name in seen:
            raise InputError(f"column {name!r} is listed twice in {role}; list each column once")
        seen.add(name)
    return names


def require_columns(df: pd.DataFrame, columns: str | Sequence[str], role: str) -> list[str]:
    """Check that every column exists and is numeric; return them as a list."""
    names = column_list(columns, role)
    for name in names:
        if name not in df.columns:
            raise InputError(
                f"unknown column {name!r} in {role}; the table has: {_preview(df.columns)}"
            )
        dtype = df[name].dtype
        if not (pd.api.types.is_numeric_dtype(dtype) or pd.api.types.is_bool_dtype(dtype)):
            raise InputError(
                f"column {name!r} is not numeric (dtype {dtype}); convert it or leave it out"
            )
    return names


def check_single_column(name: object, role: str) -> str:
    """The one column name that ``name`` gives (a name or a one-name list)."""
    names = column_list(name, role)
    if len(names) != 1:
        raise InputError(f"{role} must be one column name, got {len(names)}")
    return names[0]


def require_response(df: pd.DataFrame, response: object) -> str:
    """The response column's name, checked to be one numeric column of ``df``."""
    response = check_single_column(response, "response")
    require_columns(df, [response], "response")
    return response


def check_nan_policy(nan_policy: str) -> str:
    if nan_policy not in NAN_POLICIES:
        raise InputError(
            f"unknown nan_policy {nan_policy!r}; use one of {', '.join(map(repr, NAN_POLICIES))}"
        )
    return nan_policy


def complete_rows(
    df: pd.DataFrame, columns: Sequence[str], nan_policy: str
) -> tuple[pd.DataFrame, tuple]:
    """Rows of ``df[columns]`` (as float) with every value finite.

    Returns ``(clean, dropped)``: the float table of complete rows and the
    index labels of the rows left out.  With ``nan_policy="raise"`` any
    incomplete row raises InputError instead.
    """
    check_nan_policy(nan_policy)
    sub = df.loc[:, list(columns)].astype(float)
    finite = np.isfinite(sub.to_numpy()).all(axis=1)
    dropped = tuple(sub.index[~finite])
    if dropped and nan_policy == "raise":
        raise InputError(
            f"{len(dropped)} row(s) have missing or non-finite values in "
            f"{_preview(columns)} ({_preview(dropped)}); fill them or pass nan_policy='omit'"
        )
    return sub.loc[finite], dropped


def dropped_rows(labels: Sequence, finite: np.ndarray, nan_policy: str, what: str) -> tuple:
    """Labels of the rows that ``finite`` marks incomplete; refused with ``"raise"``.

    For the array inputs (``what`` names them, e.g. "x or y"); tables go through
    :func:`complete_rows`.
    """
    dropped = tuple(label for label, ok in zip(labels, finite, strict=True) if not ok)
    if dropped and nan_policy == "raise":
        raise InputError(
            f"{len(dropped)} row(s) of {what} are missing or non-finite; "
            "fill them or pass nan_policy='omit'"
        )
    return dropped


def dropped_note(dropped: Sequence) -> str:
    """The sentence reporting omitted rows ('' if none)."""
    if not dropped:
        return ""
    return f"{len(dropped)} incomplete row(s) omitted ({_preview(dropped)})"


def is_constant(values: np.ndarray) -> bool:
    """True when a column carries no variation (all values equal to round-off).

    The spread is compared with the magnitude, ``ptp(x) <= 1e-12 max|x|``,
    so that a column of 1.0 +- 1e-16 counts as constant but small-valued
    descriptors (roughness in mm) do not.
    """
    values = np.asarray(values, dtype=float)
    if values.size < 2:
        return True
    spread = float(np.ptp(values))
    scale = float(np.max(np.abs(values)))
    return spread <= 1e-12 * scale or spread == 0.0


def constant_columns(X: np.ndarray) -> np.ndarray:
    """Boolean mask of the columns of a 2-D array that :func:`is_constant` calls constant."""
    X = np.asarray(X, dtype=float)
    if X.shape[0] < 2:
        return np.ones(X.shape[1], dtype=bool)
    spread = np.ptp(X, axis=0)
    scale = np.max(np.abs(X), axis=0)
    return (spread <= 1e-12 * scale) | (spread == 0.0)


def join_notes(*notes: str) -> str:
    return "; ".join(n for n in notes if n)
