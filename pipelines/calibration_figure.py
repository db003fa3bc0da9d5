"""The calibration's figure: the design against the targets, and the surrogate's fit."""

from __future__ import annotations

import numpy as np


def calibration_figure(design, validation, targets, summary: dict, path) -> None:
    """:func:`design_figure` of a finished calibration, written atomically to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from shapematters.io import atomic_path

    fig = design_figure(design, validation, targets.values, targets.name,
                        summary["targets_met"], summary["design_points"])
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp)
    plt.close(fig)


def design_figure(design, validation, target_values: dict, name: str, targets_met: bool,
                  design_points: int):
    """Two panels (a matplotlib figure).

    Left: each design point's UCS/BTS against E/UCS (the two ratios the scale cannot
    change), the achievable front they span, the target and the validation runs.
    Right: the design points' UCS/BTS against tan(phi), coloured by log10(C/E).
    ``target_values``: ``ucs_MPa``, ``bts_MPa``, ``youngs_modulus_GPa``.
    """
    import matplotlib.pyplot as plt

    ok = design[["ucs_MPa", "bts_MPa", "youngs_modulus_GPa"]].notna().all(axis=1)
    d = design[ok]
    ratio = d["ucs_MPa"] / d["bts_MPa"]
    e_over = d["youngs_modulus_GPa"] * 1e3 / d["ucs_MPa"]
    t = target_values
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(9, 3.8), dpi=90)
    ax.scatter(e_over, ratio, s=14, c=d["round"], cmap="viridis", label="design points")
    ax.scatter([t["youngs_modulus_GPa"] * 1e3 / t["ucs_MPa"]], [t["ucs_MPa"] / t["bts_MPa"]],
               marker="*", s=160, c="crimson", label="target")
    v = validation[["ucs_MPa", "bts_MPa", "youngs_modulus_GPa"]].dropna()
    if len(v):
        ax.scatter(v["youngs_modulus_GPa"] * 1e3 / v["ucs_MPa"], v["ucs_MPa"] / v["bts_MPa"],
                   marker="x", s=40, c="k", label="validation runs")
    ax.axhline(np.nanmax(ratio), color="0.5", lw=0.8, ls="--",
               label=f"largest UCS/BTS reached ({np.nanmax(ratio):.1f})")
    ax.set_xscale("log")
    ax.set_xlabel("E / UCS")
    ax.set_ylabel("UCS / BTS")
    ax.legend(fontsize=7)
    sc = bx.scatter(d["bond_tan_friction_angle"], ratio, s=14, c=d["log10_cohesion_over_E"],
                    cmap="plasma")
    fig.colorbar(sc, ax=bx, label="log10(C / E_bond)")
    bx.axhline(t["ucs_MPa"] / t["bts_MPa"], color="crimson", lw=0.8)
    bx.set_xlabel("bond tan(phi)")
    bx.set_ylabel("UCS / BTS")
    met = "met" if targets_met else "not met"
    fig.suptitle(f"calibration of {name}: {design_points} design points, targets {met}",
                 fontsize=9)
    fig.tight_layout()
    return fig


#: How the surrogate figure labels each response (natural logarithms of ratios).
RESPONSE_LABELS = {"log_ucs_over_E": "ln(UCS / E)", "log_bts_over_E": "ln(BTS / E)",
                   "log_E_over_bond_E": "ln(E / E_bond)"}


def surrogate_figure(design, seed: int, parameters: dict | None = None, grid: int = 40):
    """The surrogate's response surfaces and its fit (a matplotlib figure).

    Top row: each response's GP mean over (log10 C/E, tan phi) at the bond Poisson ratio
    of ``parameters`` (the calibrated point, marked; the box's middle when None), with the
    design points.  Bottom row: each response's leave-one-out prediction against the run's
    value, with the 1:1 line and the RMS LOO error.
    """
    import matplotlib.pyplot as plt

    from shapematters.pipelines.calibration import PARAMETERS, RESPONSES, box, fit_surrogate

    surrogate = fit_surrogate(design, seed)
    lower, upper = box()
    names = [p[0] for p in PARAMETERS]
    at = np.array([parameters[n] for n in names]) if parameters else (lower + upper) / 2
    a = np.linspace(lower[0], upper[0], grid)
    b = np.linspace(lower[1], upper[1], grid)
    aa, bb = np.meshgrid(a, b)
    points = np.column_stack([aa.ravel(), bb.ravel(), np.full(aa.size, at[2])])
    mean, _ = surrogate.predict(points)
    loo = surrogate.loo_predictions()
    fig, axes = plt.subplots(2, len(RESPONSES), figsize=(10, 6.2), dpi=90)
    for k, response in enumerate(RESPONSES):
        ax = axes[0, k]
        filled = ax.contourf(aa, bb, mean[:, k].reshape(aa.shape), levels=14, cmap="viridis")
        fig.colorbar(filled, ax=ax, label=RESPONSE_LABELS[response])
        ax.scatter(surrogate.x_[:, 0], surrogate.x_[:, 1], s=8, c="w", edgecolors="k",
                   linewidths=0.4)
        if parameters:
            ax.plot(at[0], at[1], marker="*", ms=12, color="crimson")
        ax.set_xlabel("log10(C / E_bond)")
        ax.set_ylabel("bond tan(phi)")
        ax.set_title(f"{RESPONSE_LABELS[response]} at bond nu {at[2]:.2f}", fontsize=8)
        bx = axes[1, k]
        observed = surrogate.y_[:, k]
        bx.scatter(observed, loo[:, k], s=10, c="k")
        span = [min(observed.min(), loo[:, k].min()), max(observed.max(), loo[:, k].max())]
        bx.plot(span, span, color="0.5", lw=0.8)
        rms = float(np.sqrt(np.mean((loo[:, k] - observed) ** 2)))
        bx.set_title(f"leave-one-out: RMS {rms:.3f}", fontsize=8)
        bx.set_xlabel(f"run {RESPONSE_LABELS[response]}")
        bx.set_ylabel("LOO prediction")
    fig.tight_layout()
    return fig
