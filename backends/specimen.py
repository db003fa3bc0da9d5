"""A specimen: its mesh in the resting pose, h0, and the particle packing every backend breaks.

The packing (centres, radii, bonds) is part of the specimen so that every
backend breaks the same particles: cross-validation between engines is only
like for like when they share it.

Frames and units
    The mesh is in millimetres, in its resting pose: it sits on z = 0 and the
    loading axis is z; h0 is its height (the initial loading-point separation).
    The packing is in SI (metres), in the same frame.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
from pathlib import Path
from typing import Any

import numpy as np

from shapematters.backends.bonds import DEFAULT_GAP_TOLERANCE, find_bonds
from shapematters.errors import InputError
from shapematters.units import MM


@dataclasses.dataclass(eq=False)
class Specimen:
    """A rock specimen ready for DEM.

    Attributes
    ----------
    name : str
        e.g. ``"rock_004"``.
    mesh : trimesh.Trimesh or None
        Surface in mm, resting pose (on z = 0, loading axis z).  None for a packing
        imported without a surface.
    h0_mm : float
        Initial loading-point separation: the mesh height, or the packing's
        z-extent ``max(z + r) - min(z - r)`` when there is no mesh.
    centres_m : (n, 3) float64 array, m
    radii_m : (n,) float64 array, m
    bonds : (m, 2) int64 array
        Bonded pairs ``i < j``, sorted.
    pose : dict
        How the resting pose was chosen (criterion, probability, transform).
    packing_info : dict
        How the packing was made (algorithm, seed, particles_across, porosity,
        radius ratio, gap tolerance, ...).  Recorded in every result's provenance.
    """

    name: str
    mesh: Any
    h0_mm: float
    centres_m: np.ndarray
    radii_m: np.ndarray
    bonds: np.ndarray
    pose: dict = dataclasses.field(default_factory=dict)
    packing_info: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        self.centres_m = np.ascontiguousarray(self.centres_m, dtype=np.float64)
        self.radii_m = np.ascontiguousarray(self.radii_m, dtype=np.float64)
        self.bonds = np.ascontiguousarray(self.bonds, dtype=np.int64).reshape(-1, 2)
        n = len(self.radii_m)
        if self.centres_m.shape != (n, 3):
            raise InputError(
                f"specimen {self.name!r}: centres must have shape (n, 3) matching {n} radii, "
                f"got {self.centres_m.shape}")
        if n == 0:
            raise InputError(f"specimen {self.name!r} has no particles; pack it first")
        if not (np.isfinite(self.centres_m).all() and np.isfinite(self.radii_m).all()):
            raise InputError(f"specimen {self.name!r}: packing has NaN or infinite values")
        if (self.radii_m <= 0).any():
            raise InputError(f"specimen {self.name!r}: every particle radius must be > 0")
        if len(self.bonds) and (self.bonds.min() < 0 or self.bonds.max() >= n
                                or (self.bonds[:, 0] == self.bonds[:, 1]).any()):
            raise InputError(
                f"specimen {self.name!r}: bond list refers to particles outside 0..{n - 1} "
                "or bonds a particle to itself")
        if not (np.isfinite(self.h0_mm) and self.h0_mm > 0):
            raise InputError(f"specimen {self.name!r}: h0_mm must be > 0, got {self.h0_mm!r}")

    # ------------------------------------------------------------------ builders
    @classmethod
    def from_mesh(cls, mesh_or_path, particles_across: float | None = 12.0,
                  mean_radius_mm: float | None = None, seed: int = 0, name: str | None = None,
                  units: str = "mm", rest: bool = True, **packing_options) -> Specimen:
        """Pack a closed mesh with bonded spheres.

        Parameters
        ----------
        mesh_or_path : trimesh.Trimesh or path
            A closed surface.  With ``rest=True`` (default) it is first put in its
            most stable resting pose on z = 0; with ``rest=False`` it is used as it
            is (already resting, as the specimen library writes it).
        particles_across : float
            Resolution: number of mean particle *diameters* across h0.
        mean_radius_mm : float, optional
            Alternative resolution: the mean particle radius in mm (overrides
            ``particles_across``).
        seed : int
            Seed of the packing; same mesh, resolution and seed give the same packing.
        packing_options
            Passed on to :func:`shapematters.backends.packing.pack_mesh`.
        """
        from shapematters.backends.packing import pack_mesh, resting_mesh

        mesh, pose, default_name = resting_mesh(mesh_or_path, units=units, rest=rest)
        packing = pack_mesh(mesh, particles_across=particles_across,
                            mean_radius_mm=mean_radius_mm, seed=seed, **packing_options)
        h0_mm = float(mesh.bounds[1, 2] - mesh.bounds[0, 2])
        return cls(name=name or default_name, mesh=mesh, h0_mm=h0_mm,
                   centres_m=packing.centres_m, radii_m=packing.radii_m, bonds=packing.bonds,
                   pose=pose, packing_info=packing.info)

    @classmethod
    def from_packing(cls, centres, radii, bonds=None, mesh=None, units: str = "mm",
                     name: str = "packing", h0_mm: float | None = None,
                     gap_tolerance: float = DEFAULT_GAP_TOLERANCE,
                     info: dict | None = None) -> Specimen:
        """A specimen from an existing packing (GenGeo, YADE, a CSV file...).

        ``centres`` and ``radii`` are in ``units``; bonds missing (None) are made
        by the same gap rule as ours (:func:`~shapematters.backends.bonds.find_bonds`).
        The packing is used in its own frame: z is the loading axis.
        """
        from shapematters.units import length_scale_to_mm

        scale_m = length_scale_to_mm(units) * MM
        centres_m = np.asarray(centres, dtype=float) * scale_m
        radii_m = np.asarray(radii, dtype=float) * scale_m
        made_bonds = bonds is None
        if made_bonds:
            bonds = find_bonds(centres_m, radii_m, gap_tolerance)
        if h0_mm is None:
            if mesh is not None:
                h0_mm = float(mesh.bounds[1, 2] - mesh.bounds[0, 2])
            else:
                z = centres_m[:, 2]
                h0_mm = float(((z + radii_m).max() - (z - radii_m).min()) / MM)
        packing_info = {"algorithm": "imported", "source_units": units,
                        "bonds": "gap rule" if made_bonds else "given"}
        if made_bonds:
            packing_info["gap_tolerance"] = gap_tolerance
        packing_info.update(info or {})
        return cls(name=name, mesh=mesh, h0_mm=float(h0_mm), centres_m=centres_m,
                   radii_m=radii_m, bonds=bonds, pose={}, packing_info=packing_info)

    # ------------------------------------------------------------------ derived
    @property
    def n_particles(self) -> int:
        return len(self.radii_m)

    @property
    def n_bonds(self) -> int:
        return len(self.bonds)

    @property
    def mean_radius_m(self) -> float:
        return float(self.radii_m.mean())

    @property
    def particles_across(self) -> float:
        """The packing's resolution, particles across h0: the packer's recorded value, or
        ``h0 / (2 mean radius)`` (the packer's definition) for an imported packing."""
        recorded = self.packing_info.get("particles_across")
        if recorded:
            return float(recorded)
        return self.h0_mm / (2.0e3 * self.mean_radius_m)

    @property
    def packing_extent_z_m(self) -> tuple[float, float]:
        """(lowest particle bottom, highest particle top) in m: where the platens start."""
        z = self.centres_m[:, 2]
        return float((z - self.radii_m).min()), float((z + self.radii_m).max())

    def fingerprint(self) -> str:
        """sha256 of the packing (centres, radii, bonds): identical packings, identical prints."""
        digest = hashlib.sha256()
        for array in (self.centres_m, self.radii_m, self.bonds):
            digest.update(np.ascontiguousarray(array).tobytes())
        return digest.hexdigest()

    def describe(self) -> dict:
        """Provenance record of the specimen (goes into every result)."""
        return {"specimen": self.name, "h0_mm": self.h0_mm, "n_particles": self.n_particles,
                "n_bonds": self.n_bonds, "bonds_per_particle": self.n_bonds / self.n_particles,
                "mean_radius_mm": self.mean_radius_m / MM,
                "packing_sha256": self.fingerprint(), **{f"packing_{k}": v for k, v
                                                        in self.packing_info.items()}}

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | os.PathLike) -> Path:
        """Write the specimen (packing, h0, pose, mesh) to one ``.npz`` file, atomically."""
        import json

        from shapematters.io import atomic_path

        arrays = {"centres_m": self.centres_m, "radii_m": self.radii_m, "bonds": self.bonds}
        if self.mesh is not None:
            arrays["mesh_vertices_mm"] = np.asarray(self.mesh.vertices, dtype=float)
            arrays["mesh_faces"] = np.asarray(self.mesh.faces, dtype=np.int64)
        meta = {"name": self.name, "h0_mm": self.h0_mm, "pose": self.pose,
                "packing_info": self.packing_info}
        arrays["meta_json"] = np.frombuffer(json.dumps(meta, sort_keys=True, default=_jsonable)
                                            .encode(), dtype=np.uint8)
        path = Path(path)
        with atomic_path(path, suffix=".npz") as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, **arrays)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> Specimen:
        import json
        import zipfile
        import zlib

        # np.load reads an .npz lazily: a file cut short (a killed write, a full disk) fails
        # when its arrays are read, so every array is read here, inside the one check.
        try:
            with np.load(path, allow_pickle=False) as npz:
                data = {key: npz[key] for key in npz.files}
            meta = json.loads(bytes(data["meta_json"]).decode())
            fields = (meta["name"], meta["h0_mm"], meta["pose"], meta["packing_info"],
                      data["centres_m"], data["radii_m"], data["bonds"])
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error) as err:
            raise InputError(f"cannot read specimen file {path} ({type(err).__name__}: {err}); "
                             "it is not a whole Specimen.save file") from None
        name, h0_mm, pose, packing_info, centres_m, radii_m, bonds = fields
        mesh = None
        if "mesh_vertices_mm" in data:
            import trimesh

            mesh = trimesh.Trimesh(data["mesh_vertices_mm"], data["mesh_faces"], process=False)
        return cls(name=name, mesh=mesh, h0_mm=h0_mm, centres_m=centres_m, radii_m=radii_m,
                   bonds=bonds, pose=pose, packing_info=packing_info)


def _jsonable(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
