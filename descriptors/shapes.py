"""Meshes of shapes with known descriptors, for tests, benchmarks and examples.

Every factory returns a closed, consistently wound ``trimesh.Trimesh`` in mm.
The analytic values quoted are exact for the continuous shape; a mesh
approaches them as it is refined.
"""

from __future__ import annotations

import numpy as np


def sphere(radius: float = 10.0, subdivisions: int = 4):
    """Icosphere.  SA/V = 3/R, every ratio 1, Sq 0, concavity 0, AI 0."""
    import trimesh

    return trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)


def box(extents=(30.0, 20.0, 10.0), divisions: int = 3):
    """Box a x b x c split into 4**divisions triangles per face pair (flat, exact).

    SA/V = 2(ab + bc + ca)/(abc); Zingg c/a = c/a; I3/I1 = (a^2 + b^2)/(b^2 + c^2)
    for a >= b >= c; Sq 0; concavity 0.
    """
    import trimesh

    mesh = trimesh.creation.box(extents=extents)
    for _ in range(divisions):
        mesh = mesh.subdivide()
    return mesh


def cube(edge: float = 20.0, divisions: int = 3):
    """Cube: SA/V = 6/a, every ratio 1, Sq 0, concavity 0."""
    return box((edge, edge, edge), divisions)


def ellipsoid(semi_axes=(10.0, 7.0, 5.0), subdivisions: int = 5):
    """Ellipsoid from a scaled icosphere (vertices exactly on the surface)."""
    import trimesh

    unit = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    return trimesh.Trimesh(unit.vertices * np.asarray(semi_axes, dtype=float), unit.faces,
                           process=False)


def disk(diameter: float = 20.0, height: float = 10.0, sections: int = 32):
    """Brazilian disk, a regular ``sections``-gon prism with triangle-fan caps.

    For D = 20, H = 10 (continuous cylinder): SA/V = 2/H + 4/D = 0.400 mm^-1,
    I3/I1 = (R^2/2) / ((3R^2 + H^2)/12) = 1.5, OBB c/a = H/D = 0.5, Sq 0,
    concavity 0, surface-orientation anisotropy 0.5.
    """
    import trimesh

    return trimesh.creation.cylinder(radius=diameter / 2.0, height=height, sections=sections)


def bumpy_sphere(radius: float = 10.0, amplitude: float = 0.3, degree: int = 24,
                 subdivisions: int = 5):
    """Sphere with a zonal bump field ``h = amplitude * cos(degree * theta)``.

    Returns ``(mesh, h)``; ``h`` per vertex (mm), so a test can compute the
    field's area-weighted RMS independently of the descriptor code.
    """
    import trimesh

    unit = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    theta = np.arccos(np.clip(unit.vertices[:, 2], -1.0, 1.0))
    heights = amplitude * np.cos(degree * theta)
    mesh = trimesh.Trimesh(unit.vertices * (radius + heights)[:, None], unit.faces,
                           process=False)
    return mesh, heights


def l_prism(arm: float = 20.0, width: float = 10.0, depth: float = 20.0):
    """L-shaped prism: a ``arm x arm`` square minus its ``(arm-width)^2`` corner,
    extruded by ``depth``.

    Its convex hull cuts the re-entrant corner off along the segment joining
    ``(arm, width)`` and ``(width, arm)``; the deepest surface point is the
    inner corner ``(width, width)``, at distance ``(arm - width) / sqrt(2)``
    from that hull facet: the analytic depth of concavity, as long as the caps
    are farther away (``depth / 2 >= (arm - width) / sqrt(2)``).
    """
    import trimesh

    outline = np.array([(0, 0), (arm, 0), (arm, width), (width, width), (width, arm), (0, arm)],
                       dtype=float)
    cap = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]])  # fan from (0, 0), convex parts
    n = len(outline)
    vertices = np.concatenate([np.column_stack([outline, np.zeros(n)]),
                               np.column_stack([outline, np.full(n, depth)])])
    sides = []
    for k in range(n):
        a, b = k, (k + 1) % n
        sides += [[a, b, b + n], [a, b + n, a + n]]
    faces = np.concatenate([cap[:, ::-1], cap + n, np.array(sides)])
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    mesh = mesh.subdivide().subdivide().subdivide()
    return mesh


def rock_like(radius: float = 10.0, subdivisions: int = 3, seed: int = 7):
    """An irregular star-shaped blob (random low-degree radial field), for
    invariance tests: no symmetry, so every axis and box is unique."""
    import trimesh

    rng = np.random.default_rng(seed)
    unit = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    v = unit.vertices
    field = np.zeros(len(v))
    for _ in range(6):
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        field += rng.uniform(0.05, 0.15) * np.cos(rng.uniform(1, 3) * (v @ direction)
                                                   + rng.uniform(0, 2 * np.pi))
    stretch = np.array([1.0, 0.8, 0.6])
    return trimesh.Trimesh(v * stretch * (radius * (1.0 + field))[:, None], unit.faces,
                           process=False)


def rounded_cube(edge: float = 20.0, radius: float = 4.0, divisions: int = 5):
    """Cube of side ``edge`` with every edge and corner rounded to ``radius``
    (the Minkowski sum of a cube of side ``edge - 2 radius`` and a ball).

    Built from a subdivided cube: each vertex ``v`` moves to
    ``q + radius (v - q) / |v - q|``, ``q`` its nearest point of the inner
    cube, so every vertex lies exactly on the rounded surface.  Flat faces
    keep principal curvatures 0, the edges are quarter cylinders and the
    corners sphere octants, both of curvature ``1 / radius``; the largest
    inscribed sphere has radius ``edge / 2``.
    """
    import trimesh

    if not 0.0 < radius <= edge / 2.0:
        raise ValueError("the rounding radius must lie in (0, edge / 2]")
    mesh = box((edge, edge, edge), divisions)
    v = np.asarray(mesh.vertices, dtype=float)
    inner = edge / 2.0 - radius
    q = np.clip(v, -inner, inner)
    offset = v - q
    length = np.linalg.norm(offset, axis=1, keepdims=True)
    return trimesh.Trimesh(q + radius * offset / length, np.asarray(mesh.faces), process=False)
