"""The paper's Table 1 and a library's beside it.

:data:`PAPER_TABLE1` holds the paper's summary statistics of its seven
retained descriptors over its 19 specimens, as printed (mean +- SD, range;
its rock_019 column is not usable: REFERENCE.md section 1).
:func:`table1_against_paper` computes the same statistics over a descriptor
table and scores the agreement by three criteria, the ones the library's
acceptance test uses (:data:`CRITERIA`):

* the library's mean within half a paper SD of the paper's mean;
* the library's SD within a factor 1.5 of the paper's;
* the library's range covering at least 80 % of the paper's range.

>>> import pandas as pd
>>> from shapematters.descriptors import table1
>>> table = pd.read_csv("data/descriptors.csv", index_col="specimen")   # doctest: +SKIP
>>> table1.table1_against_paper(table)                                   # doctest: +SKIP
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from shapematters.errors import InputError

if TYPE_CHECKING:  # pragma: no cover
    import pandas


@dataclass(frozen=True)
class PaperStatistic:
    """One row of the paper's Table 1 (n = 19)."""

    label: str
    unit: str
    mean: float
    sd: float
    low: float
    high: float


#: The paper's Table 1, in its order: descriptor key -> statistics as printed.
PAPER_TABLE1: dict[str, PaperStatistic] = {
    "sa_v": PaperStatistic("SA/V ratio", "mm^-1", 0.46, 0.09, 0.36, 0.70),
    "zingg_c_a": PaperStatistic("Zingg c/a ratio", "-", 0.55, 0.10, 0.41, 0.75),
    "moment_ratio": PaperStatistic("Moment ratio", "-", 1.89, 0.51, 1.22, 3.54),
    "rms_roughness": PaperStatistic("RMS roughness", "mm", 1.32, 0.41, 0.00, 1.91),
    "roundness": PaperStatistic("Roundness R", "-", 0.97, 0.03, 0.87, 1.00),
    "concavity_depth": PaperStatistic("Depth of concavity", "mm", 3.43, 2.18, 0.00, 5.83),
    "angularity_index": PaperStatistic("Angularity index AI", "-", 0.09, 0.05, 0.02, 0.19),
}

#: The agreement criteria: |mean - paper mean| <= MEAN_TOLERANCE_SD paper SDs;
#: 1 / SD_FACTOR <= SD / paper SD <= SD_FACTOR; range coverage >= MIN_COVERAGE.
MEAN_TOLERANCE_SD = 0.5
SD_FACTOR = 1.5
MIN_COVERAGE = 0.8
CRITERIA = (f"mean within {MEAN_TOLERANCE_SD} paper SD, SD within a factor {SD_FACTOR}, "
            f"range covering >= {MIN_COVERAGE:.0%} of the paper's")


def range_coverage(low: float, high: float, paper_low: float, paper_high: float) -> float:
    """Fraction of ``[paper_low, paper_high]`` that ``[low, high]`` covers."""
    overlap = min(high, paper_high) - max(low, paper_low)
    return float(max(overlap, 0.0) / (paper_high - paper_low))


def table1_against_paper(descriptor_table, ddof: int = 1) -> pandas.DataFrame:
    """The library's Table 1 beside the paper's, with the agreement scored.

    Parameters
    ----------
    descriptor_table : DataFrame
        One row per specimen (the disk included, as the paper's n = 19) and
        the seven descriptor keys among its columns (as ``shapematters
        descriptors`` writes).
    ddof : int
        Delta degrees of freedom of the SD (1: sample SD).

    Returns
    -------
    DataFrame indexed by descriptor key, in the paper's order, with columns
    ``label, unit, paper_mean, paper_sd, paper_min, paper_max, n, mean, sd,
    min, max, mean_offset_sd`` (``(mean - paper_mean) / paper_sd``),
    ``sd_ratio``, ``coverage`` and the booleans ``mean_ok, sd_ok, range_ok,
    agrees``.  ``attrs["criteria"]`` states the criteria.
    """
    import pandas as pd

    missing = [key for key in PAPER_TABLE1 if key not in descriptor_table]
    if missing:
        raise InputError(f"the descriptor table lacks {', '.join(missing)}; compute it with "
                         "'shapematters descriptors'")
    if ddof not in (0, 1):
        raise InputError(f"ddof must be 0 or 1, got {ddof}")
    rows = []
    for key, paper in PAPER_TABLE1.items():
        values = pd.to_numeric(descriptor_table[key], errors="coerce").to_numpy(dtype=float)
        values = values[np.isfinite(values)]
        if len(values) <= ddof:
            raise InputError(f"{key}: needs more than {ddof} finite values, got {len(values)}")
        mean, sd = float(values.mean()), float(values.std(ddof=ddof))
        low, high = float(values.min()), float(values.max())
        offset = (mean - paper.mean) / paper.sd
        ratio = sd / paper.sd
        coverage = range_coverage(low, high, paper.low, paper.high)
        row = {"label": paper.label, "unit": paper.unit, "paper_mean": paper.mean,
               "paper_sd": paper.sd, "paper_min": paper.low, "paper_max": paper.high,
               "n": len(values), "mean": mean, "sd": sd, "min": low, "max": high,
               "mean_offset_sd": offset, "sd_ratio": ratio, "coverage": coverage,
               "mean_ok": bool(abs(offset) <= MEAN_TOLERANCE_SD),
               "sd_ok": bool(1.0 / SD_FACTOR <= ratio <= SD_FACTOR),
               "range_ok": bool(coverage >= MIN_COVERAGE)}
        row["agrees"] = row["mean_ok"] and row["sd_ok"] and row["range_ok"]
        rows.append({"descriptor": key, **row})
    out = pd.DataFrame(rows).set_index("descriptor")
    out.attrs.update({"criteria": CRITERIA, "ddof": ddof})
    return out


def format_table1_against_paper(comparison, decimals: int = 2) -> pandas.DataFrame:
    """:func:`table1_against_paper` as printed: ``Descriptor, Unit, Paper, This
    library, Agrees`` with ``"mean ± SD (min–max)"`` strings."""
    import pandas as pd

    f = f"{{:.{decimals}f}}"

    def cell(mean, sd, low, high):
        return f"{f.format(mean)} ± {f.format(sd)} ({f.format(low)}–{f.format(high)})"

    ours = f"This library (n = {int(comparison['n'].max())})"
    rows = [{"Descriptor": r["label"], "Unit": r["unit"],
             "Paper (n = 19)": cell(r["paper_mean"], r["paper_sd"], r["paper_min"],
                                    r["paper_max"]),
             ours: cell(r["mean"], r["sd"], r["min"], r["max"]),
             "Agrees": "yes" if r["agrees"] else "no"}
            for _, r in comparison.iterrows()]
    return pd.DataFrame(rows)
