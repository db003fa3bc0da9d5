"""Normalisation and resting pose of a specimen, as the paper prepares its rocks.

:func:`normalise` scales a rock to a 10 mm minimum-bounding-sphere radius
(Miniball, exact); :func:`rest` turns it into its most stable resting
orientation on a horizontal plane (:data:`POSE_CRITERION`).
"""

from __future__ import annotations

import numpy as np

from shapematters.errors import MeshError

#: Minimum-bounding-sphere radius of every irregular rock after normalisation (mm).
TARGET_RADIUS_MM = 10.0

POSE_CRITERION = (
    "highest quasi-static probability (trimesh.poses.compute_stable_poses: the rock "
    "dropped in a uniformly random orientation onto a horizontal plane, convex-hull "
    "toppling graph from the centre of mass, uniform density)"
)


def normalise(mesh, radius_mm: float = TARGET_RADIUS_MM):
    """Move the exact minimum bounding sphere to the origin and scale it to ``radius_mm``.

    Returns ``(mesh, centre, scale)``: the new mesh ``(v - centre) * scale``,
    the miniball centre in the input's coordinates (mm) and the factor.
    """
    from shapematters.descriptors.geometry import minimum_bounding_sphere

    centre, radius = minimum_bounding_sphere(np.asarray(mesh.vertices))
    scale = radius_mm / radius
    out = mesh.copy()
    out.vertices = (np.asarray(mesh.vertices) - centre) * scale
    return out, centre, float(scale)


def stable_poses(mesh, center_mass=None):
    """Quasi-static resting poses on a plane: ``(transforms, probabilities)``, most probable first.

    A vectorised equivalent of ``trimesh.poses.compute_stable_poses(mesh,
    sigma=0)`` (Goldberg et al. 1999, "Part pose statistics: estimators and
    experiments"; the tests compare the two), whose Python loop over hull
    facets costs about a second per rock.  On the convex hull, face ``f`` is
    hit first with probability ``Omega_f / 4 pi``, the solid angle it subtends
    at the centre of mass (Van Oosterom & Strackee 1983); a face whose plane
    does not contain the centre of mass's projection topples across the edge
    whose wedge contains the projection; probabilities flow along these edges
    to the stable faces.  Stable faces with normals equal to 3 decimals are
    merged, as trimesh does.  Each transform rotates the face normal to -z
    (trimesh's convention) and lifts the hull onto z = 0.
    """
    hull = mesh.convex_hull
    com = np.asarray(mesh.center_mass if center_mass is None else center_mass, dtype=float)
    tri = np.asarray(hull.triangles, dtype=float)
    normals = np.asarray(hull.face_normals, dtype=float)
    n_faces = len(tri)

    # Solid angle of each face seen from the centre of mass.
    a, b, c = (tri[:, k] - com for k in range(3))
    la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
    triple = np.abs(np.einsum("ij,ij->i", a, np.cross(b, c)))
    denominator = (la * lb * lc + np.einsum("ij,ij->i", a, b) * lc
                   + np.einsum("ij,ij->i", a, c) * lb + np.einsum("ij,ij->i", b, c) * la)
    probability = 2.0 * np.arctan2(triple, denominator) / (4.0 * np.pi)

    # Projection of the centre of mass on each face plane, in barycentrics.
    offset = np.einsum("ij,ij->i", normals, com - tri[:, 0])
    projected = com - offset[:, None] * normals
    e0, e1, ep = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0], projected - tri[:, 0]
    d00, d01, d11 = (np.einsum("ij,ij->i", x, y) for x, y in ((e0, e0), (e0, e1), (e1, e1)))
    d20, d21 = np.einsum("ij,ij->i", ep, e0), np.einsum("ij,ij->i", ep, e1)
    det = d00 * d11 - d01 * d01
    v = (d11 * d20 - d01 * d21) / det
    w = (d00 * d21 - d01 * d20) / det
    unstable = (v < 0) | (w < 0) | (1.0 - v - w < 0)

    # Each unstable face topples to the first neighbour (in face-adjacency
    # order, as trimesh) whose wedge contains the projection; trimesh falls
    # back to the last neighbour when none does.
    successor = np.arange(n_faces)
    pairs = np.asarray(hull.face_adjacency)
    edge_vertices = np.asarray(hull.vertices)[np.asarray(hull.face_adjacency_edges)]
    both = np.concatenate([pairs, pairs[:, ::-1]])
    edge_vertices = np.concatenate([edge_vertices, edge_vertices])
    order = np.lexsort((np.concatenate([np.arange(len(pairs))] * 2), both[:, 0]))
    both, edge_vertices = both[order], edge_vertices[order]
    src_face, dst_face = both[:, 0], both[:, 1]
    centroid = tri[src_face].mean(axis=1)
    normal = normals[src_face]
    v1, v2 = edge_vertices[:, 0].copy(), edge_vertices[:, 1].copy()
    flip = np.einsum("ij,ij->i", np.cross(v1 - centroid, v2 - centroid), normal) < 0
    v1[flip], v2[flip] = edge_vertices[flip, 1], edge_vertices[flip, 0]
    point = projected[src_face]

    def orient(pa, pb, pc, pd):
        return np.einsum("ij,ij->i", pa - pd, np.cross(pb - pd, pc - pd))

    inside = ((orient(centroid, v1, v1 + normal, point) >= 0)
              & (orient(centroid, v2 + normal, v2, point) >= 0))
    first = np.full(n_faces, -1)
    last = np.full(n_faces, -1)
    # rows are grouped by source face in adjacency order: the first inside
    # row per face, else the last row.
    rows_inside = np.flatnonzero(inside)
    _, first_idx = np.unique(src_face[rows_inside], return_index=True)
    first[src_face[rows_inside][first_idx]] = dst_face[rows_inside][first_idx]
    _, last_idx = np.unique(src_face[::-1], return_index=True)
    last[src_face[::-1][last_idx]] = dst_face[::-1][last_idx]
    target = np.where(first >= 0, first, last)
    successor[unstable] = target[unstable]

    # Follow the toppling edges to their sinks by pointer doubling.
    sink = successor.copy()
    for _ in range(64):
        nxt = sink[sink]
        if np.array_equal(nxt, sink):
            break
        sink = nxt
    stable_probability = np.bincount(sink, weights=probability, minlength=n_faces)

    groups: dict = {}
    for face in np.flatnonzero(stable_probability > 0.0):
        key = tuple(np.around(normals[face], decimals=3))
        if key in groups:
            groups[key][1] += stable_probability[face]
        else:
            groups[key] = [normals[face], stable_probability[face]]
    transforms, probabilities = [], []
    hull_vertices = np.asarray(hull.vertices)
    for normal_f, prob in groups.values():
        z = -normal_f
        x = np.array([-z[1], z[0], 0.0])
        x = np.array([1.0, 0.0, 0.0]) if np.linalg.norm(x) == 0.0 else x / np.linalg.norm(x)
        y = np.cross(z, x)
        y /= np.linalg.norm(y)
        tf = np.eye(4)
        tf[:3, :3] = np.array([x, y, z])
        tf[2, 3] = -(hull_vertices @ tf[:3, :3].T)[:, 2].min()
        transforms.append(tf)
        probabilities.append(prob)
    order = np.argsort(-np.asarray(probabilities), kind="stable")
    return np.asarray(transforms)[order], np.asarray(probabilities)[order]


def rest(mesh):
    """Most stable resting pose on z = 0: ``(mesh, transform, probability)``.

    The pose with the highest quasi-static probability (:data:`POSE_CRITERION`,
    :func:`stable_poses`), rotated so its support facet lies in z = 0, then
    translated so the lowest vertex is exactly at z = 0 and the centre of mass
    lies on the z axis.  ``transform`` (4 x 4) maps the input coordinates to the
    resting ones.
    """
    transforms, probabilities = stable_poses(mesh)
    if len(transforms) == 0:  # pragma: no cover - a closed body always has a pose
        raise MeshError("no stable resting pose found; the mesh is not a closed solid")
    transform = np.asarray(transforms[0], dtype=float).copy()
    rested = mesh.copy()
    rested.apply_transform(transform)
    com = rested.center_mass
    shift = np.array([-com[0], -com[1], -rested.vertices[:, 2].min()])
    rested.apply_translation(shift)
    transform[:3, 3] += shift
    return rested, transform, float(probabilities[0])
