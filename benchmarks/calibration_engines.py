"""The calibrated material on the paper's engine: UCS, BTS and E on ESyS-Particle against ours.

    python benchmarks/calibration_engines.py CALIBRATION WORK [--backend esys] [--seeds N]
        [--targets data/calibration/siltstone.toml]

CALIBRATION is a finished ``shapematters calibrate`` directory (``calibration.json``,
``packings/``, ``validation.csv`` and the material ``<name>.toml``); WORK a scratch
directory for the comparison's runs (resumable: finished runs are read back).  Both engines
run the calibrated material's lab tests on the *same packings* as the validation runs (the
``packings/*.npz`` files are copied, not re-packed) through
:meth:`shapematters.pipelines.calibration.Calibration.evaluate`, the code the calibration
itself used, and both with frictionless platens (ESyS-Particle's adapter has no platen
friction), so only the engine differs.  Writes ``CALIBRATION/engines.csv``: per packing seed,
UCS, BTS and E of each engine, the other engine's relative difference from ours, and our
validation value with the calibration's platen friction for scale.  Issue 13 asks for
agreement within 5 %.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

import pandas as pd

from shapematters.backends.labtests import LAB_TESTS
from shapematters.backends.material import load_material
from shapematters.io import write_text_atomic
from shapematters.pipelines.calibration import Calibration, CalibrationConfig

OUTPUTS = ("ucs_MPa", "bts_MPa", "youngs_modulus_GPa")


def main(calibration: Path, work: Path, backend: str, seeds: int, targets: str) -> pd.DataFrame:
    record = json.loads((calibration / "calibration.json").read_text())
    config = record["config"]
    name = record["targets"]["name"]
    material = load_material(str(calibration / f"{name}.toml"))
    ours = pd.read_csv(calibration / "validation.csv")
    ours = ours[ours["attempt"] == ours["attempt"].max()].head(seeds)
    seeds_used = [int(s) for s in ours["seed"]]
    found = {}
    for engine in ("numba", backend):
        folder = work / engine
        for seed in seeds_used:
            for test in LAB_TESTS:
                source = calibration / "packings" / f"{test}-s{seed}.npz"
                target = folder / "packings" / source.name
                if not target.exists():
                    target.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(source, target)
        runner = Calibration(folder, CalibrationConfig(
            targets=targets, mean_radius_mm=float.fromhex(config["mean_radius_mm"]),
            backend=engine))
        found[engine] = runner.evaluate([material] * len(seeds_used), seeds_used,
                                        scheduler="serial", desc=f"{engine} lab tests",
                                        options={"platen_friction": 0.0})
    rows = []
    for k, (_, mine) in enumerate(ours.iterrows()):
        row = {"seed": int(mine["seed"])}
        for key in OUTPUTS:
            a, b = float(found["numba"][key].iloc[k]), float(found[backend][key].iloc[k])
            row[f"numba_{key}"] = a
            row[f"{backend}_{key}"] = b
            row[f"difference_{key}"] = b / a - 1.0
            row[f"validation_{key}"] = float(mine[key])
        rows.append(row)
    table = pd.DataFrame(rows)
    write_text_atomic(calibration / "engines.csv", table.to_csv(index=False,
                                                               float_format="%.6g"))
    return table


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("calibration", type=Path)
    parser.add_argument("work", type=Path)
    parser.add_argument("--backend", default="esys")
    parser.add_argument("--seeds", type=int, default=3,
                        help="validation packing seeds to rerun, default %(default)s")
    parser.add_argument("--targets", default="data/calibration/siltstone.toml",
                        help="the calibration's targets file, default %(default)s")
    args = parser.parse_args()
    table = main(args.calibration, args.work, args.backend, args.seeds, args.targets)
    print(table.to_string(index=False))
    worst = table.filter(like="difference_").abs().max().max()
    print(f"largest |difference| {100 * worst:.2f} %")
    sys.exit(0)
