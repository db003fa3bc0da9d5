"""The library's designed experiment: an anchored orthogonal-array Latin hypercube.

:func:`design` places ``n`` rocks in the unit cube of the preset's design
factors (:data:`~shapematters.descriptors.presets.DESIGN_FACTORS`); each
preset maps the coordinates onto parameter values.
"""

from __future__ import annotations

import numpy as np

from shapematters.descriptors import presets
from shapematters.errors import InputError

#: The Taguchi L18 (2^1 x 3^7) orthogonal array, levels counted from 0: every
#: pair of three-level columns shows each of the 9 level pairs exactly twice,
#: and the two-level column with any other shows each of its 6 pairs 3 times.
L18 = np.array([
    [0, 0, 0, 0, 0, 0, 0, 0],
    [0, 0, 1, 1, 1, 1, 1, 1],
    [0, 0, 2, 2, 2, 2, 2, 2],
    [0, 1, 0, 0, 1, 1, 2, 2],
    [0, 1, 1, 1, 2, 2, 0, 0],
    [0, 1, 2, 2, 0, 0, 1, 1],
    [0, 2, 0, 1, 0, 2, 1, 2],
    [0, 2, 1, 2, 1, 0, 2, 0],
    [0, 2, 2, 0, 2, 1, 0, 1],
    [1, 0, 0, 2, 2, 1, 1, 0],
    [1, 0, 1, 0, 0, 2, 2, 1],
    [1, 0, 2, 1, 1, 0, 0, 2],
    [1, 1, 0, 1, 2, 0, 2, 1],
    [1, 1, 1, 2, 0, 1, 0, 2],
    [1, 1, 2, 0, 1, 2, 1, 0],
    [1, 2, 0, 2, 1, 2, 0, 1],
    [1, 2, 1, 0, 2, 0, 1, 2],
    [1, 2, 2, 1, 0, 1, 2, 0],
])


#: Anchored runs of the L18 design: ``{row: {factor: sub-level}}``, sub-level
#: 0 the lowest of the row's level and -1 the highest (see :func:`design`).
#: Row 0 (every factor at its lowest value) is the smoothest, most compact
#: rock: convex, unscooped, the least angular, as the paper's rock_011
#: ("smooth and convex", Rnd 1.000, AI 0.018); it becomes rock_011
#: (:data:`SMOOTH_ROCK`).  Row 10 (levels 1 0 1 0 0 2 2 1) is the next most
#: compact rock, thick everywhere (low relief and cage jitter), nearly smooth
#: and scooped as deep as the range allows: the deepest concavity, which
#: cannot exceed the distance from the rock's centre to its convex hull.
DESIGN_ANCHORS = {
    0: {factor: 0 for factor in presets.DESIGN_FACTORS},
    10: {"moment_ratio": 1, "flatness": 0, "worley_relief": 1, "cage_jitter": 1,
         "scoop_depth_mm": -1, "fbm_relief": 0},
}
#: Rock number (1-based) that receives the design's anchored row 0, the
#: smooth convex specimen of the paper's Figures 5 and 6.
SMOOTH_ROCK = 11


def design(n: int, seed: int, candidates: int = 2000) -> tuple[np.ndarray, str]:
    """Design points of ``n`` rocks over :data:`~presets.DESIGN_FACTORS`: ``(u, method)``.

    ``u`` is ``(n, 8)`` in [0, 1]: in every column the ``n`` equally spaced
    levels ``0, 1/(n-1), ..., 1``, so each factor's range is covered end to end
    (a lattice Latin hypercube; ``u = 0.5`` when ``n = 1``).

    When ``n`` is a multiple of 18 each candidate is an **orthogonal-array-based
    Latin hypercube** (Tang 1993): ``n / 18`` stacked copies of the L18 array
    (columns in the order of ``DESIGN_FACTORS``), and within each column the
    ``m`` runs at a level get a random permutation of that level's ``m``
    sub-levels, so every pair of three-level factors still meets in all 9
    combinations of thirds (compact *and* deeply pitted rocks exist, rods with
    every roughness).  The runs in :data:`DESIGN_ANCHORS` (first copy) get
    fixed sub-levels, so the library always holds the smoothest compact rock
    and the most deeply scooped one of its ranges.  Otherwise a candidate is a
    random Latin hypercube.

    Of ``candidates`` candidates the **maximin** one (largest smallest distance
    between two design points; Johnson, Moore & Ylvisaker 1990) in the plane of
    the two proportion factors ``moment_ratio`` and ``flatness`` is kept (ties:
    maximin in all eight), which pushes rocks into that plane's corners, the
    extremes of the paper's ranges of I3/I1 and c/a.  Rows are then shuffled
    so that rock numbers carry no order, except that the anchored smooth
    convex run is rock :data:`SMOOTH_ROCK` (11).  Everything is drawn from
    ``numpy.random.default_rng(seed)``.
    """
    from scipy.spatial.distance import pdist

    if n < 1:
        raise InputError(f"a library needs at least one rock, got n = {n}")
    k = len(presets.DESIGN_FACTORS)
    if n == 1:
        return np.full((1, k), 0.5), "single rock at the centre of every range"
    rng = np.random.default_rng(seed)
    orthogonal = n % len(L18) == 0
    shape = [presets.DESIGN_FACTORS.index(f) for f in ("moment_ratio", "flatness")]
    best, best_distance = None, (-np.inf, -np.inf)
    for _ in range(candidates):
        if orthogonal:
            strata = _orthogonal_strata(n, rng)
        else:
            strata = np.argsort(rng.random((n, k)), axis=0)
        u = strata / (n - 1.0)
        distance = (pdist(u[:, shape]).min(), pdist(u).min())
        if distance > best_distance:
            best, best_distance = u, distance
    method = (f"orthogonal-array Latin hypercube (L18 x {n // len(L18)}, anchored)"
              if orthogonal else "Latin hypercube")
    order = rng.permutation(n)
    if orthogonal:
        # the smooth convex anchor (row 0) becomes rock SMOOTH_ROCK
        here = int(np.flatnonzero(order == 0)[0])
        order[[here, SMOOTH_ROCK - 1]] = order[[SMOOTH_ROCK - 1, here]]
    return best[order], f"{method}, lattice levels, maximin of {candidates}"


def _orthogonal_strata(n: int, rng: np.random.Generator) -> np.ndarray:
    """Sub-level index (0..n-1) of every run and factor for one OA-LHS candidate."""
    levels = np.tile(L18, (n // len(L18), 1))
    strata = np.empty_like(levels)
    for j, factor in enumerate(presets.DESIGN_FACTORS):
        n_levels = levels[:, j].max() + 1
        per_level = n // n_levels
        for level in range(n_levels):
            rows = np.flatnonzero(levels[:, j] == level)
            order = rng.permutation(per_level)
            for row, fixed in DESIGN_ANCHORS.items():
                if factor in fixed and levels[row, j] == level:
                    # Swap so that the anchored run gets the fixed sub-level.
                    where = int(np.flatnonzero(rows == row)[0])
                    target = fixed[factor] % per_level
                    other = int(np.flatnonzero(order == target)[0])
                    order[[where, other]] = order[[other, where]]
            strata[rows, j] = level * per_level + order
    return strata
