"""Gaussian-process surrogate of a simulator, and its inversion to target responses.

The calibration (:mod:`shapematters.pipelines.calibration`) runs the lab tests on a
Latin hypercube of parameters, fits one GP per response on the results, and finds the
parameters whose predicted responses meet the targets.  This module holds the parts that
know nothing of DEM: the design, the fit, the leave-one-out error, the inversion and the
refinement points, each on plain arrays, so that a synthetic response with known
parameters tests them (``tests/pipelines/test_surrogate.py``).

* Design: :func:`latin_hypercube`, ``scipy.stats.qmc.LatinHypercube`` scaled to the box.
* Fit: :class:`Surrogate`, one ``GaussianProcessRegressor`` per response on inputs scaled
  to the unit cube and standardised outputs, kernel ``C * Matern(nu=2.5, one length per
  input) + White``: the anisotropic Matern for the smooth dependence, the white term for
  the scatter between packing seeds (each design point runs on one packing seed).  The
  hyperparameters are fitted by maximum marginal likelihood with restarts.
* Leave-one-out error: :meth:`Surrogate.loo_errors` refits each GP without each point
  (hyperparameters kept from the full fit, as is usual for LOO of a GP) and predicts it;
  reported as the RMS of the residuals in the response's units.
* Inversion: :func:`invert` minimises the expected weighted squared misfit
  ``sum_i w_i ((mu_i(x) - t_i)^2 + s_i(x)^2)`` over the box (``scipy.optimize.minimize``,
  L-BFGS-B from the best of a dense quasi-random scan), so that of two equally good
  predictions the one the surrogate is surer of wins.
* Refinement: :func:`refinement_points`, a small Latin hypercube in a box around the
  optimum (plus the optimum itself), to be run and added to the design.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np

from shapematters.errors import InputError

#: Matern smoothness: twice differentiable responses.
MATERN_NU = 2.5
#: Optimiser restarts of the marginal likelihood.
RESTARTS = 4
#: Points of the quasi-random scan that starts the inversion.
SCAN_POINTS = 2048


def latin_hypercube(lower, upper, n: int, seed: int) -> np.ndarray:
    """``n`` points of a scrambled Latin hypercube in the box [lower, upper]."""
    from scipy.stats import qmc

    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    if lower.shape != upper.shape or not (upper > lower).all():
        raise InputError("design box: every upper bound must exceed its lower bound")
    if n < 1:
        raise InputError(f"design size must be >= 1, got {n}")
    unit = qmc.LatinHypercube(d=len(lower), seed=seed).random(n)
    return qmc.scale(unit, lower, upper)


@dataclasses.dataclass
class Surrogate:
    """One GP per response column of ``y`` over inputs ``x`` in the box [lower, upper]."""

    lower: np.ndarray
    upper: np.ndarray
    seed: int = 0

    def fit(self, x, y) -> Surrogate:
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if y.ndim == 1:
            y = y[:, None]
        if len(x) != len(y) or len(x) < 3:
            raise InputError(f"a surrogate needs >= 3 design points with responses, got "
                             f"{len(x)} points and {len(y)} responses")
        if not np.isfinite(y).all():
            raise InputError("a surrogate's responses must be finite (drop failed runs first)")
        self.x_, self.y_ = x, y
        self.models_ = [self._fit_one(self._unit(x), y[:, k]) for k in range(y.shape[1])]
        return self

    def _unit(self, x) -> np.ndarray:
        return (np.asarray(x, dtype=float) - self.lower) / (self.upper - self.lower)

    def _kernel(self, dim: int):
        from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

        return (ConstantKernel(1.0, (1e-2, 1e2))
                * Matern(length_scale=np.full(dim, 0.5), length_scale_bounds=(1e-2, 1e2),
                         nu=MATERN_NU)
                + WhiteKernel(1e-2, (1e-8, 1.0)))

    def _fit_one(self, u, y, kernel=None):
        from sklearn.exceptions import ConvergenceWarning
        from sklearn.gaussian_process import GaussianProcessRegressor

        fixed = kernel is not None
        gp = GaussianProcessRegressor(kernel=kernel or self._kernel(u.shape[1]),
                                      normalize_y=True, random_state=self.seed,
                                      n_restarts_optimizer=0 if fixed else RESTARTS,
                                      optimizer=None if fixed else "fmin_l_bfgs_b")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            return gp.fit(u, y)

    def predict(self, x) -> tuple[np.ndarray, np.ndarray]:
        """(mean, standard deviation), each of shape (points, responses)."""
        u = self._unit(np.atleast_2d(x))
        out = [gp.predict(u, return_std=True) for gp in self.models_]
        return (np.column_stack([m for m, _ in out]), np.column_stack([s for _, s in out]))

    def noise_std(self) -> np.ndarray:
        """The fitted white-noise standard deviation of each response (its units)."""
        out = []
        for gp in self.models_:
            level = gp.kernel_.k2.noise_level
            out.append(np.sqrt(level) * float(np.atleast_1d(gp._y_train_std)[0]))
        return np.asarray(out)

    def loo_predictions(self) -> np.ndarray:
        """Each design point's leave-one-out prediction, shape (points, responses): the GP
        refitted without the point, its kernel hyperparameters held at the full fit's."""
        u = self._unit(self.x_)
        n = len(u)
        out = np.empty_like(self.y_)
        for k, gp in enumerate(self.models_):
            for i in range(n):
                keep = np.arange(n) != i
                model = self._fit_one(u[keep], self.y_[keep, k], kernel=gp.kernel_)
                out[i, k] = model.predict(u[i:i + 1])[0]
        return out

    def loo_errors(self) -> np.ndarray:
        """RMS leave-one-out residual of each response (its units)."""
        return np.sqrt(np.mean((self.loo_predictions() - self.y_) ** 2, axis=0))

    def describe(self) -> list[str]:
        return [str(gp.kernel_) for gp in self.models_]


def expected_misfit(surrogate: Surrogate, x, target, weights) -> np.ndarray:
    """sum_i w_i ((mu_i - t_i)^2 + s_i^2) at each point of ``x``."""
    mean, std = surrogate.predict(x)
    return ((np.asarray(weights) * ((mean - np.asarray(target))**2 + std**2)).sum(axis=1))


def invert(surrogate: Surrogate, target, weights, seed: int = 0) -> dict:
    """The parameters in the surrogate's box that minimise :func:`expected_misfit`.

    Returns ``x`` (the optimum), ``predicted`` and ``predicted_std`` there, and ``misfit``.
    """
    from scipy.optimize import minimize
    from scipy.stats import qmc

    lower, upper = surrogate.lower, surrogate.upper
    scan = qmc.scale(qmc.Sobol(d=len(lower), seed=seed).random(SCAN_POINTS), lower, upper)
    values = expected_misfit(surrogate, scan, target, weights)
    starts = scan[np.argsort(values)[:4]]

    def objective(x):
        return float(expected_misfit(surrogate, x[None, :], target, weights)[0])

    best = None
    for start in starts:
        found = minimize(objective, start, method="L-BFGS-B",
                         bounds=list(zip(lower, upper, strict=True)))
        if best is None or found.fun < best.fun:
            best = found
    mean, std = surrogate.predict(best.x[None, :])
    return {"x": best.x, "predicted": mean[0], "predicted_std": std[0],
            "misfit": float(best.fun)}


def refinement_points(optimum, lower, upper, n: int, width: float, seed: int) -> np.ndarray:
    """The optimum and ``n - 1`` Latin-hypercube points within +-``width`` of the box around it."""
    optimum = np.asarray(optimum, dtype=float)
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    half = 0.5 * width * (upper - lower)
    lo = np.maximum(lower, optimum - half)
    hi = np.minimum(upper, optimum + half)
    hi = np.where(hi > lo, hi, lo + 1e-12)
    points = [optimum[None, :]]
    if n > 1:
        points.append(latin_hypercube(lo, hi, n - 1, seed))
    return np.concatenate(points)
