"""Dense random polydisperse sphere packing of any closed mesh.

The packing is the part of a specimen that every backend breaks, so it is made
once, here, deterministically from a seed.

Algorithm ``"grow-relax"`` (version :data:`PACKING_VERSION` = "2")
-------------------------------------------------------------------
A radius-expansion packing in the manner of PFC's radius expansion method,
with geometric (not dynamic) overlap removal:

1. **Resolution.**  The mean radius is ``r_mean = h0 / (2 particles_across)``
   (h0 the mesh height along z) or ``mean_radius_mm``.  Radii are uniform on
   ``[r_min, r_max]`` with ``r_max / r_min = radius_ratio`` and
   ``(r_min + r_max) / 2 = r_mean``.
2. **Count.**  ``N = round((1 - porosity) (V - delta S) / <v>)`` with V and S
   the mesh volume and area, ``delta = WALL_DEFICIT r_mean`` the solid deficit
   of the layer against a surface and
   ``<v> = E[4/3 pi r^3] = pi (r_max^4 - r_min^4) / (3 (r_max - r_min))``:
   ``porosity`` is the target of the *bulk*, away from the surface.
3. **Seeding.**  Radii drawn from ``numpy.random.default_rng(seed)``; centres
   uniform in the body, each at least ``s0 r`` inside the surface, with the
   radius scale ``s0`` such that the seeded solid fraction is 0.30.
4. **Growth.**  The radius scale ``s`` rises from ``s0`` to 1 in
   :data:`_GROWTH_STAGES` steps; at each, over-relaxed Gauss-Seidel sweeps
   remove overlaps until none exceeds 3 %.  A sweep visits every particle i
   (in cell order) and moves it by

       dx_i = omega [ sum_j n_ij max(0, s (r_i + r_j) - d_ij) / 2
                      + n_w max(0, s r_i - phi(x_i)) ]

   with ``n_ij`` the unit vector from j to i, ``phi`` the exact signed distance
   to the mesh (positive inside), ``n_w`` its inward normal and ``omega`` =
   :data:`_SOR_FACTOR`: each pair shares its overlap equally, the wall is
   immovable.  A step is capped at a quarter of ``r_min`` so that a particle
   never jumps through the surface.  Pairs come from Verlet lists.
5. **Relaxation** at ``s = 1`` until no overlap exceeds ``overlap_tolerance``
   (pairs: relative to the pair's mean radius; surface: relative to r_i).
   Where the relaxation stalls (jammed), the most overlapped particle of each
   stalled neighbourhood is removed (at most 0.3 % per check, every 60
   sweeps) and counted in ``info["dropped"]``.
6. **Clean-up and bond selection.**  Particles still violating a tolerance
   are removed.  Bonds are selected among neighbours with a gap of at most
   :data:`MAX_SELECTION_GAP_TOLERANCE` mean radii: the
   :data:`TARGET_BONDS_PER_PARTICLE` ``n`` pairs of smallest gap (GenGeo-like
   coordination), and for any particle left with fewer than
   :data:`MIN_SELECTED_BONDS`, its next smallest gaps.  Only the largest
   bonded cluster is kept (floating particles are dropped and counted).
7. **Closing** (new in version 2).  ESyS-Particle's BrittleBeam bond has the
   rest length r_i + r_j (REFERENCE 4.1), so a bonded pair that does not
   touch starts stressed (version 1's bonds, within 0.05 mean radii, started
   stretched up to 7x the tensile break strain).  GenGeo places its
   particles touching; here the selected gaps are closed by a constrained
   relaxation, position-based projection (Mueller et al. 2007, *Position
   based dynamics*) in over-relaxed Gauss-Seidel sweeps (:func:`_close`):
   every bond is projected onto d_ij = r_i + r_j, every unbonded neighbour
   onto d_ij >= (1 + :data:`UNBONDED_CLEARANCE`) (r_i + r_j), every sphere
   into the surface; the centres *and the radii* move (a radius has the same
   inverse mass as a centre, radii stay in [r_min, r_max]).  Freeing the
   radii is what makes the closing fast and rarely frustrated: a cluster of k
   bonded spheres has 4k - 6 degrees of freedom instead of 3k - 6 (five
   mutually touching spheres exist, five equal ones do not).  The sweeps
   stop when every relative error is below 1e-9; every 50 sweeps a stall
   (the largest bond error not halved) marks a frustrated loop and its worst
   bond is dropped (``info["bonds_dropped_by_closing"]``).  Then the bonds
   are *exactly* the touching pairs, |d_ij - (r_i + r_j)| <=
   :data:`~shapematters.backends.bonds.TOUCH_TOLERANCE` (r_i + r_j) = 1e-6:
   :func:`~shapematters.backends.bonds.touching_pairs` (or ``find_bonds``
   with any gap tolerance between 2e-6 and 2e-4 mean radii) on the output
   returns the same list.  Particles are stored in cell order.
8. **Checks.**  Every centre is tested exactly against the mesh; before
   packing, a :class:`ThinFeatureWarning` is raised when more than
   :data:`THIN_VOLUME_FRACTION` of the body's volume lies in features (plates,
   rods, fins) thinner than ``thin_diameters`` mean particle diameters: local
   thickness as in Hildebrand & Ruegsegger (1997), from a morphological
   opening of a voxelisation, counted around thin ridges of the depth map so
   that convex edges and corners do not count (see :func:`_thin_fraction`).

Geometry is exact on the triangles: the signed distance is the distance to
the closest point on the closest triangle (Ericson 2005, *Real-Time Collision
Detection*, 5.1.5), found through a uniform grid of triangle bins, with the
side from angle-weighted pseudonormals (Baerentzen & Aanaes 2005) or, far from
the surface, from the parity of the crossings of a ray along +z.

Measured, version 2 (numba cache warm, the shared 2-core machine at load
average ~10; seed 1 unless stated; max |d - (r_i + r_j)| / (r_i + r_j) over
bonds; every centre inside (trimesh), no unbonded overlap, no bond dropped
by the closing, which converged in every case):

=====================  =======  =====  ==========  =======  ========  =========
specimen               n        bonds  max bond    closing  max gap   max dr/r
                                / n    error       sweeps   before    (radii)
=====================  =======  =====  ==========  =======  ========  =========
disk 12 across          534     2.26   7.5e-10     209      0.050     0.028
disk 18 across         1910     2.46   1.1e-09     266      0.050     0.054
rock_004 12 across     1796     2.47   9.2e-10     284      0.050     0.052
rock_011 12 across      880     2.40   6.3e-10     258      0.050     0.040
rock_019 12 across      533     2.27   7.8e-10     255      0.050     0.033
D20 x H10 flat, 18 ac. 16251    2.52   8.7e-10     255      0.050     0.054
=====================  =======  =====  ==========  =======  ========  =========

("disk" is the library's Brazilian disk, h0 = D = 20 mm; the rocks are the
specimen library's; the flat disk stands on its face, h0 = 10 mm, seed 0.)
The gap before closing is in mean radii.  The flat disk packs in 12.3 s
against version 1's 10.9 s in the same run (1.13x; 1.26x in a second run,
24.5 s against 19.4 s at load 10; version 1 took 10 s on the idle machine).
Bonds per particle are below the target 2.4 on coarse packings because of
the surface: there the selection reaches its cap.  With ``radius_ratio=1``
the radii cannot move and the closing is slow and often frustrated (a cube
at 7 across: not converged in 3000 sweeps, 46 of 769 bonds dropped and 35 of
320 particles removed so that the bonds still touch).
Version 1 (the same relaxation, bonds within 0.05 mean radii, no closing):
the flat disk at 41.6 across, 207 211 particles in 2.5 min; a 14 336-face
generated rock at 12 across, 1 779 particles, in 4 s.

Units: the mesh is in mm; the returned packing is in metres.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from shapematters.backends.bonds import TOUCH_TOLERANCE, find_bonds, touching_pairs
from shapematters.errors import InputError, MeshError
from shapematters.units import MM

PACKING_ALGORITHM = "grow-relax"
PACKING_VERSION = "2"

#: r_max / r_min of the uniform radius distribution (GenGeo packings use 2-5).
DEFAULT_RADIUS_RATIO = 3.0
#: Target bulk porosity (away from the surface) of the packing.
DEFAULT_POROSITY = 0.38
#: Largest allowed overlap r_i + r_j - d_ij, relative to the pair's mean radius,
#: and largest allowed protrusion through the surface, relative to the radius.
DEFAULT_OVERLAP_TOLERANCE = 2e-3
#: Bond selection of packing version 2: after the relaxation the neighbour pairs with the
#: smallest gaps are bonded, as many as TARGET_BONDS_PER_PARTICLE per particle (GenGeo's
#: packings of the D20 x H10 disk have 2.3; random dense packings touch 2.2-2.6 neighbours
#: each), but no pair with a gap above MAX_SELECTION_GAP_TOLERANCE mean radii; then
#: their gaps are closed.  The gap tolerance this amounts to is in info["gap_tolerance"]
#: (0.008 on the disk at 18 across and 16 000 particles; coarse packings, with more
#: particles at the surface, reach the cap: 2.26 bonds per particle on the 530-particle disk).
TARGET_BONDS_PER_PARTICLE = 2.4
MAX_SELECTION_GAP_TOLERANCE = 0.05
#: Particles with fewer selected bonds get their next-nearest neighbours (within the cap).
MIN_SELECTED_BONDS = 3
#: Smallest gap left between unbonded neighbours, relative to r_i + r_j (2e-4 mean radii):
#: larger than any bond's |gap| (TOUCH_TOLERANCE) and than find_bonds' default, so the
#: bond list is the same for any gap tolerance between the two.
UNBONDED_CLEARANCE = 1e-4
#: Resolution limits: fewer diameters than this across h0 is not a packing.
MIN_PARTICLES_ACROSS = 3.0
#: Refuse packings with more particles than this (override with max_particles=).
DEFAULT_MAX_PARTICLES = 500_000
#: Local thickness threshold (in mean particle diameters) of the thin-feature check
DEFAULT_THIN_DIAMETERS = 2.0
#: Warn when more than this fraction of the body is thinner than the threshold.
THIN_VOLUME_FRACTION = 0.02

#: Solid deficit of the layer against a surface, in mean radii: a packing whose
#: bulk has solid fraction phi has phi (V - WALL_DEFICIT r_mean S) of solid in V.
#: Measured: 0.47 on the D20 x H10 disk at 16 particles across (bulk by Monte
#: Carlo at depth > 2 r_mean).
WALL_DEFICIT = 0.47

_SEED_SOLID_FRACTION = 0.30  # solid fraction of the seeded (shrunk) spheres
_GROWTH_STAGES = 6  # radius-scale steps from s0 to 1
_STAGE_SWEEPS = 300  # sweep cap per stage
_STAGE_TOLERANCE = 0.03  # overlap accepted at the end of a growth stage
_FINAL_CHUNK = 60  # sweeps between jam checks at full size
_JAM_REMOVAL_FRACTION = 0.003  # at most this fraction removed per jam check
_CLOSE_SKIN = 0.2  # Verlet skin of the closing, in r_min
_CLOSE_CHUNK = 50  # closing sweeps between checks for stalled (frustrated) bonds
_CLOSE_STALL = 0.5  # a chunk that does not halve the largest bond error has stalled
_CLOSE_DROP_FRACTION = 0.003  # at most this fraction of the bonds dropped per check
_CLOSE_TARGET = 1e-9  # relative error (of r_i + r_j) at which the closing stops
_CLOSE_SOR_FACTOR = 1.8  # over-relaxation of the bond projections
_CLOSE_WALL_SOR = 1.5  # over-relaxation of the surface projections
_CLOSE_RADIUS_WEIGHT = 1.0  # inverse "mass" of a radius against a centre's in the closing
_CLOSE_MAX_SWEEPS = 3000
_SOR_FACTOR = 1.8  # over-relaxation of the Gauss-Seidel steps (measured fastest of 1-1.9)
_DEFAULT_MAX_SWEEPS = 3000
_VOXEL_BUDGET = 4_000_000


class ThinFeatureWarning(UserWarning):
    """Parts of the mesh are thinner than a few particle diameters: poorly resolved."""


@dataclasses.dataclass(frozen=True, eq=False)
class Packing:
    """A bonded sphere packing.

    Attributes
    ----------
    centres_m : (n, 3) float64, m
    radii_m : (n,) float64, m
    bonds : (m, 2) int64
        Pairs ``i < j`` within the gap tolerance, sorted (see :func:`find_bonds`).
    info : dict
        How it was made and how good it is (see :func:`pack_mesh`).
    """

    centres_m: np.ndarray
    radii_m: np.ndarray
    bonds: np.ndarray
    info: dict


# ----------------------------------------------------------------------------- the mesh
def resting_mesh(mesh_or_path, units: str = "mm", rest: bool = True):
    """Load a closed mesh and put it in its most stable resting pose.

    Parameters
    ----------
    mesh_or_path : trimesh.Trimesh or path
        Validated by :func:`shapematters.descriptors.meshio.load_mesh` (closed,
        manifold, one body, consistent winding, positive volume; one-line
        :class:`~shapematters.errors.MeshError` otherwise).  Never modified.
    units : str
        Length unit of the input; the result is in mm.
    rest : bool
        True: the most stable pose of :func:`shapematters.descriptors.library.rest`
        (highest quasi-static probability), on z = 0 with the centre of mass on
        the z axis.  False: the mesh as it is (the specimen library writes its
        meshes already resting), only translated along z onto z = 0 if needed.

    Returns
    -------
    (mesh, pose, name)
        The mesh in mm (a copy), a pose record (``criterion``, ``probability``,
        ``transform_mm``: the 4x4 transform applied, mm) and a default specimen
        name (the file stem, or "specimen").
    """
    from shapematters.descriptors.meshio import load_mesh

    is_path = isinstance(mesh_or_path, (str, Path))
    mesh = load_mesh(mesh_or_path, units=units)
    name = Path(mesh_or_path).stem if is_path else "specimen"
    if rest:
        mesh, transform, pose = _rest(mesh)
    else:
        transform = np.eye(4)
        transform[2, 3] = -float(mesh.bounds[0, 2])
        if transform[2, 3] != 0.0:
            mesh.apply_transform(transform)
        pose = {"criterion": "as given (rest=False), lowest point moved to z = 0",
                "probability": None}
    pose["transform_mm"] = np.asarray(transform, dtype=float).tolist()
    return mesh, pose, name


def _rest(mesh):
    """(rested mesh, 4x4 transform, pose record) from the specimen library's pose code."""
    from shapematters.descriptors.library import POSE_CRITERION
    from shapematters.descriptors.library import rest as rest_pose

    rested, transform, probability = rest_pose(mesh)
    return rested, transform, {"criterion": POSE_CRITERION, "probability": float(probability)}


# ----------------------------------------------------------------------------- exact geometry
@njit(cache=True, error_model="numpy")
def _closest_point_triangle(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Closest point q on triangle abc to p (Ericson 2005, 5.1.5).

    Returns (qx, qy, qz, feature) with feature 0, 1, 2 for the vertices a, b,
    c, 3, 4, 5 for the edges ab, ac, bc and 6 for the face interior.
    """
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return ax, ay, az, 0
    bpx, bpy, bpz = px - bx, py - by, pz - bz
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return bx, by, bz, 1
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        return ax + v * abx, ay + v * aby, az + v * abz, 3
    cpx, cpy, cpz = px - cx, py - cy, pz - cz
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return cx, cy, cz, 2
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        return ax + w * acx, ay + w * acy, az + w * acz, 4
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return bx + w * (cx - bx), by + w * (cy - by), bz + w * (cz - bz), 5
    denom = 1.0 / (va + vb + vc)
    v = vb * denom
    w = vc * denom
    return ax + abx * v + acx * w, ay + aby * v + acy * w, az + abz * v + acz * w, 6


@njit(cache=True, error_model="numpy")
def _bin_triangles(tri, origin, size, shape, touch_test):
    """CSR lists of the triangles meeting each bin of a uniform grid.

    A triangle is listed in every bin its bounding box overlaps; with
    ``touch_test`` only in those whose circumscribed sphere it meets (distance
    from the bin centre to the triangle <= half the bin diagonal), which keeps
    large triangles out of bins they do not reach.  Any triangle containing a
    point of a bin is listed in that bin either way.
    """
    nx, ny, nz = shape[0], shape[1], shape[2]
    n_tri = tri.shape[0]
    lo_idx = np.empty((n_tri, 3), dtype=np.int64)
    hi_idx = np.empty((n_tri, 3), dtype=np.int64)
    half_diag2 = 0.25 * (size[0] ** 2 + size[1] ** 2 + size[2] ** 2) * (1.0 + 1e-9)
    counts = np.zeros(nx * ny * nz + 1, dtype=np.int64)
    for sweep in range(2):  # count, then fill
        if sweep == 1:
            for b in range(nx * ny * nz):
                counts[b + 1] += counts[b]
            items = np.empty(counts[-1], dtype=np.int64)
            fill = counts[:-1].copy()
        else:
            items = np.empty(0, dtype=np.int64)
            fill = np.empty(0, dtype=np.int64)
        for t in range(n_tri):
            if sweep == 0:
                for a in range(3):
                    lo = min(tri[t, 0, a], tri[t, 1, a], tri[t, 2, a])
                    hi = max(tri[t, 0, a], tri[t, 1, a], tri[t, 2, a])
                    lo_idx[t, a] = min(max(int(math.floor((lo - origin[a]) / size[a])), 0),
                                       shape[a] - 1)
                    hi_idx[t, a] = min(max(int(math.floor((hi - origin[a]) / size[a])), 0),
                                       shape[a] - 1)
            for i in range(lo_idx[t, 0], hi_idx[t, 0] + 1):
                for j in range(lo_idx[t, 1], hi_idx[t, 1] + 1):
                    for k in range(lo_idx[t, 2], hi_idx[t, 2] + 1):
                        if touch_test:
                            px = origin[0] + (i + 0.5) * size[0]
                            py = origin[1] + (j + 0.5) * size[1]
                            pz = origin[2] + (k + 0.5) * size[2]
                            qx, qy, qz, f = _closest_point_triangle(
                                px, py, pz, tri[t, 0, 0], tri[t, 0, 1], tri[t, 0, 2],
                                tri[t, 1, 0], tri[t, 1, 1], tri[t, 1, 2],
                                tri[t, 2, 0], tri[t, 2, 1], tri[t, 2, 2])
                            if (px - qx) ** 2 + (py - qy) ** 2 + (pz - qz) ** 2 > half_diag2:
                                continue
                        b = (i * ny + j) * nz + k
                        if sweep == 0:
                            counts[b + 1] += 1
                        else:
                            items[fill[b]] = t
                            fill[b] += 1
    return counts, items


@njit(cache=True, error_model="numpy")
def _inside_parity(px, py, pz, tri, col_origin, col_size, col_shape, col_start, col_items):
    """True when p is inside: odd number of crossings of the ray p + t e_z, t > 0.

    A ray through an edge or a vertex (a zero edge function) is ambiguous; the
    point is then nudged by a tiny, fixed, irrational offset and tested again.
    """
    for attempt in range(4):
        qx = px + attempt * 1.3247179572447e-7 * col_size[0]
        qy = py + attempt * 0.7548776662467e-7 * col_size[1]
        i = int(math.floor((qx - col_origin[0]) / col_size[0]))
        j = int(math.floor((qy - col_origin[1]) / col_size[1]))
        if i < 0 or j < 0 or i >= col_shape[0] or j >= col_shape[1]:
            return False
        b = i * col_shape[1] + j
        crossings = 0
        ambiguous = False
        for n in range(col_start[b], col_start[b + 1]):
            t = col_items[n]
            ax, ay, az = tri[t, 0, 0], tri[t, 0, 1], tri[t, 0, 2]
            bx, by, bz = tri[t, 1, 0], tri[t, 1, 1], tri[t, 1, 2]
            cx, cy, cz = tri[t, 2, 0], tri[t, 2, 1], tri[t, 2, 2]
            w0 = (bx - qx) * (cy - qy) - (by - qy) * (cx - qx)
            w1 = (cx - qx) * (ay - qy) - (cy - qy) * (ax - qx)
            w2 = (ax - qx) * (by - qy) - (ay - qy) * (bx - qx)
            if (w0 > 0.0 and w1 > 0.0 and w2 > 0.0) or (w0 < 0.0 and w1 < 0.0 and w2 < 0.0):
                area = w0 + w1 + w2
                z = (w0 * az + w1 * bz + w2 * cz) / area
                if z > pz:
                    crossings += 1
            elif (w0 == 0.0 or w1 == 0.0 or w2 == 0.0) and not (
                    (w0 > 0.0 or w1 > 0.0 or w2 > 0.0) and (w0 < 0.0 or w1 < 0.0 or w2 < 0.0)):
                ambiguous = True
                break
        if not ambiguous:
            return crossings % 2 == 1
    return crossings % 2 == 1


@njit(cache=True, error_model="numpy")
def _signed_distance_point(px, py, pz, cutoff, rescue, tri, pseudo, tri_sphere, bin_origin,
                           bin_size, bin_shape, bin_start, bin_items, col_origin, col_size,
                           col_shape, col_start, col_items):
    """Exact signed distance (positive inside) to the mesh, and the inward unit normal.

    The closest point q is searched among the triangles binned within
    ``cutoff`` of p; the side comes from the angle-weighted pseudonormal N of
    the feature (face, edge or vertex) q lies on: p is inside when
    (p - q) . N < 0 (Baerentzen & Aanaes 2005, exact for closed manifolds).
    Beyond ``cutoff`` the distance is reported as +-cutoff (normal 0), the side
    coming from ray parity; with ``rescue``, a point outside with nothing
    within ``cutoff`` is searched again over every triangle, so that it always
    gets a way back in.
    ``cutoff <= 0`` returns only the side (+-1).
    """
    best = cutoff * cutoff
    qbx, qby, qbz = px, py, pz
    best_t = -1
    best_f = 0
    inside = True
    i0 = max(int(math.floor((px - cutoff - bin_origin[0]) / bin_size[0])), 0)
    i1 = min(int(math.floor((px + cutoff - bin_origin[0]) / bin_size[0])), bin_shape[0] - 1)
    j0 = max(int(math.floor((py - cutoff - bin_origin[1]) / bin_size[1])), 0)
    j1 = min(int(math.floor((py + cutoff - bin_origin[1]) / bin_size[1])), bin_shape[1] - 1)
    k0 = max(int(math.floor((pz - cutoff - bin_origin[2]) / bin_size[2])), 0)
    k1 = min(int(math.floor((pz + cutoff - bin_origin[2]) / bin_size[2])), bin_shape[2] - 1)
    ic = int(math.floor((px - bin_origin[0]) / bin_size[0]))
    jc = int(math.floor((py - bin_origin[1]) / bin_size[1]))
    kc = int(math.floor((pz - bin_origin[2]) / bin_size[2]))
    # attempt 0 searches the bins within the cutoff; attempt 1 (nothing found)
    # finds the side and, for a point outside with rescue, searches every bin.
    for attempt in range(2):
        if attempt == 1:
            if best_t >= 0:
                break
            inside = _inside_parity(px, py, pz, tri, col_origin, col_size, col_shape,
                                    col_start, col_items)
            if inside or not rescue or cutoff <= 0.0:
                break
            best = np.inf
            i0, j0, k0 = 0, 0, 0
            i1, j1, k1 = bin_shape[0] - 1, bin_shape[1] - 1, bin_shape[2] - 1
        elif cutoff <= 0.0:
            continue
        # phase 0 visits p's own bin, to find a close triangle early; phase 1 the
        # others, skipping bins and triangles (bounding spheres) farther than the best.
        for phase in range(2):
            for i in range(i0, i1 + 1):
                gx = max(bin_origin[0] + i * bin_size[0] - px, 0.0,
                         px - bin_origin[0] - (i + 1) * bin_size[0])
                for j in range(j0, j1 + 1):
                    gy = max(bin_origin[1] + j * bin_size[1] - py, 0.0,
                             py - bin_origin[1] - (j + 1) * bin_size[1])
                    for k in range(k0, k1 + 1):
                        own = i == ic and j == jc and k == kc
                        if own != (phase == 0):
                            continue
                        gz = max(bin_origin[2] + k * bin_size[2] - pz, 0.0,
                                 pz - bin_origin[2] - (k + 1) * bin_size[2])
                        if gx * gx + gy * gy + gz * gz >= best:
                            continue
                        b = (i * bin_shape[1] + j) * bin_shape[2] + k
                        for n in range(bin_start[b], bin_start[b + 1]):
                            t = bin_items[n]
                            lower = math.sqrt((px - tri_sphere[t, 0]) ** 2
                                              + (py - tri_sphere[t, 1]) ** 2
                                              + (pz - tri_sphere[t, 2]) ** 2) - tri_sphere[t, 3]
                            if lower > 0.0 and lower * lower >= best:
                                continue
                            qx, qy, qz, f = _closest_point_triangle(
                                px, py, pz, tri[t, 0, 0], tri[t, 0, 1], tri[t, 0, 2],
                                tri[t, 1, 0], tri[t, 1, 1], tri[t, 1, 2],
                                tri[t, 2, 0], tri[t, 2, 1], tri[t, 2, 2])
                            d2 = (px - qx) ** 2 + (py - qy) ** 2 + (pz - qz) ** 2
                            if d2 < best:
                                best = d2
                                qbx, qby, qbz = qx, qy, qz
                                best_t = t
                                best_f = f
    if best_t < 0:
        side = 1.0 if inside else -1.0
        if cutoff <= 0.0:
            return side, 0.0, 0.0, 0.0
        return side * cutoff, 0.0, 0.0, 0.0
    ex, ey, ez = px - qbx, py - qby, pz - qbz
    side = (ex * pseudo[best_t, best_f, 0] + ey * pseudo[best_t, best_f, 1]
            + ez * pseudo[best_t, best_f, 2])
    sign = 1.0 if side < 0.0 else -1.0
    dist = math.sqrt(best)
    if dist <= 0.0:  # on the surface: the inward normal is minus the feature's pseudonormal
        nx, ny, nz = pseudo[best_t, best_f, 0], pseudo[best_t, best_f, 1], pseudo[best_t, best_f, 2]
        norm = math.sqrt(nx * nx + ny * ny + nz * nz)
        return 0.0, -nx / norm, -ny / norm, -nz / norm
    return sign * dist, sign * ex / dist, sign * ey / dist, sign * ez / dist


@njit(cache=True, error_model="numpy")
def _signed_distances(points, cutoff, tri, pseudo, tri_sphere, bin_origin, bin_size, bin_shape,
                      bin_start, bin_items, col_origin, col_size, col_shape, col_start,
                      col_items):
    """:func:`_signed_distance_point` over an (n, 3) array; cutoff 0 gives only the side."""
    out = np.empty(points.shape[0])
    for p in range(points.shape[0]):
        out[p] = _signed_distance_point(
            points[p, 0], points[p, 1], points[p, 2], cutoff, False, tri, pseudo, tri_sphere,
            bin_origin, bin_size, bin_shape, bin_start, bin_items, col_origin, col_size, col_shape,
            col_start, col_items)[0]
    return out


def _pseudonormals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(m, 7, 3) outward pseudonormals per face: vertices a, b, c; edges ab, ac, bc; face.

    Vertex normals are angle-weighted sums of the incident face normals, edge
    normals the sums of the two adjacent face normals (Baerentzen & Aanaes 2005).
    """
    tri = vertices[faces]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    angles = np.empty((len(faces), 3))
    for corner in range(3):
        u = tri[:, (corner + 1) % 3] - tri[:, corner]
        w = tri[:, (corner + 2) % 3] - tri[:, corner]
        cosine = np.einsum("ij,ij->i", u, w) / (np.linalg.norm(u, axis=1)
                                                * np.linalg.norm(w, axis=1))
        angles[:, corner] = np.arccos(np.clip(cosine, -1.0, 1.0))
    vertex_normals = np.zeros((len(vertices), 3))
    for corner in range(3):
        np.add.at(vertex_normals, faces[:, corner], angles[:, corner, None] * normals)
    edges = np.sort(faces[:, [[0, 1], [0, 2], [1, 2]]], axis=2).reshape(-1, 2)
    _, inverse = np.unique(edges, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    edge_sum = np.zeros((inverse.max() + 1, 3))
    np.add.at(edge_sum, inverse, np.repeat(normals, 3, axis=0))
    pseudo = np.empty((len(faces), 7, 3))
    pseudo[:, 0:3] = vertex_normals[faces]
    pseudo[:, 3:6] = edge_sum[inverse].reshape(-1, 3, 3)
    pseudo[:, 6] = normals
    return np.ascontiguousarray(pseudo)


class _MeshDistance:
    """Exact signed distance to a closed triangle mesh (in the mesh's units)."""

    def __init__(self, mesh, bin_size: float):
        vertices = np.asarray(mesh.vertices, dtype=np.float64)
        faces = np.asarray(mesh.faces, dtype=np.int64)
        self.tri = np.ascontiguousarray(vertices[faces])  # (m, 3, 3)
        self.pseudo = _pseudonormals(vertices, faces)
        centroid = self.tri.mean(axis=1)
        self.tri_sphere = np.ascontiguousarray(np.column_stack(
            [centroid, np.linalg.norm(self.tri - centroid[:, None], axis=2).max(axis=1)
             * (1.0 + 1e-12)]))
        lo = vertices.min(axis=0)
        hi = vertices.max(axis=0)
        extent = hi - lo
        pad = 1e-9 * extent.max()
        # Bins of about half the search radius (no smaller than the mean edge),
        # and not more than ~2e6 of them.
        mean_edge = float(np.mean(np.linalg.norm(self.tri[:, 1] - self.tri[:, 0], axis=1)))
        size = max(bin_size, mean_edge, float((np.prod(extent + 2 * pad) / 2e6) ** (1 / 3)))
        self.bin_origin = lo - pad
        self.bin_shape = np.maximum(np.ceil((extent + 2 * pad) / size), 1).astype(np.int64)
        self.bin_size = (extent + 2 * pad) / self.bin_shape
        self.bin_start, self.bin_items = _bin_triangles(self.tri, self.bin_origin,
                                                        self.bin_size, self.bin_shape, True)
        col_shape = self.bin_shape.copy()
        col_shape[2] = 1
        col_size = self.bin_size.copy()
        col_size[2] = extent[2] + 2 * pad
        self.col_origin, self.col_size, self.col_shape = self.bin_origin, col_size, col_shape
        self.col_start, self.col_items = _bin_triangles(self.tri, self.col_origin,
                                                        self.col_size, self.col_shape, False)

    def args(self):
        return (self.tri, self.pseudo, self.tri_sphere, self.bin_origin, self.bin_size,
                self.bin_shape, self.bin_start, self.bin_items, self.col_origin, self.col_size,
                self.col_shape, self.col_start, self.col_items)

    def signed(self, points: np.ndarray, cutoff: float) -> np.ndarray:
        """Signed distances (positive inside), exact below ``cutoff``, +-cutoff beyond.

        ``cutoff <= 0`` gives only the side: +1 inside, -1 outside.
        """
        points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        return _signed_distances(points, float(cutoff), *self.args())

    def inside(self, points: np.ndarray) -> np.ndarray:
        """Exact inside test (ray parity)."""
        return self.signed(points, 0.0) > 0.0


# ----------------------------------------------------------------------------- relaxation
@njit(cache=True, error_model="numpy")
def _neighbour_lists(x, r, scale, skin):
    """CSR Verlet lists: j in the list of i when d_ij < scale (r_i + r_j) + skin (cell list)."""
    n = x.shape[0]
    cell = 2.0 * scale * r.max() + skin
    lo = np.empty(3)
    shape = np.empty(3, dtype=np.int64)
    for a in range(3):
        lo[a] = x[:, a].min() - 1e-9
        shape[a] = int((x[:, a].max() - lo[a]) / cell) + 1
    n_cells = shape[0] * shape[1] * shape[2]
    counts = np.zeros(n_cells + 1, dtype=np.int64)
    cell_of = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = ((int((x[i, 0] - lo[0]) / cell) * shape[1] + int((x[i, 1] - lo[1]) / cell))
             * shape[2] + int((x[i, 2] - lo[2]) / cell))
        cell_of[i] = c
        counts[c + 1] += 1
    for c in range(n_cells):
        counts[c + 1] += counts[c]
    order = np.empty(n, dtype=np.int64)
    fill = counts[:-1].copy()
    for i in range(n):
        order[fill[cell_of[i]]] = i
        fill[cell_of[i]] += 1
    start = np.zeros(n + 1, dtype=np.int64)
    for sweep in range(2):  # count, then fill
        if sweep == 1:
            for i in range(n):
                start[i + 1] += start[i]
            items = np.empty(start[n], dtype=np.int64)
            put = start[:-1].copy()
        else:
            items = np.empty(0, dtype=np.int64)
            put = np.empty(0, dtype=np.int64)
        for i in range(n):
            c = cell_of[i]
            ck = c % shape[2]
            cj = (c // shape[2]) % shape[1]
            ci = c // (shape[2] * shape[1])
            for ii in range(max(ci - 1, 0), min(ci + 2, shape[0])):
                for jj in range(max(cj - 1, 0), min(cj + 2, shape[1])):
                    for kk in range(max(ck - 1, 0), min(ck + 2, shape[2])):
                        cc = (ii * shape[1] + jj) * shape[2] + kk
                        for m in range(counts[cc], counts[cc + 1]):
                            j = order[m]
                            if j == i:
                                continue
                            reach = scale * (r[i] + r[j]) + skin
                            d2 = ((x[i, 0] - x[j, 0]) ** 2 + (x[i, 1] - x[j, 1]) ** 2
                                  + (x[i, 2] - x[j, 2]) ** 2)
                            if d2 < reach * reach:
                                if sweep == 0:
                                    start[i + 1] += 1
                                else:
                                    items[put[i]] = j
                                    put[i] += 1
    return start, items, order


@njit(cache=True, error_model="numpy")
def _relax(x, r, scale, n_sweeps, tol, max_step, omega, wall_d, wall_x, worst, start, items,
           order, x_build, tri, pseudo, tri_sphere, bin_origin, bin_size, bin_shape, bin_start,
           bin_items, col_origin, col_size, col_shape, col_start, col_items):
    """Gauss-Seidel overlap removal (module docstring, step 4), in place.

    Pairs come from the Verlet lists ``start, items, order`` of
    :func:`_neighbour_lists` (skin ``4 max_step``) built at positions
    ``x_build``; the call returns early, asking for new lists, as soon as a
    particle has moved by half the skin.  ``wall_d[i]`` is particle i's signed
    distance to the surface computed at ``wall_x[i]`` (a lower bound when it
    equals the search cutoff); the exact distance is recomputed only when
    ``wall_d - |x - wall_x|`` says the sphere may touch the surface.  ``omega``
    over-relaxes the steps (SOR).  ``worst[i]`` receives particle i's largest
    relative overlap or protrusion of the last sweep.  Returns (sweeps done,
    largest relative violation, largest relative protrusion, lists stale).
    """
    n = x.shape[0]
    skin = 4.0 * max_step
    stale = False
    max_ov = 0.0
    max_pen = 0.0
    done = 0
    for sweep in range(1, n_sweeps + 1):
        done = sweep
        max_ov = 0.0
        max_pen = 0.0
        moved = 0.0
        for idx in range(n):
            i = order[idx]
            xi, yi, zi = x[i, 0], x[i, 1], x[i, 2]
            ri = scale * r[i]
            dx = 0.0
            dy = 0.0
            dz = 0.0
            worst_i = 0.0
            for m in range(start[i], start[i + 1]):
                j = items[m]
                ex = xi - x[j, 0]
                ey = yi - x[j, 1]
                ez = zi - x[j, 2]
                rsum = ri + scale * r[j]
                d2 = ex * ex + ey * ey + ez * ez
                if d2 >= rsum * rsum:
                    continue
                d = math.sqrt(d2)
                ov = rsum - d
                rel = 2.0 * ov / rsum
                if rel > worst_i:
                    worst_i = rel
                share = 0.5 * omega * ov
                if d > 0.0:
                    dx += ex / d * share
                    dy += ey / d * share
                    dz += ez / d * share
                else:  # coincident centres: separate along a fixed axis
                    dx += share if i < j else -share
            drift = math.sqrt((xi - wall_x[i, 0]) ** 2 + (yi - wall_x[i, 1]) ** 2
                              + (zi - wall_x[i, 2]) ** 2)
            if wall_d[i] - drift < ri:
                sd, nx, ny, nz = _signed_distance_point(
                    xi, yi, zi, ri + 0.25 * skin, True, tri, pseudo, tri_sphere, bin_origin,
                    bin_size, bin_shape, bin_start, bin_items, col_origin, col_size, col_shape,
                    col_start, col_items)
                wall_d[i] = sd
                wall_x[i, 0] = xi
                wall_x[i, 1] = yi
                wall_x[i, 2] = zi
                pen = ri - sd
                if pen > 0.0:
                    rel = pen / ri
                    if rel > max_pen:
                        max_pen = rel
                    if rel > worst_i:
                        worst_i = rel
                    dx += nx * pen * omega
                    dy += ny * pen * omega
                    dz += nz * pen * omega
            worst[i] = worst_i
            if worst_i > max_ov:
                max_ov = worst_i
            step = math.sqrt(dx * dx + dy * dy + dz * dz)
            if step > max_step:
                f = max_step / step
                dx *= f
                dy *= f
                dz *= f
            x[i, 0] = xi + dx
            x[i, 1] = yi + dy
            x[i, 2] = zi + dz
            away = ((x[i, 0] - x_build[i, 0]) ** 2 + (x[i, 1] - x_build[i, 1]) ** 2
                    + (x[i, 2] - x_build[i, 2]) ** 2)
            if away > moved:
                moved = away
        if max_ov < tol and max_pen < tol:
            break
        if math.sqrt(moved) > 0.5 * skin:
            stale = True
            break
    return done, max_ov, max_pen, stale


@njit(cache=True, error_model="numpy")
def _close(x, r, r_lo, r_hi, radius_weight, n_sweeps, target, omega, wall_omega, clearance,
           max_step, bond_start, bond_other, bond_id, residual, nb_start, nb_items, nb_bonded,
           order, x_build, stale_distance, wall_d, wall_x, tri, pseudo, tri_sphere, bin_origin,
           bin_size, bin_shape, bin_start, bin_items, col_origin, col_size, col_shape, col_start,
           col_items):
    """Gauss-Seidel closing of the bonded gaps (module docstring, step 7), in place.

    Position-based projection (Mueller et al. 2007) of three kinds of
    constraint on the centres x and radii r.  With w = ``radius_weight`` the
    inverse "mass" of a radius against 1 for a centre, a constraint C(q) is
    projected by ``dq_k = -omega C w_k grad_k C / sum_k w_k |grad_k C|^2``:

    * bond (i, j), visited from its lower index: C = d_ij - r_i - r_j = 0,
      grad_x = -+ e_ij (e_ij the unit vector from i to j), grad_r = -1: both
      centres move along the line of centres and both radii change, by
      ``omega C / (2 + 2 w)`` and ``w omega C / (2 + 2 w)``;
    * unbonded neighbour j > i: C = d_ij - (1 + clearance)(r_i + r_j) >= 0,
      projected only when violated, not over-relaxed (omega = 1);
    * surface: C = phi(x_i) - r_i >= 0 (phi the signed distance, positive
      inside; grad_x = the inward normal), over-relaxed by ``wall_omega``.

    Radii are then clipped to ``[r_lo, r_hi]``.  ``residual[b]`` receives bond
    b's ``(d - r_i - r_j) / (r_i + r_j)`` at its projection.  Pairs come from
    Verlet lists built at ``x_build``; the call returns early (lists stale)
    when a particle has moved by ``stale_distance``.  Returns (sweeps done,
    largest |bond error|, largest unbonded violation, largest protrusion,
    stale), the errors relative to r_i + r_j or r_i, of the last sweep.
    """
    n = x.shape[0]
    stale = False
    max_bond = 0.0
    max_free = 0.0
    max_pen = 0.0
    done = 0
    w = radius_weight
    for sweep in range(1, n_sweeps + 1):
        done = sweep
        max_bond = 0.0
        max_free = 0.0
        max_pen = 0.0
        for idx in range(n):
            i = order[idx]
            for m in range(bond_start[i], bond_start[i + 1]):
                j = bond_other[m]
                if j < i:
                    continue
                ex = x[j, 0] - x[i, 0]
                ey = x[j, 1] - x[i, 1]
                ez = x[j, 2] - x[i, 2]
                d = math.sqrt(ex * ex + ey * ey + ez * ez)
                rest = r[i] + r[j]
                c = d - rest
                residual[bond_id[m]] = c / rest
                if abs(c) > max_bond * rest:
                    max_bond = abs(c) / rest
                if d <= 0.0:
                    continue
                s = omega * c / (2.0 + 2.0 * w)
                if abs(s) > max_step:
                    s = max_step if s > 0.0 else -max_step
                f = s / d
                x[i, 0] += f * ex
                x[i, 1] += f * ey
                x[i, 2] += f * ez
                x[j, 0] -= f * ex
                x[j, 1] -= f * ey
                x[j, 2] -= f * ez
                if w > 0.0:
                    r[i] = min(max(r[i] + w * s, r_lo[i]), r_hi[i])
                    r[j] = min(max(r[j] + w * s, r_lo[j]), r_hi[j])
            for m in range(nb_start[i], nb_start[i + 1]):
                j = nb_items[m]
                if j < i or nb_bonded[m]:
                    continue
                ex = x[j, 0] - x[i, 0]
                ey = x[j, 1] - x[i, 1]
                ez = x[j, 2] - x[i, 2]
                d2 = ex * ex + ey * ey + ez * ez
                rsum = r[i] + r[j]
                least = (1.0 + clearance) * rsum
                if d2 >= least * least:
                    continue
                d = math.sqrt(d2)
                if (least - d) / rsum > max_free:
                    max_free = (least - d) / rsum
                if d <= 0.0:
                    x[i, 0] -= 0.5 * least
                    x[j, 0] += 0.5 * least
                    continue
                s = max((d - least) / (2.0 + 2.0 * w * (1.0 + clearance) ** 2), -max_step)
                f = s / d
                x[i, 0] += f * ex
                x[i, 1] += f * ey
                x[i, 2] += f * ez
                x[j, 0] -= f * ex
                x[j, 1] -= f * ey
                x[j, 2] -= f * ez
                if w > 0.0:
                    g = w * (1.0 + clearance) * s
                    r[i] = min(max(r[i] + g, r_lo[i]), r_hi[i])
                    r[j] = min(max(r[j] + g, r_lo[j]), r_hi[j])
            ri = r[i]
            xi, yi, zi = x[i, 0], x[i, 1], x[i, 2]
            drift = math.sqrt((xi - wall_x[i, 0]) ** 2 + (yi - wall_x[i, 1]) ** 2
                              + (zi - wall_x[i, 2]) ** 2)
            if wall_d[i] - drift < ri:
                sd, nx, ny, nz = _signed_distance_point(
                    xi, yi, zi, ri + 2.0 * stale_distance, True, tri, pseudo, tri_sphere,
                    bin_origin, bin_size, bin_shape, bin_start, bin_items, col_origin, col_size,
                    col_shape, col_start, col_items)
                wall_d[i] = sd
                wall_x[i, 0] = xi
                wall_x[i, 1] = yi
                wall_x[i, 2] = zi
                pen = ri - sd
                if pen > 0.0:
                    if pen / ri > max_pen:
                        max_pen = pen / ri
                    s = min(wall_omega * pen / (1.0 + w), max_step)
                    x[i, 0] = xi + nx * s
                    x[i, 1] = yi + ny * s
                    x[i, 2] = zi + nz * s
                    if w > 0.0:
                        r[i] = min(max(ri - w * s, r_lo[i]), r_hi[i])
        if max_bond < target and max_free < target and max_pen < target:
            break
        moved = 0.0
        for i in range(n):
            away = ((x[i, 0] - x_build[i, 0]) ** 2 + (x[i, 1] - x_build[i, 1]) ** 2
                    + (x[i, 2] - x_build[i, 2]) ** 2)
            if away > moved:
                moved = away
        if math.sqrt(moved) > stale_distance:
            stale = True
            break
    return done, max_bond, max_free, max_pen, stale


# ----------------------------------------------------------------------------- packing
def pack_mesh(mesh_mm, particles_across: float | None = 12.0,
              mean_radius_mm: float | None = None, seed: int = 0,
              radius_ratio: float = DEFAULT_RADIUS_RATIO, porosity: float = DEFAULT_POROSITY,
              gap_tolerance: float | None = None,
              overlap_tolerance: float = DEFAULT_OVERLAP_TOLERANCE,
              max_particles: int = DEFAULT_MAX_PARTICLES,
              thin_diameters: float = DEFAULT_THIN_DIAMETERS,
              max_sweeps: int = _DEFAULT_MAX_SWEEPS) -> Packing:
    """Pack a closed mesh (in mm) with bonded spheres; see the module docstring for the algorithm.

    Parameters
    ----------
    mesh_mm : trimesh.Trimesh
        Closed, consistently wound surface in mm (e.g. from :func:`resting_mesh`).
    particles_across : float
        Resolution: mean particle diameters across h0 (the mesh's z extent),
        ``r_mean = h0 / (2 particles_across)``.  At least
        :data:`MIN_PARTICLES_ACROSS`.
    mean_radius_mm : float, optional
        Alternative resolution (overrides ``particles_across``).
    seed : int
        Seed of every random choice; same mesh, options and seed give
        bit-identical arrays.
    radius_ratio : float
        r_max / r_min of the uniform radius distribution, in [1, 10] (1 is
        monodisperse).
    porosity : float
        Target *bulk* porosity (away from the surface), in [0.32, 0.50].  The
        count is ``N = (1 - porosity) (V - delta S) / <v>`` with S the mesh area
        and ``delta =`` :data:`WALL_DEFICIT` ``r_mean`` the measured solid
        deficit of the layer against the surface, so that the overall porosity
        over V (``info["porosity"]``) is higher than the bulk one
        (``info["bulk_porosity"]``, measured) by about ``delta S / V``.
    gap_tolerance : float, optional
        Bond selection before the closing, as a fraction of the pair's mean
        radius: every pair within it is bonded (see :func:`find_bonds`).
        Default None: the :data:`TARGET_BONDS_PER_PARTICLE` ``n`` pairs of
        smallest gap, within :data:`MAX_SELECTION_GAP_TOLERANCE` (step 6); the
        tolerance used is in ``info["gap_tolerance"]``.  Either way the final
        bonds are the pairs that touch after the closing (step 7).
    overlap_tolerance : float
        Largest pair overlap r_i + r_j - d_ij relative to the pair's mean radius,
        and largest protrusion through the surface relative to r_i.
    max_particles : int
        Refuse (one-line :class:`InputError`) resolutions needing more particles.
    thin_diameters : float
        Thin-feature warning threshold on the local thickness, in mean diameters.
    max_sweeps : int
        Cap on the relaxation sweeps at full size.

    Returns
    -------
    Packing
        ``info`` records: algorithm, version, seed, particles_across,
        mean_radius_mm (requested and achieved), r_min_mm, r_max_mm,
        radius_ratio, target bulk porosity, achieved overall and bulk porosity,
        overlap statistics (max / mean relative overlap of overlapping pairs),
        protrusion statistics, n_particles, n_bonds, bonds_per_particle, bond
        gap statistics, dropped particles (by reason), gap tolerance, sweeps,
        thin-feature fraction; and the closing: n_bonds_selected,
        n_bonds_closed, bonds_dropped_by_closing, closing_sweeps,
        closing_converged, max_abs_bond_gap_before_closing_rel and
        max_abs_bond_gap_rel (mean radii), max_bond_strain (|d - r_i - r_j| /
        (r_i + r_j), the bonds' pre-strain), min_unbonded_gap_rel,
        max_radius_change_rel, touch_tolerance, unbonded_clearance, bond_rule.

    Raises
    ------
    MeshError
        The mesh is open, inside out or not a mesh.
    InputError
        Resolution too coarse (< MIN_PARTICLES_ACROSS or < 20 particles), too
        fine (> max_particles) or an option out of range.

    Warns
    -----
    ThinFeatureWarning
        More than THIN_VOLUME_FRACTION of the body thinner than thin_diameters.
    """
    _check_mesh(mesh_mm)
    bounds = np.asarray(mesh_mm.bounds, dtype=float)
    h0 = float(bounds[1, 2] - bounds[0, 2])
    volume = float(mesh_mm.volume)
    area = float(mesh_mm.area)
    r_mean, particles_across = _resolution(h0, particles_across, mean_radius_mm)
    radius_ratio = float(radius_ratio)
    if not (np.isfinite(radius_ratio) and 1.0 <= radius_ratio <= 10.0):
        raise InputError(f"radius_ratio must be between 1 and 10 (r_max / r_min), "
                         f"got {radius_ratio!r}")
    porosity = float(porosity)
    if not (0.32 <= porosity <= 0.50):
        raise InputError(f"porosity must be between 0.32 and 0.50, got {porosity!r}; "
                         "a dense random packing has 0.35-0.42")
    if not (0.0 < overlap_tolerance < 0.2):
        raise InputError(f"overlap_tolerance must be in (0, 0.2), got {overlap_tolerance!r}")
    r_min = 2.0 * r_mean / (1.0 + radius_ratio)
    r_max = radius_ratio * r_min
    if radius_ratio > 1.0:
        mean_volume = math.pi * (r_max**4 - r_min**4) / (3.0 * (r_max - r_min))
    else:
        mean_volume = 4.0 / 3.0 * math.pi * r_mean**3
    effective_volume = volume - WALL_DEFICIT * r_mean * area
    n_target = int(round((1.0 - porosity) * max(effective_volume, 0.0) / mean_volume))
    if n_target > max_particles:
        raise InputError(
            f"this resolution needs about {n_target} particles, more than max_particles="
            f"{max_particles}; use fewer particles_across (or a larger mean_radius_mm), "
            "or raise max_particles")
    if n_target < 20:
        raise InputError(f"this resolution gives only about {n_target} particles (at least 20); "
                         "use more particles_across (or a smaller mean_radius_mm)")

    rng = np.random.default_rng(seed)
    geometry = _MeshDistance(mesh_mm, bin_size=0.5 * (r_mean + r_min))
    voxels = _Voxels.of(geometry, bounds, h=0.5 * r_mean)
    thin_fraction = _thin_fraction(voxels, thin_diameters * 2.0 * r_mean)
    if thin_fraction > THIN_VOLUME_FRACTION:
        warnings.warn(
            f"{100 * thin_fraction:.0f}% of the mesh volume is in features thinner than "
            f"{thin_diameters:g} mean particle diameters ({thin_diameters * 2 * r_mean:.3g} mm); "
            "they are poorly resolved: use more particles_across or a smaller mean_radius_mm",
            ThinFeatureWarning, stacklevel=2)
    radii = rng.uniform(r_min, r_max, n_target) if radius_ratio > 1.0 else np.full(
        n_target, r_mean)
    overall_solid = (1.0 - porosity) * max(effective_volume, 0.0) / volume
    s0 = min((_SEED_SOLID_FRACTION / overall_solid) ** (1.0 / 3.0), 1.0)
    centres = _seed_centres(rng, geometry, bounds, radii * s0)
    state = _Relaxation(centres, radii, geometry, max_step=0.25 * r_min)
    state.relax(s0, _STAGE_SWEEPS, _STAGE_TOLERANCE)
    for stage in range(1, _GROWTH_STAGES + 1):
        scale = s0 + (1.0 - s0) * stage / _GROWTH_STAGES
        if not state.relax(scale, _STAGE_SWEEPS, _STAGE_TOLERANCE):
            state.remove_jammed(_STAGE_TOLERANCE)
    while not state.relax(1.0, _FINAL_CHUNK, overlap_tolerance):
        if state.sweeps_at_full_size >= max_sweeps:
            break
        state.remove_jammed(max(overlap_tolerance, 0.5 * state.last_worst))
    centres, radii = state.centres, state.radii

    # --- clean-up: exact checks, tolerance violators, floating particles
    dropped = {"jammed (removed during relaxation)": state.n_removed}
    sd = geometry.signed(centres, 2.0 * r_max)
    protrusion = np.maximum(radii - sd, 0.0) / radii
    bad_wall = (sd <= 0.0) | (protrusion > overlap_tolerance)
    dropped["centre outside or protruding"] = int(bad_wall.sum())
    keep = ~bad_wall
    keep &= ~_worst_overlaps(centres, radii, keep, overlap_tolerance)
    dropped["overlap above tolerance"] = int((~keep).sum()) - int(bad_wall.sum())
    centres, radii = centres[keep], radii[keep]
    selected, gap_tolerance = _select_bonds(centres, radii, gap_tolerance)
    cluster = _largest_cluster(len(radii), selected)
    floating = int((~cluster).sum())
    if not cluster.all():
        centres, radii = centres[cluster], radii[cluster]
        new_index = np.cumsum(cluster) - 1
        selected = np.ascontiguousarray(new_index[selected[cluster[selected[:, 0]]]])
    gap_before = _pair_errors(centres, radii, selected)

    # --- close the selected bonds (step 7); then the bond list is the touching pairs
    radii_before = radii
    centres, radii, closed, closing = _close_bonds(centres, radii, selected, geometry,
                                                   (r_min, r_max), _CLOSE_MAX_SWEEPS)
    closing["max_radius_change_rel"] = float(np.abs(radii / radii_before - 1.0).max())
    failed = _unclosed_particles(centres, radii, closed, geometry, overlap_tolerance)
    dropped["could not close"] = int(failed.sum())
    if failed.any():
        centres, radii = centres[~failed], radii[~failed]
    bonds = touching_pairs(centres, radii)
    cluster = _largest_cluster(len(radii), bonds)
    dropped["not in the largest bonded cluster"] = floating + int((~cluster).sum())
    closing["n_closed"] = int(len(closed))
    closing["n_removed_after"] = int(failed.sum()) + int((~cluster).sum())
    if not cluster.all():
        centres, radii = centres[cluster], radii[cluster]
    order = _spatial_order(centres, 2.0 * r_max)
    centres = np.ascontiguousarray(centres[order])
    radii = np.ascontiguousarray(radii[order])
    bonds = touching_pairs(centres, radii)
    closing["n_selected"] = int(len(selected))
    closing["max_abs_gap_before_rel"] = float(2.0 * np.abs(gap_before).max()) if len(
        gap_before) else 0.0

    info = _packing_info(centres, radii, bonds, geometry, voxels, volume, seed=seed,
                         particles_across=particles_across, r_mean=r_mean, r_min=r_min,
                         r_max=r_max, radius_ratio=radius_ratio, porosity=porosity,
                         gap_tolerance=gap_tolerance, overlap_tolerance=overlap_tolerance,
                         n_target=n_target, dropped=dropped, sweeps=state.sweeps,
                         thin_fraction=thin_fraction, thin_diameters=thin_diameters,
                         closing=closing)
    return Packing(centres_m=np.ascontiguousarray(centres * MM),
                   radii_m=np.ascontiguousarray(radii * MM), bonds=bonds, info=info)


class _Relaxation:
    """Particle arrays and the bookkeeping of :func:`_relax` between calls.

    Between calls the arrays are put in cell order (memory locality) and
    jammed particles may be removed; particles are interchangeable, so neither
    changes the packing's meaning, and both are deterministic.
    """

    def __init__(self, centres, radii, geometry: _MeshDistance, max_step: float):
        self.geometry = geometry
        self.max_step = max_step
        self.cell = 2.0 * float(radii.max())
        self.arrays = {"centres": centres, "radii": radii,
                       "wall_d": np.full(len(radii), -1.0), "wall_x": centres.copy(),
                       "worst": np.zeros(len(radii))}
        self.sweeps = 0
        self.sweeps_at_full_size = 0
        self.n_removed = 0
        self.last_worst = 0.0
        self._reorder(None)

    @property
    def centres(self) -> np.ndarray:
        return self.arrays["centres"]

    @property
    def radii(self) -> np.ndarray:
        return self.arrays["radii"]

    def _reorder(self, keep):
        order = _spatial_order(self.arrays["centres"], self.cell)
        if keep is not None:
            order = order[keep[order]]
        self.arrays = {k: np.ascontiguousarray(v[order]) for k, v in self.arrays.items()}

    def relax(self, scale: float, sweeps: int, tol: float) -> bool:
        """Relax at radius scale ``scale``; True when every overlap is below ``tol``."""
        a = self.arrays
        skin = 4.0 * self.max_step
        left = int(sweeps)
        worst = np.inf
        while left > 0:
            start, items, order = _neighbour_lists(a["centres"], a["radii"], float(scale), skin)
            x_build = a["centres"].copy()
            done, worst, _, stale = _relax(
                a["centres"], a["radii"], float(scale), left, float(tol), self.max_step,
                _SOR_FACTOR, a["wall_d"], a["wall_x"], a["worst"], start, items, order, x_build,
                *self.geometry.args())
            left -= done
            self.sweeps += done
            if scale >= 1.0:
                self.sweeps_at_full_size += done
            if not stale:
                break
        self.last_worst = float(worst)
        self._reorder(None)
        return bool(worst < tol)

    def remove_jammed(self, threshold: float) -> int:
        """Remove the most overlapped particles (worst > threshold), not two neighbours at once.

        At most :data:`_JAM_REMOVAL_FRACTION` of the particles per call.
        """
        from scipy.spatial import cKDTree

        a = self.arrays
        worst = a["worst"]
        candidates = np.flatnonzero(worst > threshold)
        if candidates.size == 0:
            return 0
        candidates = candidates[np.argsort(-worst[candidates], kind="stable")]
        candidates = candidates[:max(1, int(_JAM_REMOVAL_FRACTION * len(worst)))]
        tree = cKDTree(a["centres"][candidates])
        removed = np.zeros(candidates.size, dtype=bool)
        blocked = np.zeros(candidates.size, dtype=bool)
        reach = 2.1 * float(a["radii"].max())
        for k in range(candidates.size):
            if blocked[k]:
                continue
            removed[k] = True
            blocked[tree.query_ball_point(a["centres"][candidates[k]], reach)] = True
        keep = np.ones(len(worst), dtype=bool)
        keep[candidates[removed]] = False
        self.n_removed += int(removed.sum())
        self._reorder(keep)
        return int(removed.sum())


def _bond_lists(n: int, bonds: np.ndarray):
    """CSR of each particle's bonds: (start, partner, bond index), both ends listed."""
    m = len(bonds)
    ends = np.concatenate([bonds[:, 0], bonds[:, 1]])
    partners = np.concatenate([bonds[:, 1], bonds[:, 0]])
    ids = np.concatenate([np.arange(m), np.arange(m)])
    order = np.argsort(ends, kind="stable")
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(ends, minlength=n), out=start[1:])
    return (start, np.ascontiguousarray(partners[order], dtype=np.int64),
            np.ascontiguousarray(ids[order], dtype=np.int64))


def _close_bonds(centres, radii, bonds, geometry, radius_range, max_sweeps: int):
    """Close the selected bonds (kernel :func:`_close`); drop the bonds that cannot close.

    Every :data:`_CLOSE_CHUNK` sweeps the largest bond error is compared with
    the one a chunk before: a drop by less than :data:`_CLOSE_STALL` means a
    frustrated loop (over-constrained bonds, or bonds against the surface or
    the radius bounds), and its worst bond is removed: the bonds whose error
    exceeds half the largest, worst first, one per neighbourhood (midpoints
    farther apart than 2.1 r_max), at most :data:`_CLOSE_DROP_FRACTION` of
    the bonds per check.  Deterministic (stable sorts, fixed order).

    Parameters
    ----------
    centres, radii : (n, 3), (n,) float64, mm; not modified.
    bonds : (m, 2) int64, pairs i < j, sorted.
    radius_range : (lo, hi), or arrays of per-particle bounds, mm.

    Returns
    -------
    (centres, radii, bonds, record)
        The moved centres and adjusted radii, the bonds kept, and
        ``record``: sweeps, bonds dropped, converged (bool), and the largest
        relative bond error, unbonded violation and protrusion of the last sweep.
    """
    x = np.ascontiguousarray(centres, dtype=np.float64).copy()
    radii = np.ascontiguousarray(radii, dtype=np.float64).copy()
    n = len(radii)
    r_lo = np.ascontiguousarray(np.broadcast_to(np.asarray(radius_range[0], float), (n,)))
    r_hi = np.ascontiguousarray(np.broadcast_to(np.asarray(radius_range[1], float), (n,)))
    bonds = np.ascontiguousarray(bonds, dtype=np.int64).reshape(-1, 2)
    skin = _CLOSE_SKIN * float(r_lo.min())
    max_step = 0.25 * float(r_lo.min())
    reach = 2.1 * float(r_hi.max())
    wall_d = np.full(n, -1.0)
    wall_x = x.copy()
    sweeps = 0
    n_dropped = 0
    previous = np.inf
    errors = (np.inf, np.inf, np.inf)
    residual = np.zeros(len(bonds))
    while sweeps < max_sweeps:
        bond_start, bond_other, bond_id = _bond_lists(n, bonds)
        bond_keys = bonds[:, 0] * n + bonds[:, 1]
        residual = np.zeros(len(bonds))
        left = min(_CLOSE_CHUNK, max_sweeps - sweeps)
        while left > 0:
            start, items, order = _neighbour_lists(x, radii, 1.0, skin)
            row = np.repeat(np.arange(n, dtype=np.int64), np.diff(start))
            nb_bonded = np.isin(np.minimum(row, items) * n + np.maximum(row, items), bond_keys)
            done, e_bond, e_free, e_pen, stale = _close(
                x, radii, r_lo, r_hi, _CLOSE_RADIUS_WEIGHT, left, _CLOSE_TARGET,
                _CLOSE_SOR_FACTOR, _CLOSE_WALL_SOR, UNBONDED_CLEARANCE, max_step, bond_start,
                bond_other, bond_id, residual, start, items, nb_bonded, order, x.copy(),
                0.5 * skin, wall_d, wall_x, *geometry.args())
            sweeps += done
            left -= done
            errors = (float(e_bond), float(e_free), float(e_pen))
            if not stale:
                break
        if max(errors) < _CLOSE_TARGET:
            break
        stalled = errors[0] > _CLOSE_STALL * previous and errors[0] > _CLOSE_TARGET
        previous = errors[0]
        if not stalled:
            continue
        error = np.abs(residual)
        candidates = np.flatnonzero(error > 0.5 * error.max())
        candidates = candidates[np.argsort(-error[candidates], kind="stable")]
        candidates = candidates[:max(1, int(_CLOSE_DROP_FRACTION * len(bonds)))]
        middle = 0.5 * (x[bonds[candidates, 0]] + x[bonds[candidates, 1]])
        drop = np.zeros(len(bonds), dtype=bool)
        blocked = np.zeros(len(candidates), dtype=bool)
        for k in range(len(candidates)):
            if blocked[k]:
                continue
            drop[candidates[k]] = True
            blocked |= np.linalg.norm(middle - middle[k], axis=1) < reach
        n_dropped += int(drop.sum())
        bonds = np.ascontiguousarray(bonds[~drop])
        previous = np.inf
    converged = bool(max(errors) < _CLOSE_TARGET)
    return x, radii, bonds, {"sweeps": int(sweeps), "n_dropped": int(n_dropped),
                             "converged": converged, "bond_error": errors[0],
                             "unbonded_violation": errors[1], "protrusion": errors[2]}


def _select_bonds(centres, radii, gap_tolerance):
    """(bonds, gap tolerance): the pairs to close (module docstring, step 6).

    With ``gap_tolerance`` None: the ``TARGET_BONDS_PER_PARTICLE n`` pairs of
    smallest gap (with all pairs tied with the last), none with a gap above
    :data:`MAX_SELECTION_GAP_TOLERANCE` mean radii; the tolerance returned is
    the largest gap so selected.  Otherwise every pair within ``gap_tolerance``
    (:func:`find_bonds`).  Then a particle with fewer than
    :data:`MIN_SELECTED_BONDS` bonds also gets its smallest-gap neighbours
    within :data:`MAX_SELECTION_GAP_TOLERANCE` (pairs in increasing gap), so
    that no particle hangs by one bond or floats when a neighbour is near.
    """
    candidates = find_bonds(centres, radii, max(MAX_SELECTION_GAP_TOLERANCE,
                                                gap_tolerance or 0.0))
    if len(candidates) == 0:
        return candidates, float(gap_tolerance or 0.0)
    d = np.linalg.norm(centres[candidates[:, 0]] - centres[candidates[:, 1]], axis=1)
    rsum = radii[candidates[:, 0]] + radii[candidates[:, 1]]
    # the same expression as find_bonds' test, d - rsum <= tol * 0.5 * rsum
    gap = (d - rsum) / (0.5 * rsum)
    if gap_tolerance is None:
        wanted = int(round(TARGET_BONDS_PER_PARTICLE * len(radii)))
        if len(candidates) <= wanted or wanted == 0:
            tolerance = MAX_SELECTION_GAP_TOLERANCE
        else:
            tolerance = max(float(np.sort(gap, kind="stable")[wanted - 1]), 0.0)
    else:
        tolerance = float(gap_tolerance)
    chosen = d - rsum <= tolerance * 0.5 * rsum
    count = np.bincount(candidates[chosen].ravel(), minlength=len(radii))
    for k in np.argsort(gap, kind="stable"):
        if chosen[k] or gap[k] > MAX_SELECTION_GAP_TOLERANCE:
            continue
        i, j = candidates[k]
        if count[i] < MIN_SELECTED_BONDS or count[j] < MIN_SELECTED_BONDS:
            chosen[k] = True
            count[i] += 1
            count[j] += 1
    return np.ascontiguousarray(candidates[chosen]), tolerance


def _pair_errors(centres, radii, bonds):
    """(d - r_i - r_j) / (r_i + r_j) of each bond."""
    if len(bonds) == 0:
        return np.zeros(0)
    d = np.linalg.norm(centres[bonds[:, 0]] - centres[bonds[:, 1]], axis=1)
    rsum = radii[bonds[:, 0]] + radii[bonds[:, 1]]
    return (d - rsum) / rsum


def _unclosed_particles(centres, radii, bonds, geometry, overlap_tolerance) -> np.ndarray:
    """Mask of the particles to remove so that the touching pairs are exactly the closed bonds.

    After a closing that did not converge: a bond whose |error| exceeds
    TOUCH_TOLERANCE is not a bond any more (an open one just becomes an
    unbonded pair), and a pair that overlaps or touches without being a closed
    bond, or a sphere protruding beyond ``overlap_tolerance``, costs its
    smaller sphere (deterministic).  Empty after a converged closing.
    """
    n = len(radii)
    bad = np.zeros(n, dtype=bool)
    sd = geometry.signed(centres, 2.0 * float(radii.max()))
    bad |= (sd <= 0.0) | ((radii - sd) / radii > overlap_tolerance)
    closed = bonds[np.abs(_pair_errors(centres, radii, bonds)) <= TOUCH_TOLERANCE]
    closed_keys = set((closed[:, 0] * n + closed[:, 1]).tolist())
    for i, j in touching_pairs(centres, radii):
        if bad[i] or bad[j] or int(i) * n + int(j) in closed_keys:
            continue
        bad[i if (radii[i], -i) < (radii[j], -j) else j] = True
    return bad

def _check_mesh(mesh) -> None:
    try:
        import trimesh
    except ImportError:  # pragma: no cover
        raise
    if not isinstance(mesh, trimesh.Trimesh):
        raise MeshError(f"pack_mesh needs a trimesh.Trimesh in mm, got {type(mesh).__name__}; "
                        "load it with resting_mesh(path)")
    if len(mesh.faces) == 0:
        raise MeshError("mesh has no faces; give a closed surface")
    if not mesh.is_watertight:
        raise MeshError("mesh is not closed (some edges do not have exactly two faces); "
                        "repair it (load_mesh(path, repair=True)) before packing")
    if not mesh.is_winding_consistent or mesh.volume <= 0:
        raise MeshError("mesh winding is inconsistent or inside out (volume <= 0); "
                        "fix the normals (load_mesh(path, repair=True)) before packing")


def _resolution(h0: float, particles_across, mean_radius_mm) -> tuple[float, float]:
    """(mean radius in mm, particles across h0)."""
    if mean_radius_mm is not None:
        r_mean = float(mean_radius_mm)
        if not (np.isfinite(r_mean) and r_mean > 0):
            raise InputError(f"mean_radius_mm must be > 0, got {mean_radius_mm!r}")
        across = h0 / (2.0 * r_mean)
    else:
        if particles_across is None:
            raise InputError("give particles_across (mean diameters across h0) "
                             "or mean_radius_mm")
        across = float(particles_across)
        if not np.isfinite(across) or across <= 0:
            raise InputError(f"particles_across must be > 0, got {particles_across!r}")
        r_mean = h0 / (2.0 * across)
    if across < MIN_PARTICLES_ACROSS:
        raise InputError(
            f"resolution too coarse: {across:.3g} mean particle diameters across h0 = "
            f"{h0:.4g} mm (at least {MIN_PARTICLES_ACROSS:g}); use more particles_across "
            "or a smaller mean_radius_mm")
    return r_mean, across


def _seed_centres(rng, geometry: _MeshDistance, bounds, clearance) -> np.ndarray:
    """Uniform random centres in the body, centre i at least clearance[i] inside."""
    n = len(clearance)
    centres = np.empty((n, 3))
    todo = np.arange(n)
    for _ in range(200):
        if todo.size == 0:
            break
        candidates = rng.uniform(bounds[0], bounds[1], size=(todo.size, 3))
        ok = geometry.signed(candidates, float(clearance.max()) * 1.01) >= clearance[todo]
        centres[todo[ok]] = candidates[ok]
        todo = todo[~ok]
    if todo.size:
        raise MeshError("could not place particles inside the mesh (is it thinner than the "
                        "particles?); use more particles_across or a smaller mean_radius_mm")
    return centres


def _worst_overlaps(centres, radii, keep, tol) -> np.ndarray:
    """Particles to drop so that no remaining pair overlaps by more than tol (greedy)."""
    from scipy.spatial import cKDTree

    drop = np.zeros(len(radii), dtype=bool)
    index = np.flatnonzero(keep)
    if index.size < 2:
        return drop
    c, r = centres[index], radii[index]
    pairs = cKDTree(c).query_pairs(2.0 * r.max(), output_type="ndarray")
    if len(pairs) == 0:
        return drop
    d = np.linalg.norm(c[pairs[:, 0]] - c[pairs[:, 1]], axis=1)
    rsum = r[pairs[:, 0]] + r[pairs[:, 1]]
    rel = 2.0 * (rsum - d) / rsum
    bad = pairs[rel > tol]
    # drop the smaller sphere of each offending pair (deterministic)
    for i, j in bad:
        if drop[index[i]] or drop[index[j]]:
            continue
        victim = i if (r[i], -i) < (r[j], -j) else j
        drop[index[victim]] = True
    return drop


def _largest_cluster(n: int, bonds: np.ndarray) -> np.ndarray:
    """Mask of the particles in the largest connected component of the bond graph."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    if n == 0:
        return np.zeros(0, dtype=bool)
    graph = coo_matrix((np.ones(len(bonds)), (bonds[:, 0], bonds[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    sizes = np.bincount(labels)
    return labels == int(np.argmax(sizes))


def _spatial_order(centres, cell) -> np.ndarray:
    """Stable order of particles by cell (z, y, x): neighbours stay close in memory."""
    idx = np.floor((centres - centres.min(axis=0)) / cell).astype(np.int64)
    return np.lexsort((centres[:, 0], idx[:, 0], idx[:, 1], idx[:, 2]))


@dataclasses.dataclass(frozen=True, eq=False)
class _Voxels:
    """Voxelised body: exact inside test at voxel centres, and the depth (EDT) of each voxel."""

    origin: np.ndarray  #: centre of voxel (0, 0, 0), mm
    h: float  #: voxel size, mm
    body: np.ndarray  #: bool, voxel centre inside the mesh
    depth: np.ndarray  #: distance from the voxel centre to the nearest outside voxel centre, mm

    @classmethod
    def of(cls, geometry: _MeshDistance, bounds, h: float) -> _Voxels:
        from scipy import ndimage

        extent = bounds[1] - bounds[0]
        h = max(float(h), float((np.prod(extent + 4 * h) / _VOXEL_BUDGET) ** (1.0 / 3.0)))
        pad = 2
        shape = np.ceil(extent / h).astype(int) + 2 * pad
        origin = bounds[0] + (0.5 - pad) * h
        axes = [origin[a] + np.arange(shape[a]) * h for a in range(3)]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        body = geometry.inside(grid).reshape(shape)
        depth = ndimage.distance_transform_edt(body, sampling=h)
        return cls(origin=origin, h=h, body=body, depth=depth)

    def depth_at(self, points: np.ndarray) -> np.ndarray:
        """Depth of the voxel containing each point (0 outside the grid)."""
        index = np.floor((points - self.origin) / self.h + 0.5).astype(np.int64)
        shape = np.array(self.depth.shape)
        ok = np.all((index >= 0) & (index < shape), axis=1)
        out = np.zeros(len(points))
        out[ok] = self.depth[tuple(index[ok].T)]
        return out


def _thin_fraction(voxels: _Voxels, thickness: float) -> float:
    """Volume fraction of the body in features thinner than ``thickness`` (mm).

    Local thickness at x is the diameter of the largest ball inside the body
    that covers x (Hildebrand & Ruegsegger 1997); the part thinner than T is
    what a morphological opening with a ball of radius T/2 removes (erode:
    depth > T/2; dilate: distance to the eroded set <= T/2).  Convex edges and
    corners are always thinner than T close to their tip, whatever the
    resolution, so only the removed voxels within T/2 of a *thin ridge* count:
    a voxel where the depth is a local maximum (3x3x3) below T/2, i.e. the
    mid-surface of a plate or the axis of a rod thinner than T.  Measured: 0 on
    a cube, the D20 x H10 disk and generated rocks at 5-16 particles across;
    0.13-0.16 on a block with a fin (13 % of the volume) thinner than T.
    """
    from scipy import ndimage

    t = 0.5 * thickness
    body, depth = voxels.body, voxels.depth
    n_body = int(body.sum())
    if n_body == 0:
        return 1.0
    core = depth > t
    if core.any():
        lost = body & (ndimage.distance_transform_edt(~core, sampling=voxels.h) > t)
    else:
        lost = body
    ridge = body & (depth <= t) & (depth == ndimage.maximum_filter(depth, size=3))
    if not (lost.any() and ridge.any()):
        return 0.0
    near_ridge = ndimage.distance_transform_edt(~ridge, sampling=voxels.h) <= t + voxels.h
    return float((lost & near_ridge).sum() / n_body)


def _bulk_solid_fraction(centres, radii, voxels: _Voxels, depth: float, seed: int,
                         n_points: int = 40_000) -> tuple[float, int]:
    """Fraction of uniform random points deeper than ``depth`` inside a sphere, and their count.

    Depth is read from the voxelisation (conservatively: voxel depth > depth + h).
    The points come from their own generator (seeded from ``seed``), so the
    estimate never changes the packing.
    """
    from scipy.spatial import cKDTree

    rng = np.random.default_rng([int(seed), 1])
    lo = centres.min(axis=0) - radii.max()
    hi = centres.max(axis=0) + radii.max()
    points = np.empty((0, 3))
    for _ in range(50):
        batch = rng.uniform(lo, hi, size=(n_points, 3))
        batch = batch[voxels.depth_at(batch) > depth + voxels.h]
        points = np.concatenate([points, batch])[:n_points]
        if len(points) >= n_points:
            break
    if len(points) == 0:
        return float("nan"), 0
    k = min(16, len(radii))
    dist, index = cKDTree(centres).query(points, k=k)
    dist = dist.reshape(len(points), k)
    index = index.reshape(len(points), k)
    return float(np.any(dist < radii[index], axis=1).mean()), int(len(points))


def _packing_info(centres, radii, bonds, geometry, voxels, volume, **kw) -> dict[str, Any]:
    from scipy.spatial import cKDTree

    n = len(radii)
    pairs = cKDTree(centres).query_pairs(2.0 * radii.max(), output_type="ndarray")
    if len(pairs):
        d = np.linalg.norm(centres[pairs[:, 0]] - centres[pairs[:, 1]], axis=1)
        rsum = radii[pairs[:, 0]] + radii[pairs[:, 1]]
        rel = 2.0 * (rsum - d) / rsum
        touching = rel > 0
    else:
        rel = np.zeros(0)
        touching = rel > 0
    sd = geometry.signed(centres, 2.0 * radii.max())
    protrusion = np.maximum(radii - sd, 0.0) / radii
    if len(bonds):
        bd = np.linalg.norm(centres[bonds[:, 0]] - centres[bonds[:, 1]], axis=1)
        brs = radii[bonds[:, 0]] + radii[bonds[:, 1]]
        bond_gap = 2.0 * (bd - brs) / brs
    else:
        bond_gap = np.zeros(1)
    if len(pairs):
        bonded = np.isin(pairs[:, 0] * n + pairs[:, 1], bonds[:, 0] * n + bonds[:, 1])
        unbonded_gap = -0.5 * rel[~bonded]
        min_unbonded_gap = float(unbonded_gap.min()) if unbonded_gap.size else float("inf")
    else:
        min_unbonded_gap = float("inf")
    closing = kw["closing"]
    solid = float(np.sum(4.0 / 3.0 * math.pi * radii**3))
    bulk_solid, n_points = _bulk_solid_fraction(centres, radii, voxels,
                                                2.0 * kw["r_mean"], kw["seed"])
    bulk_error = math.sqrt(max(bulk_solid * (1 - bulk_solid), 1e-12) / max(n_points, 1))
    return {
        "algorithm": PACKING_ALGORITHM,
        "algorithm_version": PACKING_VERSION,
        "seed": int(kw["seed"]),
        "particles_across": float(kw["particles_across"]),
        "mean_radius_mm": float(kw["r_mean"]),
        "achieved_mean_radius_mm": float(radii.mean()),
        "r_min_mm": float(kw["r_min"]),
        "r_max_mm": float(kw["r_max"]),
        "radius_ratio": float(kw["radius_ratio"]),
        "radius_distribution": ("uniform on [r_min, r_max], then adjusted by the closing "
                                "(at most max_radius_change_rel, kept in [r_min, r_max])"),
        "target_bulk_porosity": float(kw["porosity"]),
        "porosity": 1.0 - solid / volume,
        "porosity_definition": "1 - sum(4/3 pi r^3) / mesh volume",
        "bulk_porosity": 1.0 - bulk_solid,
        "bulk_porosity_definition": (
            f"1 - fraction of {n_points} random points deeper than 2 r_mean "
            f"covered by a sphere (Monte Carlo, std. error {bulk_error:.1g})"),
        "mesh_volume_mm3": float(volume),
        "overlap_tolerance": float(kw["overlap_tolerance"]),
        "max_overlap_rel": float(rel.max()) if touching.any() else 0.0,
        "mean_overlap_rel": float(rel[touching].mean()) if touching.any() else 0.0,
        "overlap_definition": "(r_i + r_j - d_ij) / ((r_i + r_j) / 2) over overlapping pairs",
        "max_protrusion_rel": float(protrusion.max()),
        "protrusion_definition": "(r_i - signed distance of the centre to the surface) / r_i",
        "n_particles": int(n),
        "n_particles_seeded": int(kw["n_target"]),
        "n_bonds": int(len(bonds)),
        "bonds_per_particle": float(len(bonds) / n),
        "max_bond_gap_rel": float(bond_gap.max()),
        "mean_bond_gap_rel": float(bond_gap.mean()),
        "bond_gap_definition": "(d_ij - r_i - r_j) / ((r_i + r_j) / 2) over bonded pairs",
        "gap_tolerance": float(kw["gap_tolerance"]),
        "bond_rule": ("pairs that touch, |d_ij - (r_i + r_j)| <= touch_tolerance (r_i + r_j), "
                      "after closing the gaps of the pairs selected within gap_tolerance"),
        "touch_tolerance": float(TOUCH_TOLERANCE),
        "unbonded_clearance": float(UNBONDED_CLEARANCE),
        "max_bond_strain": float(np.abs(bond_gap).max()) / 2.0,
        "bond_strain_definition": "|d_ij - (r_i + r_j)| / (r_i + r_j) over bonded pairs",
        "min_unbonded_gap_rel": min_unbonded_gap,
        "unbonded_gap_definition": ("(d_ij - r_i - r_j) / (r_i + r_j) over unbonded pairs "
                                    "closer than 2 r_max"),
        "n_bonds_selected": int(closing["n_selected"]),
        "bonds_dropped_by_closing": int(closing["n_dropped"]),
        "n_bonds_closed": int(closing["n_closed"]),
        "n_particles_removed_after_closing": int(closing["n_removed_after"]),
        "closing_sweeps": int(closing["sweeps"]),
        "closing_converged": bool(closing["converged"]),
        "max_abs_bond_gap_before_closing_rel": float(closing["max_abs_gap_before_rel"]),
        "max_abs_bond_gap_rel": float(np.abs(bond_gap).max()),
        "max_radius_change_rel": float(closing["max_radius_change_rel"]),
        "dropped": {k: int(v) for k, v in kw["dropped"].items()},
        "n_dropped": int(sum(kw["dropped"].values())),
        "relaxation_sweeps": int(kw["sweeps"]),
        "thin_fraction": float(kw["thin_fraction"]),
        "thin_diameters": float(kw["thin_diameters"]),
        "units": "mm in info, m in the arrays",
    }
