"""All 21 shape descriptors of a closed mesh: :func:`compute`.

Definitions, units and references live in
:mod:`shapematters.descriptors.catalogue`; this module measures them.  Every
quantity is a function of the geometry alone: a rigid motion of the mesh
changes none of them, and a uniform scaling by ``s`` multiplies the lengths by
``s`` and SA/V by ``1/s`` (all samplings are tied to face order and relative
areas, every length scale to the specimen's own size).
"""

from __future__ import annotations

import numpy as np

from shapematters.descriptors import form, geometry, outline, surface
from shapematters.descriptors.catalogue import DESCRIPTORS, METHODS
from shapematters.descriptors.meshio import load_mesh
from shapematters.errors import InputError

ANGULARITY_SAMPLINGS = ("vertices", "uniform")
#: smoothing length of the texture reference surface, as a fraction of d_eq
ROUGHNESS_SCALE = 0.1
#: correlation-dimension radii, as fractions of d_eq, and sample count
FRACTAL_RADII = (0.08, 0.32)
FRACTAL_SAMPLES = 3000
#: the uniform angularity quadrature uses faces no longer than d_eq / this
REFINE_EDGE_DIVISOR = 40.0
#: the default definition of each descriptor that has several (see ``METHODS``)
DEFAULT_METHODS = {key: next(iter(methods)) for key, methods in METHODS.items()}


def compute(mesh, units: str = "mm", angularity_sampling: str = "vertices",
            roughness_scale: float = ROUGHNESS_SCALE, repair: bool = False,
            seed: int = 0, roughness: str | None = None, roundness: str | None = None
            ) -> dict[str, float]:
    """The 21 shape descriptors of a closed mesh, as ``{key: float}``.

    Parameters
    ----------
    mesh : trimesh.Trimesh or path
        A mesh in memory, or an STL, PLY, OBJ or OFF file.  It is validated by
        :func:`~shapematters.descriptors.load_mesh` (closed, one body, ...).
    units : {"mm", "m", "cm", "in"}
        Unit of the mesh coordinates; results are always in mm.
    angularity_sampling : {"vertices", "uniform"}
        Directions for the Masad angularity index: the mesh vertices (as the
        paper's STL evaluation; faceting raises AI, the D20 x H10 32-gon disk
        gives about 0.18) or uniform in solid angle (about 0.10 for the disk).
    roughness_scale : float
        Smoothing length of the texture reference surface over ``d_eq``
        (used by ``roughness="texture"`` and ``roundness="crease"``).
    repair : bool
        Try trimesh's repairs before validating (see ``load_mesh``).
    seed : int
        Seed of the surface samples (inscribed sphere, fractal dimension).
    roughness : {"sphere", "ellipsoid", "texture"}, optional
        Reference surface of Sq and Sa: the least-squares sphere (default), the
        equivalent ellipsoid or the feature-preserving smoothed surface
        (:data:`~shapematters.descriptors.catalogue.METHODS`).
    roundness : {"outline", "outline_chart", "crease"}, optional
        Definition of Wadell roundness (default ``"outline"``; see ``METHODS``).

    Returns
    -------
    dict
        Keys and order of :data:`~shapematters.descriptors.DESCRIPTORS`; units
        there (mm, mm^-1 or dimensionless).
    """
    methods = check_methods(roughness=roughness, roundness=roundness)
    if angularity_sampling not in ANGULARITY_SAMPLINGS:
        raise InputError(f"unknown angularity sampling {angularity_sampling!r}; use one of "
                         f"{', '.join(ANGULARITY_SAMPLINGS)}")
    if not roughness_scale > 0:
        raise InputError(f"roughness_scale must be positive, got {roughness_scale}")
    validated = load_mesh(mesh, units=units, repair=repair)
    return compute_validated(validated, angularity_sampling, roughness_scale, seed,
                             roughness=methods["rms_roughness"],
                             roundness=methods["roundness"])


def check_methods(roughness: str | None = None, roundness: str | None = None
                  ) -> dict[str, str]:
    """``{descriptor key: method}`` with the defaults filled in; an unknown
    method is an :class:`~shapematters.errors.InputError` naming the choices."""
    chosen = {"rms_roughness": roughness, "roundness": roundness}
    out = {}
    for key, name in chosen.items():
        name = DEFAULT_METHODS[key] if name is None else name
        if name not in METHODS[key]:
            option = "roughness" if key == "rms_roughness" else key
            raise InputError(f"unknown {option} method {name!r}; use one of "
                             f"{', '.join(METHODS[key])}")
        out[key] = name
    return out


def compute_validated(mesh, angularity_sampling: str = "vertices",
                      roughness_scale: float = ROUGHNESS_SCALE, seed: int = 0,
                      roughness: str = DEFAULT_METHODS["rms_roughness"],
                      roundness: str = DEFAULT_METHODS["roundness"]) -> dict[str, float]:
    """:func:`compute` on a mesh already validated and in mm (no checks)."""
    from scipy.spatial import ConvexHull

    verts = np.asarray(mesh.vertices, dtype=float)
    faces = np.asarray(mesh.faces)
    moments = geometry.second_moments(mesh)
    volume = moments["volume"]
    area = float(mesh.area)
    d_eq = (6.0 * volume / np.pi) ** (1.0 / 3.0)

    hull = ConvexHull(verts)
    hull_volume, hull_area = float(hull.volume), float(hull.area)
    box = geometry.minimum_volume_box(verts[hull.vertices])
    long_, inter, short = box.extents
    _, circum_radius = geometry.minimum_bounding_sphere(verts[hull.vertices])
    _, inscribed_radius = geometry.maximum_inscribed_sphere(mesh, seed=seed, frame=box.axes)

    texture = None
    if roughness == "texture" or roundness == "crease":
        texture = surface.roughness(mesh, roughness_scale * d_eq)
    if roughness == "texture":
        heights = texture
    else:
        # the quadrature needs faces small against the specimen (a coarse
        # prism's caps are single fans); splitting them leaves the surface as is
        heights = form.form_roughness(*_refine(verts, faces, d_eq / form.FORM_EDGE_DIVISOR),
                                      moments, reference=roughness)
    if roundness == "crease":
        roundness_value = surface.wadell_roundness(texture["reference_vertices"], faces,
                                                   inscribed_radius)
    else:
        scale = outline.CHART_SCALE if roundness == "outline_chart" else outline.ROUNDNESS_SCALE
        roundness_value = outline.projection_roundness(mesh, moments["centroid"], box.axes,
                                                       scale=scale)
    # The solid-angle quadrature needs faces small against the specimen: coarse
    # meshes (a 32-gon disk has 10 mm triangles) are split, without moving the
    # surface, to edges of at most d_eq / 40.
    if angularity_sampling == "uniform":
        ai_verts, ai_faces = _refine(verts, faces, d_eq / REFINE_EDGE_DIVISOR)
    else:
        ai_verts, ai_faces = verts, faces

    i1, i2, i3 = moments["principal_moments"]
    out = {
        "sa_v": area / volume,
        "zingg_c_a": short / long_,
        "moment_ratio": i3 / i1,
        "rms_roughness": heights["sq"],
        "roundness": roundness_value,
        "concavity_depth": concavity_depth(verts, faces, hull),
        "angularity_index": angularity_index(ai_verts, ai_faces, moments, angularity_sampling),
        "wadell_sphericity": np.pi ** (1 / 3) * (6 * volume) ** (2 / 3) / area,
        "circumscribed_sphericity": d_eq / (2 * circum_radius),
        "inscribed_sphericity": np.sqrt(inscribed_radius / circum_radius),
        "krumbein_sphericity": (inter * short / long_**2) ** (1 / 3),
        "sneed_folk_sphericity": (short**2 / (long_ * inter)) ** (1 / 3),
        "corey_shape_factor": short / np.sqrt(long_ * inter),
        "zingg_i_l": inter / long_,
        "zingg_s_i": short / inter,
        "convexity": volume / hull_volume,
        "area_convexity": hull_area / area,
        "moment_ratio_i2_i1": i2 / i1,
        "orientation_anisotropy": orientation_anisotropy(mesh),
        "fractal_dimension": correlation_dimension(verts, faces, d_eq, seed),
        "mean_roughness_sa": heights["sa"],
    }
    return {d.key: float(out[d.key]) for d in DESCRIPTORS}


def _refine(vertices: np.ndarray, faces: np.ndarray, max_edge: float
            ) -> tuple[np.ndarray, np.ndarray]:
    """Split faces (midpoints, surface unchanged) until no edge exceeds ``max_edge``."""
    from trimesh.remesh import subdivide_to_size

    edges = vertices[faces[:, [1, 2, 0]]] - vertices[faces]
    if np.sqrt((edges**2).sum(axis=2)).max() <= max_edge:
        return vertices, faces
    new_vertices, new_faces = subdivide_to_size(vertices, faces, max_edge=max_edge, max_iter=20)
    return np.asarray(new_vertices, dtype=float), np.asarray(new_faces)


def concavity_depth(vertices: np.ndarray, faces: np.ndarray, hull) -> float:
    """Largest distance from the surface to the convex-hull boundary (mm).

    For a point ``x`` inside the hull the distance to its boundary is
    ``d(x) = min_k -(n_k . x + d_k)`` over the hull facet planes
    (``hull.equations``).  Evaluated at every vertex and face centroid.  To
    stay fast on fine hulls, the minimum over each point's 16 nearest facets
    (by centroid) is computed first: an upper bound of ``d``.  Points are then
    taken in descending bound and evaluated against every facet until the
    next bound cannot beat the best exact depth, so the answer is exact.
    """
    from scipy.spatial import cKDTree

    points = np.concatenate([vertices, vertices[faces].mean(axis=1)])
    on_hull = np.zeros(len(points), dtype=bool)
    on_hull[hull.vertices] = True
    points = points[~on_hull]
    if len(points) == 0:
        return 0.0
    normals, offsets = hull.equations[:, :3], hull.equations[:, 3]
    n_near = min(16, len(normals))
    facet_centres = hull.points[hull.simplices].mean(axis=1)
    _, near = cKDTree(facet_centres).query(points, k=n_near)
    near = near.reshape(len(points), n_near)
    bound = -(np.einsum("pkj,pj->pk", normals[near], points) + offsets[near])
    bound = bound.min(axis=1)
    order = np.argsort(-bound, kind="stable")
    block = max(1, int(2e6 // len(normals)))
    depth = 0.0
    for start in range(0, len(order), block):
        chunk = order[start:start + block]
        if bound[chunk[0]] <= depth:
            break
        dist = -(points[chunk] @ normals.T + offsets)
        depth = max(depth, float(dist.min(axis=1).max()))
    return max(depth, 0.0)


def angularity_index(vertices: np.ndarray, faces: np.ndarray, moments: dict,
                     sampling: str = "vertices") -> float:
    """Masad radius-method angularity: mean |R(u) - R_E(u)| / R_E(u).

    ``R(u)`` is the distance from the centroid to the surface in direction
    ``u``, ``R_E(u) = (sum_k (u.e_k)^2 / a_k^2)^(-1/2)`` that of the
    equivalent ellipsoid.  ``"vertices"``: every vertex, equal weight.
    ``"uniform"``: uniform in solid angle, each face's centroid weighted by
    the solid angle the face subtends (Van Oosterom & Strackee 1983); on a
    surface that is not star-shaped the signed solid angles count every
    crossing of a ray, back faces negatively.
    """
    semi, axes = form.equivalent_ellipsoid(moments)
    rel = vertices - moments["centroid"]

    def relative_deviation(points):
        radius = np.linalg.norm(points, axis=1)
        u = points / radius[:, None]
        r_e = 1.0 / np.sqrt(((u @ axes.T) ** 2 / semi**2).sum(axis=1))
        return np.abs(radius - r_e) / r_e

    if sampling == "vertices":
        return float(relative_deviation(rel).mean())
    a, b, c = rel[faces[:, 0]], rel[faces[:, 1]], rel[faces[:, 2]]
    la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
    numerator = np.einsum("ij,ij->i", a, np.cross(b, c))
    denominator = la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + \
        np.einsum("ij,ij->i", a, c) * lb + np.einsum("ij,ij->i", b, c) * la
    solid_angle = 2.0 * np.arctan2(numerator, denominator)
    dev = relative_deviation((a + b + c) / 3.0)
    return float(np.sum(solid_angle * dev) / np.sum(solid_angle))


def orientation_anisotropy(mesh) -> float:
    """``1 - t_min / t_max`` of the area-weighted normal tensor ``sum A n n^T / A``:
    0 for a sphere or a cube, 0.5 for a disk with H = D/2."""
    normals = np.asarray(mesh.face_normals)
    weights = np.asarray(mesh.area_faces)
    tensor = np.einsum("i,ij,ik->jk", weights, normals, normals) / weights.sum()
    t = np.linalg.eigvalsh(tensor)
    return float(1.0 - t[0] / t[-1])


def correlation_dimension(vertices: np.ndarray, faces: np.ndarray, d_eq: float,
                          seed: int = 0) -> float:
    """Grassberger-Procaccia correlation dimension of the surface.

    ``C(r)`` = fraction of pairs of area-uniform samples closer than ``r``;
    the dimension is the least-squares slope of ``log C`` against ``log r``
    over eight radii from 0.08 to 0.32 ``d_eq``.  For a sphere of radius R,
    ``C(r) = r^2 / (4 R^2)`` exactly, so the dimension is 2.
    """
    from scipy.spatial import cKDTree

    points, _ = geometry.sample_surface(vertices, faces, FRACTAL_SAMPLES, seed + 1)
    radii = d_eq * np.geomspace(FRACTAL_RADII[0], FRACTAL_RADII[1], 8)
    tree = cKDTree(points)
    pairs = tree.count_neighbors(tree, radii).astype(float) - len(points)  # drop self pairs
    slope = np.polyfit(np.log(radii), np.log(pairs), 1)[0]
    return float(slope)
