"""Checks that a mesh is an acceptable specimen: closed, consistently wound,
one body, positive volume, no degenerate face, no fold, no self-intersection."""

from __future__ import annotations

import numpy as np

#: Largest accepted turn between the normals of two adjacent faces (degrees);
#: a larger one is a fold or a knife edge no DEM packing could resolve.
MAX_DIHEDRAL_TURN_DEG = 150.0


# --------------------------------------------------------------------------- #


def _segments_cross_triangles(p0, p1, a, b, c, eps: float = 1e-9) -> np.ndarray:
    """Whether segment ``p0 p1`` crosses triangle ``a b c`` strictly inside both (row-wise).

    Moller & Trumbore (1997) ray-triangle test restricted to the open segment
    and the open triangle; touching at a shared vertex does not count.
    """
    direction = p1 - p0
    e1, e2 = b - a, c - a
    pvec = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, pvec)
    ok = np.abs(det) > 1e-14
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    tvec = p0 - a
    u = np.einsum("ij,ij->i", tvec, pvec) * inv
    qvec = np.cross(tvec, e1)
    v = np.einsum("ij,ij->i", direction, qvec) * inv
    t = np.einsum("ij,ij->i", e2, qvec) * inv
    return ok & (u > eps) & (v > eps) & (u + v < 1 - eps) & (t > eps) & (t < 1 - eps)


def count_self_intersections(vertices: np.ndarray, faces: np.ndarray) -> int:
    """Number of pairs of non-adjacent triangles that cross each other.

    Exact for generic (non-coplanar) configurations: candidate pairs are the
    triangles whose axis-aligned bounding boxes overlap (an R-tree bulk query,
    so no crossing pair is missed), and each pair is tested edge-against-
    triangle both ways (two triangles cross iff an edge of one crosses the
    other).  Pairs sharing an edge are adjacent and skipped; pairs sharing one
    vertex are tested, the shared vertex's edges being excluded by the
    open-segment rule.
    """
    import rtree

    tri = vertices[faces]
    lower, upper = tri.min(axis=1), tri.max(axis=1)
    props = rtree.index.Property()
    props.dimension = 3
    index = rtree.index.Index((np.arange(len(tri)), lower, upper), properties=props)
    ids, counts = index.intersection_v(lower, upper)
    ids, counts = ids.astype(np.int64), counts.astype(np.int64)
    first = np.repeat(np.arange(len(tri)), counts)
    keep = first < ids
    pairs = np.column_stack([first[keep], ids[keep]])
    if len(pairs) == 0:
        return 0
    fa, fb = faces[pairs[:, 0]], faces[pairs[:, 1]]
    shared = (fa[:, :, None] == fb[:, None, :]).sum(axis=(1, 2))
    pairs = pairs[shared < 2]
    hit = np.zeros(len(pairs), dtype=bool)
    for one, other in ((0, 1), (1, 0)):
        ta, tb = tri[pairs[:, one]], tri[pairs[:, other]]
        for i, j in ((0, 1), (1, 2), (2, 0)):
            hit |= _segments_cross_triangles(ta[:, i], ta[:, j], tb[:, 0], tb[:, 1], tb[:, 2])
    return int(hit.sum())


def check_rock(mesh) -> str | None:
    """Why ``mesh`` is not an acceptable specimen, or ``None`` if it is.

    Checks, in order: finite coordinates; closed (watertight: every edge
    shared by exactly two faces); consistently wound; a single body; positive
    volume (outward normals); no degenerate (near-zero-area) faces; no fold
    (two adjacent faces turned back onto each other, dihedral turn > 150
    degrees); no two triangles crossing (:func:`count_self_intersections`).
    """
    if len(mesh.faces) == 0:
        return "no faces"
    if not np.all(np.isfinite(mesh.vertices)):
        return "non-finite vertex coordinates"
    if not mesh.is_watertight:
        return "not watertight (open edges or edges shared by more than two faces)"
    if not mesh.is_winding_consistent:
        return "inconsistent winding"
    if mesh.body_count != 1:
        return f"{mesh.body_count} bodies instead of one"
    if not mesh.volume > 0:
        return f"non-positive volume {mesh.volume:.6g} mm^3 (faces wound inward)"
    area = mesh.area_faces
    if area.min() <= 1e-10 * area.mean():
        return "degenerate (zero-area) faces"
    fold = np.degrees(mesh.face_adjacency_angles.max())
    if fold > MAX_DIHEDRAL_TURN_DEG:
        return f"folded surface (adjacent faces turn by {fold:.0f} degrees)"
    crossings = count_self_intersections(mesh.vertices, mesh.faces)
    if crossings:
        return f"self-intersecting surface ({crossings} crossing triangle pairs)"
    return None
