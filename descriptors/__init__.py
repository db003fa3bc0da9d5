"""Shape descriptors of closed meshes: the 21 of "Shape matters" and its screen.

>>> from shapematters.descriptors import compute, screen
>>> values = compute("data/specimens/rock_001.stl")          # doctest: +SKIP
>>> values["sa_v"], values["zingg_c_a"]                        # doctest: +SKIP

* :func:`compute` (mesh or path -> dict of 21 floats, mm units),
* :func:`load_mesh` (read STL/PLY/OBJ/OFF, convert units, validate, repair),
* :func:`screen` (Pearson inter-correlation screen with a documented rule),
* :data:`DESCRIPTORS` (the catalogue: key, name, unit, formula, reference),
  :data:`RETAINED` (the paper's seven keys), :data:`METHODS` (the alternative
  definitions of roughness and roundness, default first).
"""

from shapematters.descriptors import form, outline, shapes, surface  # helpers
from shapematters.descriptors.catalogue import DESCRIPTORS, METHODS, RETAINED, UNITS, Descriptor
from shapematters.descriptors.meshio import load_mesh, repair_mesh, validate_mesh
from shapematters.descriptors.screen import ScreenResult, screen
from shapematters.descriptors.shape import compute

__all__ = [
    "DESCRIPTORS",
    "METHODS",
    "RETAINED",
    "UNITS",
    "Descriptor",
    "ScreenResult",
    "compute",
    "form",
    "load_mesh",
    "outline",
    "repair_mesh",
    "screen",
    "shapes",
    "surface",
    "validate_mesh",
]
