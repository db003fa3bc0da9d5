"""Procedural rock-fragment generator in the spirit of Blender's Rock Generator.

Blender 3.6's *Add Mesh: Extra Objects > Rock Generator* (the tool the paper
used, REFERENCE.md section 2) starts from a small polyhedral cage, subdivides
it, displaces it with a Voronoi (Worley F1) cell texture and with fBm noise,
and smooths the result.  This module does the same with numpy, scipy and
trimesh, from one ``numpy.random.Generator`` seeded by the caller, so the same
seed and parameters give the same vertices (and the same STL bytes).

Pipeline of :func:`generate_rock` (lengths in mm at the *nominal* size, the
farthest base vertex 10 mm from the centre; the library rescales every rock to
a 10 mm minimum-bounding-sphere radius afterwards):

1. **Cage** (:func:`build_cage`): ``cage_vertices`` well-spread directions (a
   Fibonacci lattice, randomly rotated, jittered by ``cage_jitter``) at radii
   ``1 + cage_jitter N(0, 1)``, turned into their principal frame and given the
   extents ``2 (1, axis_ratio_b, axis_ratio_c)`` there, sheared by ``skew``;
   the convex hull.
2. **Subdivision** (:func:`subdivide`): ``flat_subdivisions`` planar midpoint
   splits (more keep the cage facets flatter and their edges sharper), then
   Loop subdivisions (Loop 1987, the triangle analogue of Blender's
   Catmull-Clark) into :data:`FACE_COUNT_RANGE`: a smooth convex base.
3. **Worley cells** (:func:`worley_relief`): ``worley_cells`` feature points on
   the base; cell boundaries rise by up to ``worley_relief`` of the local
   radius above the cell centres (Worley 1996): ridges and shallow dimples.
4. **fBm roughness** (:func:`fbm_field`): spectral synthesis, ``fbm_octaves``
   octaves of random plane waves from ``fbm_wavelength_mm`` down, RMS
   ``fbm_relief`` of the local radius.
5. **Smoothing** (:func:`laplacian_smooth`): ``smoothing_iterations`` umbrella
   steps ``v <- v + smoothing_factor (mean(neighbours) - v)``.
6. **Proportions** (:func:`proportion_stretch`): a linear stretch along the
   principal axes gives the inertia-equivalent ellipsoid exactly the ratios
   ``(1, axis_ratio_b, axis_ratio_c)``, so I3/I1 is a design input.
7. **Scoops** (:func:`scoop_sink`): ``scoop_count`` conchoidal pits of radius
   ``scoop_radius_mm`` sunk toward the centre by up to ``scoop_depth_mm``,
   capped so thin rocks stay thick; smoothed, and stretched once more to the
   designed proportions.

Every displacement (3, 4, 7) moves a vertex along its ray from the centre
(Blender moves along normals; on a compact rock the two nearly agree): the base
is convex, hence star-shaped about its centre, rays stay rays under the linear
stretch, and a surface moved along rays with positive radii stays star-shaped,
so it cannot fold over or cross itself however deep the scoops or high the
ridges.  Only the umbrella smoothing moves vertices off their rays, slightly.
Every output is still checked (:func:`~shapematters.descriptors.meshcheck.check_rock`):
finite, closed (watertight), consistently wound, one body, positive volume, no
degenerate faces, no fold, and no two triangles crossing (an exact R-tree and
segment-triangle test,
:func:`~shapematters.descriptors.meshcheck.count_self_intersections`).
:func:`generate_valid_rock` rejects anything that fails and redraws with a
derived seed, recording every rejected draw and its reason.

Presets, the parameter *ranges* a library's design samples, live in
:mod:`shapematters.descriptors.presets` (re-exported here: ``PRESETS``,
``get_preset``, ``RockPreset``, ``DESIGN_FACTORS``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from shapematters.descriptors.meshcheck import (  # noqa: F401 - part of this module's API
    MAX_DIHEDRAL_TURN_DEG,
    check_rock,
    count_self_intersections,
)
from shapematters.descriptors.presets import (  # noqa: F401 - part of this module's API
    DESIGN_FACTORS,
    GEOMETRIC_FACTORS,
    PRESETS,
    SQUARED_FACTORS,
    RockPreset,
    axis_ratios,
    get_preset,
)
from shapematters.errors import CalculationFailed, InputError

#: Bumped whenever a change to this module changes the generated vertices.
GENERATOR_VERSION = "1.1"

#: Distance (mm) of the farthest base vertex from the centre before the
#: displacements; the mm amplitudes in :class:`RockParams` are at this size.
NOMINAL_SEMI_AXIS_MM = 10.0

#: Faces of a generated rock are kept in this window (the library's meshes are
#: later packed with spheres and measured, so they must stay modest).
FACE_COUNT_RANGE = (5_000, 20_000)

#: Angular jitter of the cage directions per unit ``cage_jitter``, in units of
#: the mean angular spacing ``2 / sqrt(cage_vertices)`` of the lattice.
CAGE_ANGULAR_JITTER = 3.0

#: Percentile of the Worley F1 distance at which the relief saturates (see
#: :func:`worley_relief`): keeps the highest ridges from rising into horns.
WORLEY_CLIP_PERCENTILE = 85.0

#: A scoop sinks a vertex by at most this fraction of its distance from the
#: centre, times that distance over the largest (see :func:`scoop_sink`).
SCOOP_RADIUS_FRACTION = 0.95


@dataclass(frozen=True)
class RockParams:
    """Concrete parameters of one rock; with a seed they fix its mesh exactly.

    Lengths are in mm at the nominal size (farthest base vertex 10 mm from the
    centre); reliefs are fractions of the local distance from the centre.

    Attributes
    ----------
    cage_vertices : int
        Vertices of the polyhedral cage (Blender's cages have 7-10).
    cage_jitter : float
        Relative standard deviation of the cage vertices' radii; their
        directions are jittered by ``CAGE_ANGULAR_JITTER * cage_jitter`` lattice
        spacings.
    axis_ratio_b, axis_ratio_c : float
        Semi-axes relative to the longest (intermediate and short) of the cage
        and, with ``match_proportions``, exactly of the finished rock's
        inertia-equivalent ellipsoid (so ``I3/I1 = (1 + b^2) / (b^2 + c^2)``).
    skew : float
        Magnitude of the random shear applied to the cage (0 = none).
    flat_subdivisions : int
        Planar midpoint subdivisions before Loop subdivision (0-2); more keep
        the cage facets flatter and the edges between them sharper.
    loop_subdivisions : int or None
        Loop subdivisions; ``None`` picks the number that lands the face count
        in :data:`FACE_COUNT_RANGE`.
    worley_cells : int
        Worley feature points (dimples) on the surface.
    worley_relief : float
        Relief of the Worley cells relative to the local distance from the
        centre: cell boundaries rise by up to ``worley_relief * r`` above the
        cell centres (ridges around shallow dimples).
    worley_exponent : float
        Shape of a dimple: 1 gives cones, 2 gives paraboloidal scallops.
    scoop_count : int
        Conchoidal scoops (pits) sunk toward the centre (see
        :func:`scoop_sink`); 0 for none.
    scoop_depth_mm : float
        Largest sink of a scoop, mm (each scoop draws ``U(0.6, 1)`` of it).
    scoop_radius_mm : float
        Radius of a scoop on the surface, mm.
    fbm_relief : float
        RMS of the fBm roughness relative to the local distance from the
        centre (dimensionless): a vertex moves by ``fbm_relief * r * n(x)``
        with ``n`` of unit RMS over the vertices, so a rod is as rough in
        proportion to its thickness as a compact rock.
    fbm_wavelength_mm : float
        Wavelength of the first fBm octave, mm.
    fbm_octaves : int
    fbm_lacunarity : float
        Wavelength ratio between successive octaves.
    fbm_gain : float
        Amplitude ratio between successive octaves (0.5 gives a Hurst
        exponent of 1 with lacunarity 2).
    smoothing_iterations : int
    smoothing_factor : float
        Laplacian step ``f`` in ``v <- v + f (mean(neighbours) - v)``.
    match_proportions : bool
        Stretch the rock along its principal axes, before the scoops and once
        more after them, so that its inertia-equivalent ellipsoid has exactly
        the semi-axis ratios ``(1, axis_ratio_b, axis_ratio_c)``
        (:func:`proportion_stretch`).
    """

    cage_vertices: int = 9
    cage_jitter: float = 0.12
    axis_ratio_b: float = 0.8
    axis_ratio_c: float = 0.6
    skew: float = 0.1
    flat_subdivisions: int = 1
    loop_subdivisions: int | None = None
    worley_cells: int = 14
    worley_relief: float = 0.25
    worley_exponent: float = 2.0
    scoop_count: int = 0
    scoop_depth_mm: float = 0.0
    scoop_radius_mm: float = 4.5
    fbm_relief: float = 0.025
    fbm_wavelength_mm: float = 4.0
    fbm_octaves: int = 4
    fbm_lacunarity: float = 2.0
    fbm_gain: float = 0.5
    smoothing_iterations: int = 2
    smoothing_factor: float = 0.5
    match_proportions: bool = True

    def __post_init__(self):
        checks = [
            (4 <= self.cage_vertices <= 64, "cage_vertices must be in 4..64"),
            (0.0 <= self.cage_jitter <= 0.4, "cage_jitter must be in [0, 0.4]"),
            (0.1 <= self.axis_ratio_c <= self.axis_ratio_b <= 1.0,
             "axis ratios need 0.1 <= axis_ratio_c <= axis_ratio_b <= 1"),
            (0.0 <= self.skew <= 0.5, "skew must be in [0, 0.5]"),
            (0 <= self.flat_subdivisions <= 3, "flat_subdivisions must be in 0..3"),
            (self.loop_subdivisions is None or 0 <= self.loop_subdivisions <= 6,
             "loop_subdivisions must be None or in 0..6"),
            (1 <= self.worley_cells <= 500, "worley_cells must be in 1..500"),
            (0.0 <= self.worley_relief <= 1.0, "worley_relief must be in [0, 1]"),
            (0.5 <= self.worley_exponent <= 4.0, "worley_exponent must be in [0.5, 4]"),
            (0 <= self.scoop_count <= 20, "scoop_count must be in 0..20"),
            (0.0 <= self.scoop_depth_mm <= 15.0, "scoop_depth_mm must be in [0, 15]"),
            (0.5 <= self.scoop_radius_mm <= 20.0, "scoop_radius_mm must be in [0.5, 20]"),
            (0.0 <= self.fbm_relief <= 0.2, "fbm_relief must be in [0, 0.2]"),
            (self.fbm_wavelength_mm > 0, "fbm_wavelength_mm must be positive"),
            (1 <= self.fbm_octaves <= 8, "fbm_octaves must be in 1..8"),
            (self.fbm_lacunarity > 1.0, "fbm_lacunarity must exceed 1"),
            (0.0 < self.fbm_gain < 1.0, "fbm_gain must be in (0, 1)"),
            (0 <= self.smoothing_iterations <= 50, "smoothing_iterations must be in 0..50"),
            (0.0 <= self.smoothing_factor <= 1.0, "smoothing_factor must be in [0, 1]"),
        ]
        for ok, message in checks:
            if not ok:
                raise InputError(f"invalid rock parameters: {message}")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


# --------------------------------------------------------------------------- #
# Building blocks
# --------------------------------------------------------------------------- #


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    """Uniform random rotation matrix (QR of a Gaussian matrix, sign-fixed)."""
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def _fibonacci_directions(n: int) -> np.ndarray:
    """``n`` nearly uniform unit vectors (the golden-angle spiral)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = np.pi * (1.0 + 5.0**0.5) * k
    rho = np.sqrt(1.0 - z * z)
    return np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])


def build_cage(params: RockParams, rng: np.random.Generator):
    """Convex polyhedral cage: ``(vertices (n, 3) mm, faces (m, 3))``, outward wound."""
    from scipy.spatial import ConvexHull

    n = params.cage_vertices
    directions = _fibonacci_directions(n) @ _random_rotation(rng).T
    # Angular jitter, then radial jitter; clipped so no vertex nears the centre.
    directions = directions + CAGE_ANGULAR_JITTER * params.cage_jitter * (2.0 / np.sqrt(n)) \
        * rng.standard_normal((n, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    radii = np.clip(1.0 + params.cage_jitter * rng.standard_normal(n), 0.6, 1.4)
    points = directions * radii[:, None]
    # Turn the jittered cage into its principal frame and give it exactly the
    # extents 2 * (1, b, c) * 10 mm there, so the design's axis ratios are the
    # cage's real proportions, not a scaling of an already lopsided cloud.
    centred = points - points.mean(axis=0)
    _, _, axes = np.linalg.svd(centred, full_matrices=False)
    local = centred @ axes.T
    local -= 0.5 * (local.max(axis=0) + local.min(axis=0))
    local /= 0.5 * (local.max(axis=0) - local.min(axis=0))
    scale = NOMINAL_SEMI_AXIS_MM * np.array([1.0, params.axis_ratio_b, params.axis_ratio_c])
    # Then a random shear (Blender's skew) and the longest semi-axis back to nominal.
    shear = np.eye(3) + params.skew * np.triu(rng.uniform(-1.0, 1.0, (3, 3)), 1)
    points = (local * scale) @ shear.T
    points *= NOMINAL_SEMI_AXIS_MM / np.max(np.abs(points[:, 0]))
    hull = ConvexHull(points)
    vertices = points[hull.vertices]
    remap = np.full(len(points), -1)
    remap[hull.vertices] = np.arange(len(hull.vertices))
    faces = remap[hull.simplices]
    # Qhull's simplices are not consistently oriented: orient each outward.
    centre = vertices.mean(axis=0)
    tri = vertices[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    outward = np.einsum("ij,ij->i", normal, tri.mean(axis=1) - centre) > 0
    faces[~outward] = faces[~outward][:, ::-1]
    return vertices, faces


def subdivide(vertices, faces, flat: int, loop: int | None):
    """Planar midpoint splits, then Loop subdivisions into :data:`FACE_COUNT_RANGE`."""
    import trimesh

    for _ in range(flat):
        vertices, faces = trimesh.remesh.subdivide(vertices, faces)
    if loop is None:
        lo, hi = FACE_COUNT_RANGE
        loop = 0
        while len(faces) * 4 ** (loop + 1) <= hi:
            loop += 1
        if len(faces) * 4**loop < lo:  # pragma: no cover - window is a factor 4 wide
            raise CalculationFailed("cannot reach the face-count window by subdivision")
    if loop:
        vertices, faces = trimesh.remesh.subdivide_loop(vertices, faces, iterations=loop)
    return np.asarray(vertices, dtype=float), np.asarray(faces, dtype=np.int64)


def sample_surface_points(vertices, faces, count: int, rng: np.random.Generator,
                          weights: np.ndarray | None = None) -> np.ndarray:
    """``count`` random points on a triangle mesh, from ``rng``.

    A face is chosen with probability proportional to its area (times
    ``weights[face]`` if given), the point uniformly inside it.
    """
    tri = vertices[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    if weights is not None:
        area = area * weights
    chosen = rng.choice(len(faces), size=count, p=area / area.sum())
    r1, r2 = rng.random(count), rng.random(count)
    flip = r1 + r2 > 1.0
    r1[flip], r2[flip] = 1.0 - r1[flip], 1.0 - r2[flip]
    t = tri[chosen]
    return t[:, 0] + r1[:, None] * (t[:, 1] - t[:, 0]) + r2[:, None] * (t[:, 2] - t[:, 0])


def worley_relief(vertices, faces, params: RockParams, rng: np.random.Generator) -> np.ndarray:
    """Worley-F1 relief per vertex (dimensionless, >= 0), 0 at the feature points.

    ``h = worley_relief * min(F1 / F1_p, 1) ** worley_exponent``, F1 the
    distance from the vertex to the nearest of ``worley_cells`` feature points
    drawn on the surface (Worley 1996, "A cellular texture basis function"),
    ``F1_p`` its :data:`WORLEY_CLIP_PERCENTILE` percentile.  The
    vertex's distance from the centre is multiplied by ``1 + h``: a relative
    relief, so ridges on a thin rod stay in proportion to its thickness.
    """
    from scipy.spatial import cKDTree

    features = sample_surface_points(vertices, faces, params.worley_cells, rng)
    if params.worley_relief == 0.0:
        return np.zeros(len(vertices))
    f1, _ = cKDTree(features).query(vertices)
    # Normalised by a high percentile and clipped, not by the maximum: the few
    # Voronoi vertices farthest from every feature point would otherwise rise
    # into horns; clipped, the highest ridges become rounded plateaus.
    level = np.minimum(f1 / np.percentile(f1, WORLEY_CLIP_PERCENTILE), 1.0)
    return params.worley_relief * level ** params.worley_exponent


def scoop_sink(vertices, faces, radius, params: RockParams,
               rng: np.random.Generator) -> np.ndarray:
    """Sink (mm, >= 0) of ``scoop_count`` conchoidal scoops, toward the centre.

    Scoop ``i`` is centred on a surface point ``p_i`` with depth
    ``D_i = scoop_depth_mm * U(0.6, 1)``; a vertex at distance ``F_i`` from it
    sinks by ``D_i (1 - (F_i / scoop_radius_mm)^2)^2`` (zero beyond the radius),
    overlapping scoops adding (a smooth sum, no crease).  The sink is capped
    at ``SCOOP_RADIUS_FRACTION * r * (r / r_max)``, ``r`` the vertex's
    distance from the centre: up to 95 % of the way in where the rock is
    thickest, but only a third of the way into a rod or a flake of 0.4 of its
    length, so thin rocks never get holes and keep at least about 60 % of
    their half-thickness under a scoop.
    """
    count = max(params.scoop_count, 1)  # same random stream whether or not scoops are on
    centres = sample_surface_points(vertices, faces, count, rng)
    depths = params.scoop_depth_mm * rng.uniform(0.6, 1.0, count)
    if params.scoop_count == 0 or params.scoop_depth_mm == 0.0:
        return np.zeros(len(vertices))
    dist = np.linalg.norm(vertices[:, None, :] - centres[None, :, :], axis=2)
    t = np.clip(dist / params.scoop_radius_mm, 0.0, 1.0)
    sink = (depths[None, :] * (1.0 - t**2) ** 2).sum(axis=1)
    return np.minimum(sink, SCOOP_RADIUS_FRACTION * radius * (radius / radius.max()))


def fbm_field(points: np.ndarray, params: RockParams, rng: np.random.Generator,
              waves_per_octave: int = 16) -> np.ndarray:
    """Zero-mean fBm value at ``points`` by spectral synthesis, unit variance in law.

    Octave ``o`` is ``sqrt(2/K) sum_k cos(2 pi (e_k . x) / lambda_o + phi_k)`` with
    ``K`` random unit directions ``e_k``, uniform phases ``phi_k`` and wavelength
    ``lambda_o = fbm_wavelength_mm / fbm_lacunarity ** o``; octaves are summed with
    weights ``fbm_gain ** o`` (Mandelbrot & Van Ness 1968; Musgrave's fBm).
    """
    total = np.zeros(len(points))
    weight_sq = 0.0
    for octave in range(params.fbm_octaves):
        directions = rng.standard_normal((waves_per_octave, 3))
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
        phases = rng.uniform(0.0, 2.0 * np.pi, waves_per_octave)
        wavelength = params.fbm_wavelength_mm / params.fbm_lacunarity**octave
        weight = params.fbm_gain**octave
        arg = (2.0 * np.pi / wavelength) * (points @ directions.T) + phases
        total += weight * np.sqrt(2.0 / waves_per_octave) * np.cos(arg).sum(axis=1)
        weight_sq += weight**2
    return total / np.sqrt(weight_sq)


def proportion_stretch(vertices, faces, ratios) -> tuple[np.ndarray, np.ndarray]:
    """Linear map giving a solid the semi-axis ratios ``ratios``: ``(matrix, origin)``.

    The second moment ``C = int (x - x0)(x - x0)^T dV`` of a solid ellipsoid is
    ``V/5 diag(a^2, b^2, c^2)``, so the inertia-equivalent ellipsoid's semi-axes
    are proportional to the square roots of C's eigenvalues.  The map
    ``x -> x0 + M (x - x0)`` with ``M = Q diag(s) Q^T`` (Q the eigenvectors,
    x0 the centroid) turns C into ``Q diag(s^2 lambda) Q^T``, so
    ``s_i = ratio_i / sqrt(lambda_i)`` gives the target ratios exactly, and so
    the principal-moment ratios (``I3/I1 = (1 + b^2) / (b^2 + c^2)``).  A
    linear map sends a surface that does not cross itself to one that does
    not either.  The longest semi-axis keeps its length.
    """
    import trimesh

    props = trimesh.Trimesh(vertices=vertices, faces=faces, process=False).mass_properties
    inertia = np.asarray(props["inertia"], dtype=float)
    second_moment = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    eigenvalues, eigenvectors = np.linalg.eigh(second_moment)  # ascending
    axes = eigenvectors[:, ::-1]  # long, intermediate, short
    current = np.sqrt(eigenvalues[::-1])
    target = np.sort(np.asarray(ratios, dtype=float))[::-1] * current[0]
    matrix = (axes * (target / current)) @ axes.T
    return matrix, np.asarray(props["center_mass"], dtype=float)


def laplacian_smooth(vertices, faces, iterations: int, factor: float) -> np.ndarray:
    """Umbrella smoothing ``v <- v + f (mean(neighbours) - v)``, ``iterations`` times."""
    if iterations == 0 or factor == 0.0:
        return vertices
    from scipy.sparse import coo_matrix

    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edges = np.unique(np.sort(edges, axis=1), axis=0)
    n = len(vertices)
    rows = np.concatenate([edges[:, 0], edges[:, 1]])
    cols = np.concatenate([edges[:, 1], edges[:, 0]])
    adjacency = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n)).tocsr()
    degree = np.asarray(adjacency.sum(axis=1)).ravel()
    v = vertices.copy()
    for _ in range(iterations):
        v = v + factor * (adjacency @ v / degree[:, None] - v)
    return v


# --------------------------------------------------------------------------- #
# The generator
# --------------------------------------------------------------------------- #


def generate_rock(params: RockParams, seed: int):
    """One rock mesh (``trimesh.Trimesh``, mm at the nominal size).

    Deterministic: every random number comes from ``numpy.random.default_rng(seed)``.
    The mesh is *not* checked here; use :func:`generate_valid_rock`.
    """
    import trimesh

    rng = np.random.default_rng(seed)
    cage_vertices, cage_faces = build_cage(params, rng)
    vertices, faces = subdivide(cage_vertices, cage_faces, params.flat_subdivisions,
                                params.loop_subdivisions)
    # Loop subdivision shrinks the surface inside its cage: rescale so the
    # farthest vertex is at the nominal 10 mm, making the mm amplitudes below
    # (scoop depth and radius, fBm RMS) close to their sizes after normalisation.
    vertices = vertices - vertices.mean(axis=0)
    vertices *= NOMINAL_SEMI_AXIS_MM / np.linalg.norm(vertices, axis=1).max()
    # Every displacement moves a vertex along its ray from the base centre
    # (Blender moves along normals; on a compact rock the two nearly agree).
    # The base is convex, hence star-shaped about its centre, and moving
    # vertices along their rays keeps it so: the surface can neither fold
    # over nor cross itself however deep the scoops or high the ridges.
    centre = vertices.mean(axis=0)
    ray = vertices - centre
    radius = np.linalg.norm(ray, axis=1)
    ray /= radius[:, None]
    displacement = radius * worley_relief(vertices, faces, params, rng)
    if params.fbm_relief > 0.0:
        noise = fbm_field(vertices, params, rng)
        noise -= noise.mean()
        noise /= np.sqrt(np.mean(noise**2))
        displacement = displacement + params.fbm_relief * radius * noise
    # Never closer to the centre than a tenth of the base radius (guards
    # extreme fBm; the terms above stay far from it).
    vertices = centre + ray * np.maximum(radius + displacement, 0.1 * radius)[:, None]
    # Smooth before matching the proportions: umbrella smoothing shrinks thin
    # parts fastest, which would stretch I3/I1 if done after.
    vertices = laplacian_smooth(vertices, faces, params.smoothing_iterations,
                                params.smoothing_factor)
    if params.match_proportions:
        # A linear map: rays from the centre stay rays from the mapped centre.
        stretch, origin = proportion_stretch(vertices, faces,
                                             (1.0, params.axis_ratio_b, params.axis_ratio_c))
        vertices = origin + (vertices - origin) @ stretch.T
        centre = origin + (centre - origin) @ stretch.T
    # Scoops last, so they are not stretched, along the rays from the centre,
    # capped relative to the radius they cut into.
    ray = vertices - centre
    radius = np.linalg.norm(ray, axis=1)
    ray /= radius[:, None]
    radius = radius - scoop_sink(vertices, faces, radius, params, rng)
    vertices = centre + ray * radius[:, None]
    # Round the scoops' rims and floors (the cap leaves a crease).
    vertices = laplacian_smooth(vertices, faces, params.smoothing_iterations,
                                params.smoothing_factor)
    if params.match_proportions:
        # Scoops shift the second moments a little (a rod's I3/I1 by up to
        # ~10 %): correct once more, a small stretch.
        stretch, origin = proportion_stretch(vertices, faces,
                                             (1.0, params.axis_ratio_b, params.axis_ratio_c))
        vertices = origin + (vertices - origin) @ stretch.T
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)


@dataclass(frozen=True)
class GeneratedRock:
    """A generated, checked rock with the provenance needed to rebuild it."""

    mesh: object  #: trimesh.Trimesh, mm at the nominal size
    params: RockParams
    seed: int  #: the seed that produced ``mesh`` (after any redraws)
    attempt: int  #: 0 for the first draw
    rejected: tuple[tuple[int, str], ...]  #: (seed, reason) of each rejected draw


def derive_seed(*keys: int) -> int:
    """A 32-bit seed derived from integer keys (numpy SeedSequence hashing)."""
    return int(np.random.SeedSequence([int(k) for k in keys]).generate_state(1)[0])


def generate_valid_rock(params: RockParams, seed: int, max_attempts: int = 25) -> GeneratedRock:
    """Generate with ``seed``; reject and redraw (seed ``derive_seed(seed, k)``) until valid.

    Raises :class:`~shapematters.errors.CalculationFailed` after ``max_attempts``
    rejected draws (parameters too extreme).
    """
    rejected = []
    for attempt in range(max_attempts):
        draw_seed = seed if attempt == 0 else derive_seed(seed, attempt)
        mesh = generate_rock(params, draw_seed)
        reason = check_rock(mesh)
        if reason is None:
            return GeneratedRock(mesh, params, draw_seed, attempt, tuple(rejected))
        rejected.append((draw_seed, reason))
    raise CalculationFailed(
        f"{max_attempts} draws from seed {seed} were all rejected (last: {rejected[-1][1]}); "
        "the parameters are too extreme, reduce worley_relief, scoop_depth_mm or fbm_relief"
    )
