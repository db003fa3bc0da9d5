"""The bond rule every packing shares: neighbours within a gap tolerance are bonded.

ESyS-Particle's BrittleBeam bond (REFERENCE 4.1) and our engine's default take
the rest length r_i + r_j, so a bonded pair that does not touch starts
stressed.  Packings meant for that law therefore bond only pairs that touch:
GenGeo bonds pairs within 1e-5 (model units) of touching, and our packer
(version 2, :mod:`shapematters.backends.packing`) closes every bonded gap to
within :data:`TOUCH_TOLERANCE` and keeps unbonded neighbours at least
``UNBONDED_CLEARANCE = 1e-4`` (r_i + r_j) apart, so that :func:`touching_pairs`
and ``find_bonds`` with any tolerance between the two return its bond list.
"""

from __future__ import annotations

import numpy as np

#: Default gap tolerance of user packings without bonds (Specimen.from_packing, .geo/CSV
#: readers), as a fraction of the pair's mean radius.  0.05 bonds pairs that do not touch,
#: which ESyS's rest length r_i + r_j prestresses (the engine then warns).  The value meant
#: to replace it is GenGeo's rule, 1e-4 (GenGeo: 1e-5 model units on radii of ~0.1-1): it
#: bonds touching and overlapping pairs only and returns packing version 2's bond lists
#: exactly (their bonds touch within 2e-6 mean radii, unbonded pairs keep 2e-4 apart).
DEFAULT_GAP_TOLERANCE = 0.05
#: Two spheres touch when |d - (r_i + r_j)| <= TOUCH_TOLERANCE (r_i + r_j): the bond
#: pre-strain is then below 1e-6, 3e-4 of the placeholder material's tensile break
#: strain (3.3e-3) and far below the engine's PrestressWarning level (0.1 of it).
TOUCH_TOLERANCE = 1e-6


def find_bonds(centres: np.ndarray, radii: np.ndarray,
               gap_tolerance: float = DEFAULT_GAP_TOLERANCE) -> np.ndarray:
    """Pairs ``(i, j)``, ``i < j``, whose surface gap is at most ``gap_tolerance`` mean radii.

    gap_ij = |x_i - x_j| - (r_i + r_j)  <=  gap_tolerance * (r_i + r_j) / 2

    Overlapping pairs (negative gap) are bonded too.  Units are whatever
    ``centres`` and ``radii`` share.  Returned sorted lexicographically, int64,
    shape (m, 2), so the same packing always gives the same bond list.
    """
    from scipy.spatial import cKDTree

    centres = np.ascontiguousarray(centres, dtype=float)
    radii = np.ascontiguousarray(radii, dtype=float)
    if len(centres) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    reach = 2.0 * radii.max() * (1.0 + 0.5 * gap_tolerance)
    pairs = cKDTree(centres).query_pairs(reach, output_type="ndarray").astype(np.int64)
    if len(pairs) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    i, j = pairs[:, 0], pairs[:, 1]
    dist = np.linalg.norm(centres[i] - centres[j], axis=1)
    rsum = radii[i] + radii[j]
    keep = dist - rsum <= gap_tolerance * 0.5 * rsum
    pairs = np.sort(pairs[keep], axis=1)
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    return np.ascontiguousarray(pairs[order])


def touching_pairs(centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Pairs with d_ij - (r_i + r_j) <= TOUCH_TOLERANCE (r_i + r_j), as :func:`find_bonds`.

    ``find_bonds(centres, radii, 2 * TOUCH_TOLERANCE)``: touching and
    overlapping pairs.  On a packing whose pairs touch or keep a clearance (our
    version 2, GenGeo) these are exactly the pairs that touch.
    """
    return find_bonds(centres, radii, 2.0 * TOUCH_TOLERANCE)
