"""Results accumulate in xarray datasets written as CF-style netCDF "cubes".

Two levels, both netCDF:

* a **run file** holds one :class:`~shapematters.backends.result.Result` whole
  (history along ``sample``, bond-break events along ``event``, bond-strain
  snapshots along ``(snapshot, bond)`` and bond midpoints when the specimen is
  given, quality and provenance).  A campaign writes one per (specimen, mode,
  backend), atomically, so an interrupted campaign loses nothing finished;
* the **cube** gathers many runs: outputs on ``(specimen, mode, backend)``,
  histories padded with NaN along ``sample``, and the shape descriptors on
  ``specimen``, so the analysis and the report need this one file.

Same inputs, same results: the cube's ``provenance`` holds what a run computed
with, never how it was executed.  The entries that record one execution
(:data:`EXECUTION_KEYS`: wall and CPU times, threads, work directories) stay in the run
files, the record of each execution.  The one timing the cube keeps is the
``wall_time`` variable (the report's cost table reads it); it is the one
variable outside the identity promised: two campaigns of the same inputs write
cubes that are identical apart from ``wall_time``
(``tests/faults/test_defects.py``).

Names, units and long names come from :mod:`shapematters.schema`; units are
CF/UDUNITS strings in each variable's ``units`` attribute and survive a netCDF
round trip (``xarray.testing.assert_identical``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from shapematters import schema
from shapematters.backends.result import EVENT_COLUMNS, Result, normalise_history
from shapematters.errors import InputError
from shapematters.io import atomic_path

CONVENTIONS = "CF-1.10"

#: Provenance entries that describe one execution of a run (how long it took, on how many
#: threads, where), not what it computed: kept in run files, left out of the cube.
EXECUTION_KEYS = frozenset({
    "wall_time_s", "cpu_time_s", "engine_wall_time_s", "startup_overhead_s", "file_exchange_s",
    "timings", "threads", "command", "workdir", "ports"})


def _attrs(name: str) -> dict:
    var = schema.by_name()[name]
    attrs = {"units": var.units, "long_name": var.long_name}
    if var.description:
        attrs["description"] = var.description
    return attrs


def _json(obj) -> str:
    def default(value):
        if isinstance(value, np.ndarray):
            return value.tolist()
        if isinstance(value, np.generic):
            return value.item()
        if isinstance(value, (tuple, set, frozenset)):
            return list(value)
        return str(value)

    return json.dumps(obj, sort_keys=True, default=default)


# --------------------------------------------------------------------------- run files
def run_dataset(result: Result, specimen=None) -> xr.Dataset:
    """One result as a dataset (see the module docstring)."""
    history = result.history
    data_vars = {}
    for name, column in schema.HISTORY_COLUMN.items():
        data_vars[name] = (("sample",), history[column].to_numpy(dtype=float), _attrs(name))
    events = result.events
    data_vars["event_time"] = (("event",), events["time_s"].to_numpy(dtype=float),
                               {"units": "s", "long_name": "time of bond break"})
    for axis in "xyz":
        data_vars[f"event_{axis}"] = (("event",), events[f"{axis}_mm"].to_numpy(dtype=float),
                                      {"units": "mm", "long_name": f"{axis} of the broken bond"})
    data_vars["event_bond"] = (("event",), events["bond"].to_numpy(dtype=np.int64),
                               {"units": "1", "long_name": "index of the broken bond"})
    data_vars["event_tensile"] = (("event",),
                                  (events["mode"].astype(str) == "tensile").to_numpy(np.int8),
                                  {"units": "1", "long_name": "1 if broken in tension, 0 shear"})
    labels = list(result.snapshots)
    coords = {}
    if labels:
        strains = np.stack([np.asarray(result.snapshots[k], dtype=float) for k in labels])
        data_vars["bond_strain"] = (("snapshot", "bond"), strains,
                                    {"units": "1", "long_name": "bond strain (tension positive)"})
        coords["snapshot"] = ("snapshot", np.array(labels, dtype=object))
    if specimen is not None:
        mid = 0.5 * (specimen.centres_m[specimen.bonds[:, 0]]
                     + specimen.centres_m[specimen.bonds[:, 1]]) * 1e3
        for k, axis in enumerate("xyz"):
            data_vars[f"bond_{axis}"] = (("bond",), mid[:, k],
                                         {"units": "mm", "long_name": f"bond midpoint {axis}"})
    for name, attr in schema.OUTPUT_ATTRIBUTES.items():
        data_vars[name] = ((), float(getattr(result, attr)), _attrs(name))
    data_vars["h0"] = ((), float(result.h0_mm), _attrs("h0"))
    attrs = {"Conventions": CONVENTIONS, "title": "shapematters DEM run",
             "specimen": result.specimen, "mode": result.mode, "backend": result.backend,
             "quality_json": _json(result.quality), "provenance_json": _json(result.provenance)}
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)


def result_from_run_dataset(ds: xr.Dataset) -> Result:
    """Inverse of :func:`run_dataset`."""
    history = normalise_history(pd.DataFrame({schema.HISTORY_COLUMN[n]: ds[n].values
                                              for n in schema.HISTORY_COLUMN}))
    events = pd.DataFrame({"time_s": ds["event_time"].values,
                           "x_mm": ds["event_x"].values, "y_mm": ds["event_y"].values,
                           "z_mm": ds["event_z"].values,
                           "bond": ds["event_bond"].values.astype(np.int64),
                           "mode": np.where(ds["event_tensile"].values == 1, "tensile", "shear")
                           .astype(object)})[list(EVENT_COLUMNS)]
    snapshots = {}
    if "bond_strain" in ds:
        for k, label in enumerate(ds["snapshot"].values):
            snapshots[str(label)] = ds["bond_strain"].values[k]
    outputs = {attr: float(ds[name].values) for name, attr in schema.OUTPUT_ATTRIBUTES.items()}
    return Result(specimen=ds.attrs["specimen"], mode=ds.attrs["mode"],
                  backend=ds.attrs["backend"], h0_mm=float(ds["h0"].values), history=history,
                  events=events, snapshots=snapshots, quality=json.loads(ds.attrs["quality_json"]),
                  provenance=json.loads(ds.attrs["provenance_json"]), **outputs)


def write_netcdf(ds: xr.Dataset, path: str | os.PathLike) -> Path:
    """Write a dataset atomically (never a half-written file), compressed, byte-reproducible."""
    path = Path(path)
    encoding = {name: {"zlib": True, "complevel": 4} for name, var in ds.data_vars.items()
                if var.dtype.kind in "fiu" and var.ndim > 0}
    with atomic_path(path, suffix=".nc") as tmp:
        ds.to_netcdf(tmp, engine="netcdf4", encoding=encoding)
    return path


def read_netcdf(path: str | os.PathLike) -> xr.Dataset:
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            return ds.load()
    except (OSError, ValueError) as err:
        raise InputError(f"cannot read netCDF file {path}: {err}") from None


def write_run(path, result: Result, specimen=None) -> Path:
    return write_netcdf(run_dataset(result, specimen), path)


def read_run(path) -> Result:
    """The Result of a run file; a file that is not a whole run file is one line."""
    ds = read_netcdf(path)
    try:
        return result_from_run_dataset(ds)
    except (KeyError, ValueError, TypeError) as err:
        what = err.args[0] if isinstance(err, KeyError) and err.args else err
        raise InputError(f"{path} is not a whole run file ({what}); run it again") from None


# --------------------------------------------------------------------------- the cube
#: Per-run scalars of the cube, from each result: name -> function of the result.
RUN_SCALARS = {
    "bonds_broken": lambda r: len(r.events),
    "tensile_breaks": lambda r: int((r.events["mode"] == "tensile").sum()),
    "wall_time": lambda r: float(r.provenance.get("wall_time_s", np.nan)),
    "steps": lambda r: float(r.provenance.get("steps", np.nan)),
    "dt": lambda r: float(r.provenance.get("dt_s", np.nan)),
    "force_imbalance": lambda r: float(r.quality.get("force_imbalance", np.nan)),
    "kinetic_ratio": lambda r: float(r.quality.get("kinetic_ratio", np.nan)),
    "energy_balance_max": lambda r: float(r.quality.get("energy_balance_max", np.nan)),
}
RUN_DIMS = schema.RUN_DIMS


def replicate_of(result: Result) -> int:
    """The replicate (packing seed index) a result belongs to (0 when it records none)."""
    return int(result.provenance.get("replicate", 0))


def build_cube(results: Iterable[Result], descriptors: pd.DataFrame | None = None,
               descriptor_units: dict[str, str] | None = None,
               specimen_kinds: dict[str, str] | None = None,
               loading: pd.DataFrame | None = None) -> xr.Dataset:
    """Gather results (and optionally the descriptor table, specimens as rows) into one cube.

    Every per-run variable has the dimensions (specimen, mode, backend, replicate): a
    replicate is one packing seed of the specimen (``provenance["replicate"]``, 0 when
    absent), so a campaign of one seed has a replicate dimension of length 1.
    ``specimen_kinds``: each specimen's kind as its library records it (``"rock"``,
    ``"brazilian_disk"``); the analysis finds the reference disk by it.
    ``loading``: each specimen's point-load geometry (rows as specimens, the columns of
    :meth:`~shapematters.descriptors.pointload.LoadingGeometry.as_dict`); with it the cube
    gets the field's index values of every run (:func:`_index_variables`).
    """
    results = list(results)
    if not results:
        raise InputError("no results to put in a cube; run a campaign first")
    specimens = sorted({r.specimen for r in results}
                       | (set(descriptors.index) if descriptors is not None else set()))
    coords = {"specimen": specimens,
              "mode": [m for m in schema.MODES if any(r.mode == m for r in results)],
              "backend": sorted({r.backend for r in results}),
              "replicate": sorted({replicate_of(r) for r in results}),
              "sample": np.arange(max(len(r.history) for r in results))}
    index = {(r.specimen, r.mode, r.backend, replicate_of(r)): r for r in results}
    if len(index) != len(results):
        raise InputError("two results share the same (specimen, mode, backend, replicate); "
                         "keep one")
    data_vars = _run_variables(index, coords)
    data_vars.update(_specimen_variables(index, coords, specimen_kinds))
    if descriptors is not None:
        units = descriptor_units or {}
        for column in descriptors.columns:
            values = descriptors[column].reindex(specimens).to_numpy(dtype=float)
            data_vars[f"descriptor_{column}"] = (
                ("specimen",), values,
                {"units": units.get(column, "1"), "long_name": f"shape descriptor {column}"})
    if loading is not None:
        data_vars.update(_index_variables(data_vars, loading, specimens))
    from shapematters import __version__

    attrs = {"Conventions": CONVENTIONS, "title": "shapematters results cube",
             "source": "shapematters DEM campaign", "shapematters_version": __version__}
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)


def _index_variables(data_vars: dict, loading: pd.DataFrame, specimens: list) -> dict:
    """A and D_e per specimen; I_s, I_s(50), Hiramatsu-Oka and the UCS range of every run,
    with the run's F_f as the failure load P and the specimen's height as D."""
    from shapematters.descriptors.pointload import index_values

    geometry = loading.reindex(specimens)
    area = geometry["section_area_mm2"].to_numpy(dtype=float)
    diameter = geometry["equivalent_diameter_mm"].to_numpy(dtype=float)
    distance = geometry["loading_distance_mm"].to_numpy(dtype=float)
    force = data_vars["peak_force"][1]
    shape = (-1,) + (1,) * (force.ndim - 1)
    values = index_values(force, distance.reshape(shape), diameter.reshape(shape))
    out = {"section_area": (("specimen",), area, _attrs("section_area")),
           "equivalent_diameter": (("specimen",), diameter, _attrs("equivalent_diameter"))}
    for name, key in schema.INDEX_KEYS.items():
        out[name] = (RUN_DIMS, values[key], _attrs(name))
    return out


def _position(coords: dict, key: tuple) -> tuple[int, ...]:
    return tuple(coords[dim].index(value) for dim, value in zip(RUN_DIMS, key, strict=True))


def _run_variables(index: dict, coords: dict) -> dict:
    """Outputs, run scalars, quality strings, histories and provenance of every run."""
    shape = tuple(len(coords[d]) for d in RUN_DIMS)
    n_sample = len(coords["sample"])
    outputs = {name: np.full(shape, np.nan) for name in schema.OUTPUT_ATTRIBUTES}
    scalars = {name: np.full(shape, np.nan) for name in RUN_SCALARS}
    strings = {name: np.full(shape, "", dtype=object)
               for name in ("quality_gate", "quality_reason", "provenance")}
    histories = {name: np.full((*shape, n_sample), np.nan) for name in schema.HISTORY_COLUMN}
    for key, r in index.items():
        at = _position(coords, key)
        for name, attr in schema.OUTPUT_ATTRIBUTES.items():
            outputs[name][at] = getattr(r, attr)
        for name, read in RUN_SCALARS.items():
            scalars[name][at] = read(r)
        strings["quality_gate"][at] = str(r.quality.get("gate", ""))
        strings["quality_reason"][at] = str(r.quality.get("gate_reason", ""))
        strings["provenance"][at] = _json({k: v for k, v in r.provenance.items()
                                           if k not in EXECUTION_KEYS})
        for name, column in schema.HISTORY_COLUMN.items():
            values = r.history[column].to_numpy(dtype=float)
            histories[name][(*at, slice(0, len(values)))] = values
    data_vars = {name: (RUN_DIMS, values, _attrs(name))
                 for name, values in {**outputs, **scalars}.items()}
    data_vars.update({name: ((*RUN_DIMS, "sample"), values, _attrs(name))
                      for name, values in histories.items()})
    for name in ("quality_gate", "quality_reason"):
        data_vars[name] = (RUN_DIMS, strings[name].astype(str),
                           {"long_name": schema.by_name()[name].long_name})
    data_vars["provenance"] = (RUN_DIMS, strings["provenance"].astype(str),
                               {"long_name": "provenance of the run (JSON)"})
    return data_vars


def _specimen_variables(index: dict, coords: dict, specimen_kinds) -> dict:
    """h0 and the kind per specimen; particle and bond counts per specimen and replicate."""
    specimens, replicates = coords["specimen"], coords["replicate"]
    h0 = np.full(len(specimens), np.nan)
    counts = {name: np.full((len(specimens), len(replicates)), np.nan)
              for name in ("n_particles", "n_bonds")}
    for (s, _, _, rep), r in index.items():
        i, k = specimens.index(s), replicates.index(rep)
        h0[i] = r.h0_mm
        for name in counts:
            if name in r.provenance:
                counts[name][i, k] = r.provenance[name]
    kinds = specimen_kinds or {}
    data_vars = {"h0": (("specimen",), h0, _attrs("h0"))}
    data_vars.update({name: (("specimen", "replicate"), values, _attrs(name))
                      for name, values in counts.items()})
    data_vars["specimen_kind"] = (("specimen",),
                                  np.array([kinds.get(s, "unknown") for s in specimens],
                                           dtype=str),
                                  {"long_name": schema.by_name()["specimen_kind"].long_name})
    return data_vars


def analysis_table(cube: xr.Dataset, backend: str = "numba") -> pd.DataFrame:
    """Flat table for :mod:`shapematters.analysis`: descriptors + ``{output}_{mode}`` columns.

    With several replicates (packing seeds) per specimen, each output is the specimen's
    mean over its replicates; :func:`replicate_table` keeps them apart.
    """
    if backend not in cube["backend"].values:
        raise InputError(f"backend {backend!r} is not in the cube; it holds "
                         f"{', '.join(map(str, cube['backend'].values))}")
    table = pd.DataFrame(index=pd.Index([str(s) for s in cube["specimen"].values],
                                        name="specimen"))
    units = {}
    for name in cube.data_vars:
        if name.startswith("descriptor_"):
            column = name.removeprefix("descriptor_")
            table[column] = cube[name].values
            units[column] = cube[name].attrs.get("units", "")
    for output in schema.OUTPUT_ATTRIBUTES:
        for mode in cube["mode"].values:
            column = schema.table_column(output, str(mode))
            values = cube[output].sel(mode=mode, backend=backend)
            table[column] = _replicate_mean(values)
            units[column] = cube[output].attrs.get("units", "")
    table.attrs["units"] = units  # read by the analysis tables (Table 1's unit column)
    return table


def index_table(cube: xr.Dataset, backend: str = "numba", mode: str = "static"
                ) -> pd.DataFrame:
    """The field's index values of every specimen beside the paper's sigma_f (one mode).

    Columns: h0, D_e, sigma_f = F_f / h0^2, I_s, I_s(50), the Hiramatsu-Oka strength and
    the implied UCS range, each the specimen's mean over its replicates; the units are in
    ``table.attrs["units"]``.  Empty (no rows) for a cube built without the specimens'
    loading geometry.
    """
    names = ["h0", "equivalent_diameter", "strength", *schema.INDEX_KEYS]
    index = pd.Index([str(s) for s in cube["specimen"].values], name="specimen")
    if "point_load_index" not in cube:
        return pd.DataFrame(columns=names, index=index[:0])
    if backend not in cube["backend"].values:
        raise InputError(f"backend {backend!r} is not in the cube; it holds "
                         f"{', '.join(map(str, cube['backend'].values))}")
    if mode not in cube["mode"].values:
        raise InputError(f"mode {mode!r} is not in the cube; it holds "
                         f"{', '.join(map(str, cube['mode'].values))}")
    table = pd.DataFrame(index=index)
    for name in names:
        values = cube[name]
        if "mode" in values.dims:
            table[name] = _replicate_mean(values.sel(mode=mode, backend=backend))
        else:
            table[name] = values.values
    table.attrs["units"] = {name: cube[name].attrs.get("units", "") for name in names}
    return table


def _replicate_mean(values: xr.DataArray) -> np.ndarray:
    """Mean over the replicate dimension, NaN (without a warning) where no replicate ran."""
    data = values.transpose("specimen", "replicate").values
    ran = np.isfinite(data)
    total = np.where(ran, data, 0.0).sum(axis=1)
    count = ran.sum(axis=1)
    return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def replicate_table(cube: xr.Dataset, backend: str = "numba") -> pd.DataFrame:
    """Long table: one row per (specimen, replicate) with every ``{output}_{mode}`` column."""
    rows = []
    for replicate in cube["replicate"].values:
        one = cube.sel(replicate=[replicate])
        table = analysis_table(one, backend)
        table.insert(0, "replicate", int(replicate))
        rows.append(table)
    return pd.concat(rows).reset_index()


def write_cube(path, cube: xr.Dataset) -> Path:
    return write_netcdf(cube, path)


def read_cube(path) -> xr.Dataset:
    """A results cube; a netCDF file that is not one is refused in one line."""
    ds = read_netcdf(path)
    missing = [d for d in ("specimen", "mode", "backend") if d not in ds.coords]
    if missing or not any(name in ds for name in schema.OUTPUT_ATTRIBUTES):
        raise InputError(f"{path} is not a results cube (no {', '.join(missing) or 'outputs'}"
                         "); make one with `shapematters run` or `shapematters paper`")
    return ds
