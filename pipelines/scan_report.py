"""A scan to strength, end to end: descriptors, Table 2's predictions, library checks, indices.

:func:`scan_report` reads the user's meshes (the ``descriptors`` command's reader and
validation, so a bad scan gets the same one-line error and nothing is computed or
written), computes their descriptors, predicts every output with
:mod:`shapematters.pipelines.predict` from the models of a cube, and adds the field
indices of :mod:`shapematters.descriptors.pointload` for each scan in its resting pose,
with the predicted static F_f (and its interval's ends) as the failure load P.
With ``simulate``, the scan itself is packed and run in both modes on the cube's engine,
material and scenes, and the simulated outputs and indices sit beside the predictions.

The report names the cube it learned from (path, material, engine, resolution, package
version) and says when the cube is the package's example or its material a placeholder.
:mod:`shapematters.pipelines.scan_output` writes it (CSV, JSON with units, a figure).
"""

from __future__ import annotations

import dataclasses
import json
from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd

from shapematters.data import PLACEHOLDER_MATERIAL
from shapematters.errors import InputError

#: The cube of the paper job, where ``shapematters paper`` leaves it.
PAPER_CUBE = Path("data/campaigns/paper/cube.nc")
#: The example cube shipped in the package (``shapematters.data``).
EXAMPLE_CUBE = "example_cube.nc"
#: Materials whose values are not calibrated to any rock (data/materials.toml).
PLACEHOLDER_MATERIALS = (PLACEHOLDER_MATERIAL,)


def example_cube_path() -> Path:
    """The example cube inside the installed package."""
    return Path(str(resources.files("shapematters.data") / EXAMPLE_CUBE))


def default_cube() -> Path:
    """The paper job's cube under the working directory if there is one, else the example."""
    return PAPER_CUBE if PAPER_CUBE.exists() else example_cube_path()


@dataclasses.dataclass(frozen=True)
class CubeInfo:
    """Where the models come from: the cube and what it was built with."""

    path: str
    material: str
    backend: str
    particles_across: float
    package_version: str
    specimens: int
    example: bool
    campaign: dict

    @classmethod
    def read(cls, cube, path, backend: str) -> CubeInfo:
        campaign = json.loads(cube.attrs.get("campaign_json", "{}"))
        return cls(path=str(path), material=str(cube.attrs.get("material", "unknown")),
                   backend=backend,
                   particles_across=float(campaign.get("particles_across", np.nan)),
                   package_version=str(cube.attrs.get("shapematters_version", "unknown")),
                   specimens=int(cube.sizes["specimen"]),
                   example=bool(int(cube.attrs.get("example", 0))), campaign=campaign)

    @property
    def placeholder(self) -> bool:
        return self.material in PLACEHOLDER_MATERIALS

    def notes(self) -> list[str]:
        """What a reader must know before trusting the numbers, one sentence each."""
        notes = [f"models of the cube {self.path}: {self.specimens} specimens, material "
                 f"{self.material}, engine {self.backend}, {self.particles_across:g} "
                 f"particles across h0, shapematters {self.package_version}"]
        if self.example:
            notes.append("this is the package's small EXAMPLE cube (one packing per "
                         "specimen); build your own with `shapematters paper` (or "
                         "`shapematters run` on your material) and pass --cube "
                         "data/campaigns/paper/cube.nc")
        if self.placeholder:
            notes.append(f"the material {self.material} is a PLACEHOLDER, not calibrated to "
                         "any rock: the values are the model's for that material, not your "
                         "rock's strength")
        return notes

    def material_object(self):
        """The material of the cube's runs, from the values the campaign recorded."""
        from shapematters.backends.material import Material

        values = self.campaign.get("material_values")
        if not values:
            raise InputError(f"the cube {self.path} records no material values; rebuild it "
                             "with `shapematters run`")
        return Material(name=self.material, **values)


@dataclasses.dataclass(frozen=True)
class ScanReport:
    """Everything ``shapematters predict`` tells about a set of scans (tables in mm, kN, MPa,
    GPa; the units in each table's ``unit`` column or its column names)."""

    descriptors: pd.DataFrame
    units: dict
    geometry: pd.DataFrame
    predictions: pd.DataFrame
    ranges: pd.DataFrame
    distances: pd.DataFrame
    indices: pd.DataFrame
    library: pd.DataFrame
    cube: CubeInfo
    simulated: pd.DataFrame | None = None

    @property
    def notes(self) -> list[str]:
        return self.cube.notes()


def read_scans(files, units: str = "mm", repair: bool = False):
    """(descriptor table, units, resting meshes) of the scans, or the descriptors command's
    one-line error for the first bad one."""
    from shapematters.descriptors import load_mesh
    from shapematters.descriptors.library import rest
    from shapematters.descriptors.table import descriptor_table

    table, sidecar = descriptor_table(files, units=units, repair=repair)
    meshes = {}
    for path in map(Path, files):
        meshes[path.stem] = rest(load_mesh(path, units=units, repair=repair))[0]
    return table, sidecar["units"], meshes


def loading_table(meshes: dict) -> pd.DataFrame:
    """The point-load geometry (D, A, D_e, D/W) of each resting mesh, indexed by scan."""
    from shapematters.descriptors.pointload import loading_geometry

    rows = {name: loading_geometry(mesh).as_dict() for name, mesh in meshes.items()}
    table = pd.DataFrame.from_dict(rows, orient="index")
    table.index.name = "scan"
    return table


def index_table(loads: pd.DataFrame, geometry: pd.DataFrame) -> pd.DataFrame:
    """Point-load indices of each (scan, basis) failure load P in ``loads.load_kN``."""
    from shapematters.descriptors.pointload import index_values

    joined = loads.join(geometry, on="scan")
    values = index_values(joined["load_kN"], joined["loading_distance_mm"],
                          joined["equivalent_diameter_mm"])
    out = loads[["scan", "basis"]].reset_index(drop=True)
    for key, column in values.items():
        out[key] = np.asarray(column)
    return out


def predicted_loads(predictions: pd.DataFrame) -> pd.DataFrame:
    """The static F_f prediction and its interval's ends as failure loads, per scan (an
    interval reaching below zero force gives a load, and indices, of 0 at its lower end)."""
    rows = predictions[(predictions.output == "peak_force") & (predictions["mode"] == "static")]
    frames = [pd.DataFrame({"scan": rows.scan, "basis": f"{basis} static F_f",
                            "load_kN": rows[basis].clip(lower=0.0)})
              for basis in ("predicted", "lower", "upper")]
    return pd.concat(frames, ignore_index=True).dropna(subset=["load_kN"])


def scan_report(files, cube_path=None, backend: str | None = None, units: str = "mm",
                repair: bool = False, alpha: float = 0.05, simulate: bool = False,
                particles_across: float | None = None) -> ScanReport:
    """The :class:`ScanReport` of the mesh ``files`` against the cube (module docstring)."""
    from shapematters import cube as cube_io
    from shapematters.pipelines.predict import (
        LibraryModels,
        descriptor_ranges,
        mahalanobis,
        predictions,
    )

    path = Path(cube_path) if cube_path is not None else default_cube()
    if not path.exists():
        raise InputError(f"cube {path} not found; run `shapematters paper` or "
                         "`shapematters run` first, or leave out --cube for the example")
    cube = cube_io.read_cube(path)
    backend = backend or str(cube["backend"].values[0])
    table = cube_io.analysis_table(cube, backend=backend)
    info = CubeInfo.read(cube, path, backend)
    scans, descriptor_units, meshes = read_scans(files, units=units, repair=repair)
    scans.index.name = "scan"
    library = LibraryModels.fit(table)
    predicted = predictions(scans, library, alpha=alpha)
    geometry = loading_table(meshes)
    loads = predicted_loads(predicted)
    simulated = None
    if simulate:
        from shapematters.pipelines.scan_simulation import simulate_scans

        simulated = simulate_scans(meshes, info, particles_across=particles_across)
        loads = pd.concat([loads, simulated_loads(simulated)], ignore_index=True)
    return ScanReport(descriptors=scans, units=descriptor_units, geometry=geometry,
                      predictions=predicted, ranges=descriptor_ranges(scans, library),
                      distances=mahalanobis(scans, library),
                      indices=index_table(loads, geometry), library=table, cube=info,
                      simulated=simulated)


def simulated_loads(simulated: pd.DataFrame) -> pd.DataFrame:
    """The simulated static F_f of each scan as a failure load."""
    rows = simulated[(simulated.output == "peak_force") & (simulated["mode"] == "static")]
    return pd.DataFrame({"scan": rows.scan, "basis": "simulated static F_f",
                         "load_kN": rows.simulated}).reset_index(drop=True)


#: What the example cube says of itself (its ``example_note`` attribute).
EXAMPLE_NOTE = ("The package's EXAMPLE cube: the paper job's quick look (`shapematters paper "
                "--quick`: one packing per specimen, so each specimen's values carry the "
                "whole packing-seed spread), histories dropped to keep it small.  It lets "
                "`shapematters predict` answer right after installation; for real use "
                "build your own cube with `shapematters paper` (or `shapematters run` with "
                "your calibrated --material) and pass it with --cube.")


def example_cube(cube):
    """The example cube made from a campaign cube: the same outputs, descriptors and index
    values, without the histories (``sample``) and with one run's provenance (engine and
    package versions, the same for every run of a campaign) instead of every run's."""
    from shapematters import __version__

    runs = [p for p in cube["provenance"].values.ravel() if p] if "provenance" in cube else []
    small = cube.drop_vars([name for name in cube.data_vars if "sample" in cube[name].dims]
                           + (["provenance"] if "provenance" in cube else []))
    small = small.drop_dims("sample", errors="ignore")
    small.attrs.update({"example": 1, "example_note": EXAMPLE_NOTE,
                        "example_run_provenance_json": str(runs[0]) if runs else "",
                        "shapematters_version": cube.attrs.get("shapematters_version",
                                                               __version__)})
    return small


def write_example_cube(source, target=None) -> Path:
    """Write :func:`example_cube` of the cube at ``source`` (default target: the package's
    ``data/example_cube.nc`` beside ``shapematters/data/__init__.py``)."""
    from shapematters import cube as cube_io

    target = Path(target) if target is not None else example_cube_path()
    return cube_io.write_cube(target, example_cube(cube_io.read_cube(source)))
