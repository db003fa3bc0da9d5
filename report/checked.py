"""The report's first section, "The paper, checked": every claim of the paper with its verdict.

Tables and text from :mod:`shapematters.analysis.claims` on the current cube
(:mod:`~shapematters.report.artifacts` holds the document's parameters): the five
conclusions, every claim with its reason, the claims whose verdict changes between the
paper's seven descriptors and our own screen's set, and, when runs of several engines are
at hand (the cube's other backends and the document's ``engine_cubes``), the verdicts per
engine with the rank agreement of F_f and K_a between engines.
"""

from __future__ import annotations

import functools

import pandas as pd

from shapematters.report import artifacts as A
from shapematters.report.display import literal

#: The descriptor sets the section compares, by the label its tables use.
SETS = {"the paper's seven": "paper", "our screen": "screen"}


@functools.lru_cache(maxsize=8)
def _claims(path: str, backend: str, descriptor_set: str, resamples: int | None):
    from shapematters.analysis.claims import all_claims

    return all_claims(A.evidence(backend, descriptor_set))


def claims(descriptor_set: str = "screen", backend: str | None = None) -> list:
    c = A.context()
    return _claims(str(c.cube), backend or c.backend, descriptor_set, c.resamples)


def _split(items):
    conclusions = [c for c in items if c.key.startswith("conclusion") and c.parts]
    return conclusions, [c for c in items if c not in conclusions]


def tally(descriptor_set: str = "screen") -> dict[str, int]:
    """How many claims (the numbered conclusions apart) get each verdict, by verdict name."""
    from shapematters.analysis.verdicts import Verdict

    _, rest = _split(claims(descriptor_set))
    return {v.value: sum(c.verdict == v for c in rest) for v in Verdict}


def summary_text(descriptor_set: str = "screen") -> str:
    """The section's opening: what was checked, how, and the tally of verdicts."""
    from shapematters.analysis.verdicts import SELECTION_SHARE

    ev = A.evidence(descriptor_set=descriptor_set)
    counts = tally(descriptor_set)
    verdicts = ", ".join(f"{n} {name}" for name, n in counts.items())
    seeds = f"{ev.n_replicates} packing seeds each" if ev.n_replicates > 1 else \
        "one packing each"
    return (f"Each quantitative statement of the paper is checked on this cube "
            f"({literal(A.default_backend())} engine, {ev.n_specimens} specimens, {seeds}; "
            f"the stepwise models choose among {len(ev.candidates)} descriptors, our screen's "
            f"set).  Ours is the full-sample value; its uncertainty is the 95 % interval over "
            f"{ev.n_resamples} resamples of specimens and packing seeds.  A number is "
            f"reproduced when the paper's value lies inside our interval, a choice when we "
            f"make it too in at least {SELECTION_SHARE:.0%} of resamples; each claim's rule "
            f"is in the docstring of its function in `shapematters.analysis.claims`.  "
            f"Of {sum(counts.values())} claims: {verdicts}.")


def conclusions_table(descriptor_set: str = "screen") -> pd.DataFrame:
    """The five numbered conclusions: verdict and how many of their parts hold."""
    conclusions, _ = _split(claims(descriptor_set))
    return pd.DataFrame([{"conclusion": c.statement.split(": ", 1)[1], "verdict": c.verdict.value,
                          "parts": c.ours, "reason": c.reason} for c in conclusions])


def claims_table(descriptor_set: str = "screen") -> pd.DataFrame:
    """Every claim except the conclusions: claim, paper, ours, 95 % interval, verdict,
    reason."""
    from shapematters.analysis.claims import claims_table as table

    _, rest = _split(claims(descriptor_set))
    return table(rest).drop(columns="source")


@functools.lru_cache(maxsize=4)
def _screens(path: str, backend: str, resamples: int | None) -> pd.DataFrame:
    from shapematters.analysis.claims import compare_claims

    return compare_claims({label: A.evidence(backend, s) for label, s in SETS.items()})


def screens_table() -> pd.DataFrame:
    """The claims whose verdict differs between the paper's seven and our screen's set."""
    c = A.context()
    table = _screens(str(c.cube), c.backend, c.resamples)
    return table[table["differs"] == "yes"].drop(columns="differs").reset_index(drop=True)


def screens_text() -> str:
    """Both descriptor sets in words: what our screen keeps and how many verdicts move."""
    from shapematters.analysis.settings import PAPER

    screened = A.evidence(descriptor_set="screen")
    extra = [d for d in screened.candidates if d not in
             A.evidence(descriptor_set="paper").candidates]
    c = A.context()
    table = _screens(str(c.cube), c.backend, c.resamples)
    moved = int((table["differs"] == "yes").sum())
    kept = (f"our screen (Pearson |r| > {PAPER.screen_threshold:g} over our "
            f"{screened.descriptors.shape[1]} descriptors) keeps {len(screened.candidates)}")
    added = f", adding {', '.join(extra)} to the paper's seven" if extra else \
        ", exactly the paper's seven"
    return (f"The paper ran its regressions on its seven retained descriptors; {kept}{added}.  "
            f"Run on each set, {moved} of {len(table)} claims get a different verdict:")


# ------------------------------------------------------------------ engines
@functools.lru_cache(maxsize=4)
def _engine_evidences(path: str, backend: str, extra: tuple, resamples: int | None):
    from shapematters.analysis.evidence import Evidence

    sources = [(A.load_cube(path), path)] + [(A.load_cube(str(p)), str(p)) for p in extra]
    evidences = {backend: A.evidence(backend)}  # the report's own: its resamples are cached
    for ds, where in sources:
        for name in (str(b) for b in ds["backend"].values):
            if where == path and name == backend:
                continue
            label = name if name not in evidences else f"{name} ({where})"
            evidences[label] = Evidence.from_cube(ds, name, A.evidence_settings(), label=label)
    return evidences


def engine_evidences() -> dict:
    c = A.context()
    return _engine_evidences(str(c.cube), c.backend, c.engine_cubes, c.resamples)


def engines_text() -> str:
    evs = engine_evidences()
    if len(evs) < 2:
        return (f"Only the {literal(next(iter(evs)))} engine's runs are at hand; the verdicts "
                "per engine and their rank agreement need the other engines' results (the "
                "document's `engine_cubes` parameter).")
    return (f"The same claims on the runs of {len(evs)} engines "
            f"({', '.join(map(literal, evs))}), on the same packings, and the Spearman rank "
            "correlation of each engine's F_f and K_a "
            f"across specimens with {literal(A.default_backend())}'s:")


def engines_table() -> pd.DataFrame:
    """The conclusions and every claim whose verdict differs between engines, with each
    engine's value and verdict (one row saying so when there is no second engine)."""
    from shapematters.analysis.claims import compare_claims

    evidences = engine_evidences()
    if len(evidences) < 2:
        return pd.DataFrame([{"engine": A.default_backend(), "note": "no second engine's runs"}])
    table = compare_claims(evidences)
    keep = table["claim"].str.startswith("Conclusion") | (table["differs"] == "yes")
    return table[keep].drop(columns="differs").reset_index(drop=True)


def spearman_table() -> pd.DataFrame:
    """Spearman rho of F_f and K_a between each engine and the report's; one row saying so
    when there is no second engine."""
    from shapematters.analysis.claims import spearman_between

    evs = engine_evidences()
    if len(evs) < 2:
        return pd.DataFrame([{"engine": A.default_backend(), "against": "–",
                              "note": "no second engine's runs"}])
    return spearman_between(evs, A.default_backend())


# ------------------------------------------------------------------ committed engine runs
#: The outputs the committed engine comparisons are read for: column -> label.
COMPARED = {"peak_force_kN": "F_f", "stiffness_kN": "K_a"}


def committed_runs() -> pd.DataFrame:
    """The rows of the document's ``crossval`` tables (``shapematters crossval``'s CSVs:
    each engine on the same packings at the same time step) that exist; empty when none."""
    frames = [pd.read_csv(p) for p in A.context().crossval if p.exists()]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def committed_runs_text() -> str:
    runs = committed_runs()
    if runs.empty:
        return ("No engine comparison runs are at hand (the document's `crossval` parameter "
                "names `shapematters crossval` tables).")
    engines = [literal(e) for e in sorted(set(runs["backend"]) - set(runs["reference"]))]
    reference = ", ".join(literal(r) for r in sorted(set(runs["reference"])))
    specimens = [literal(s) for s in sorted(set(runs["specimen"]))]
    return (f"The committed engine comparison runs ({', '.join(engines)} against "
            f"{reference}; {len(specimens)} specimens: {', '.join(specimens)}) are too few "
            f"specimens for the claims, which need the whole library; they show how far each "
            f"engine's F_f and K_a sit from {reference}'s on the same packing and time step, "
            f"with the wall time each run took:")


def committed_runs_table() -> pd.DataFrame:
    """One row per specimen, mode and engine: F_f and K_a, their relative difference to the
    reference engine (the CSV's own ``*_rel_diff``), how the run stopped, its wall time."""
    runs = committed_runs()
    if runs.empty:
        return pd.DataFrame([{"engine": A.default_backend(), "note": "no committed runs"}])
    table = pd.DataFrame({"specimen": runs["specimen"], "mode": runs["mode"],
                          "engine": runs["backend"]})
    for col, label in COMPARED.items():
        table[f"{label} (kN)"] = runs[col]
    for col, label in COMPARED.items():
        own = runs["backend"] == runs["reference"]
        table[f"{label} vs reference (%)"] = (100 * runs[f"{col.removesuffix('_kN')}_rel_diff"]
                                              ).where(~own)
    if "stop_reason" in runs:
        table["stop"] = runs["stop_reason"]
    table["wall time (s)"] = runs["wall_time_s"]
    return table.sort_values(["mode", "specimen", "engine"], ignore_index=True)


def committed_rank_table() -> pd.DataFrame:
    """Spearman's rho across the committed specimens of each engine's F_f and K_a against
    the reference engine's, per mode, with the number of specimens it rests on."""
    from shapematters.analysis.claims import SPEARMAN_TARGET, rank_target_met, spearman_rho

    runs = committed_runs()
    if runs.empty:
        return pd.DataFrame([{"engine": A.default_backend(), "note": "no committed runs"}])
    rows = []
    for (mode, reference), group in runs.groupby(["mode", "reference"], sort=True):
        wide = {col: group.pivot_table(index="specimen", columns="backend", values=col)
                for col in COMPARED}
        for engine in sorted(set(group["backend"]) - {reference}):
            for col, label in COMPARED.items():
                rho, n = spearman_rho(wide[col][engine], wide[col][reference])
                rows.append({"engine": engine, "against": reference, "output": label,
                             "mode": mode, "rho": rho, "n": n,
                             f"rho >= {SPEARMAN_TARGET:g}": rank_target_met(rho, n)})
    return pd.DataFrame(rows)
