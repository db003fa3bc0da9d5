"""Files the fault cases start from: small libraries, finished campaigns, cubes, meshes.

Everything is made with the package itself.  Finished campaigns and the paper job are
made once per process (:func:`template`) and copied into each case's folder.
"""

from __future__ import annotations

import contextlib
import json
import shutil
import tempfile
from pathlib import Path

import numpy as np

#: The toy campaign's command line (relative paths: every case folder has the same layout).
TOY_RUN = ["run", "--specimen-dir", "specs", "--out", "camp", "--backends", "toy",
           "--replicates", "1",
           "--scheduler", "serial", "--particles-across", "4"]
PAPER = ["paper", "--data", "data", "--backend", "toy", "--replicates", "1",
         "--particles-across", "4",
         "--scheduler", "serial", "--skip-report"]
MATERIAL_TOML = """
[{name}]
density_kg_m3 = 2650.0
bond_youngs_modulus_Pa = {e}
bond_poisson_ratio = 0.25
bond_cohesion_Pa = 40.0e6
bond_tan_friction_angle = 0.6
contact_youngs_modulus_Pa = 20.0e9
contact_poisson_ratio = 0.25
contact_friction = 0.6
"""


@contextlib.contextmanager
def toy_registered():
    """The toy backends in the registry for the duration of a set-up, then removed."""
    from shapematters import backends

    added = [k for k in ("toy", "slowtoy") if k not in backends.REGISTRY]
    backends.REGISTRY.setdefault("toy", "toy_backend:ToyBackend")
    backends.REGISTRY.setdefault("slowtoy", "faults.slow_toy:SlowToyBackend")
    try:
        yield
    finally:
        for key in added:
            backends.REGISTRY.pop(key, None)


def box(path: Path, dims=(10.0, 10.0, 10.0)) -> Path:
    import trimesh

    path.parent.mkdir(parents=True, exist_ok=True)
    trimesh.creation.box(dims).export(path)
    return path


def toy_library(root: Path, n: int = 3, packed: bool = True) -> Path:
    """``specs/rock_00k.stl`` boxes and, with ``packed``, their packings in ``camp/packings``
    (random, as an earlier run would have left them; the campaign keeps packings it finds)."""
    from shapematters.backends import Specimen

    rng = np.random.default_rng(1)
    for k in range(n):
        name = f"rock_{k + 1:03d}"
        box(root / "specs" / f"{name}.stl", (10.0, 10.0, 10.0 + k))
        if packed:
            count = 20 + 5 * k
            specimen = Specimen.from_packing(rng.uniform(0, 10, (count, 3)),
                                             np.full(count, 1.5), name=name, h0_mm=10.0 + k)
            specimen.save(root / "camp" / "packings" / f"{name}.npz")
    return root / "specs"


def run_cli(argv: list[str], cwd: Path) -> None:
    """Run a command in-process for a set-up; it must succeed."""
    import io
    import os

    from shapematters.cli import main

    old = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            status = main(argv)
    finally:
        os.chdir(old)
    assert status == 0, f"set-up command failed: {argv}"


def boxes_paper(root: Path) -> None:
    from faults.harness import _boxes_library
    from shapematters.descriptors import library

    original = library.build_library
    library.build_library = _boxes_library
    try:
        run_cli(PAPER, root)
    finally:
        library.build_library = original


_TEMPLATES: dict[str, Path] = {}
_BUILDERS = {
    "toy_done": lambda root: (toy_library(root), run_cli(TOY_RUN, root)),
    "paper_done": boxes_paper,
}


def template(name: str, root: Path) -> None:
    """Copy the finished set-up ``name`` (made once per process) into ``root``."""
    if name not in _TEMPLATES:
        made = Path(tempfile.mkdtemp(prefix=f"shapematters-faults-{name}-"))
        with toy_registered():
            _BUILDERS[name](made)
        _TEMPLATES[name] = made
    shutil.copytree(_TEMPLATES[name], root, dirs_exist_ok=True)


def descriptor_csv(path: Path, stls: list[Path]) -> Path:
    from shapematters.descriptors.table import write_descriptor_table

    write_descriptor_table(stls, path)
    return path


# ------------------------------------------------------------------------------ predict
def predict_cube(path: Path, noise_output: str | None = None,
                 constant_output: str | None = None) -> Path:
    """A cube of the synthetic library (19 specimens, known structure) for ``predict``.

    ``noise_output``: that ``{output}_{mode}`` column replaced by noise around a positive
    mean (its stepwise model keeps the intercept only); ``constant_output``: made constant
    (no model can be fitted).
    """
    import xarray as xr

    import shapematters.analysis as A
    from shapematters import schema
    from shapematters.cube import write_cube
    from shapematters.descriptors import RETAINED

    table = A.synthetic_table(seed=0).table
    rng = np.random.default_rng(3)
    if noise_output:  # orthogonal to the intercept and every candidate: nothing explains it
        X = np.column_stack([np.ones(len(table)), table[list(RETAINED)].to_numpy(float)])
        noise = rng.normal(0.0, 1.0, len(table))
        residual = noise - X @ np.linalg.lstsq(X, noise, rcond=None)[0]
        table[noise_output] = 5.0 + 0.5 * residual / residual.std()
    if constant_output:
        table[constant_output] = 2.0
    specimens = list(table.index)
    data = {}
    for key in RETAINED:
        data[f"descriptor_{key}"] = (("specimen",), table[key].to_numpy(float), {"units": "1"})
    for output, attr in schema.OUTPUT_ATTRIBUTES.items():
        values = np.stack([table[f"{attr}_{mode}"].to_numpy(float) for mode in schema.MODES],
                          axis=1)[:, :, None, None]
        data[output] = (schema.RUN_DIMS, values, {"units": schema.by_name()[output].units})
    ds = xr.Dataset(data, coords={"specimen": specimens, "mode": list(schema.MODES),
                                  "backend": ["numba"], "replicate": [0]})
    return write_cube(path, ds)


def predicted_rows(root: Path, out: str = "out"):
    """The ``predictions.csv`` that ``predict --out`` wrote into ``root/out``."""
    import pandas as pd

    return pd.read_csv(root / out / "predictions.csv")


def write_json(path: Path, data) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))
    return path
