"""The paper, checked, on a finished main job: every claim's verdict as committed tables.

    python benchmarks/paper_checked.py CUBE [OUT]

CUBE is a results cube (``data/campaigns/paper/cube.nc`` of ``shapematters paper``); OUT a
folder (default ``benchmarks/results``).  Writes, for both descriptor sets (our screen's and
the paper's seven), ``paper_checked_<set>.csv`` (every claim: the paper's value, ours, our
95 % interval, verdict, reason) and ``paper_checked_conclusions_<set>.csv`` (the paper's
numbered conclusions), plus ``paper_checked.json`` with the cube's identity (material,
resolution, replicates, engine) and the tally of verdicts.  These are the report's first
section's tables (:mod:`shapematters.report.checked`), computed by the same functions, so
README can quote a verdict with a committed record behind it.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from shapematters.io import write_text_atomic
from shapematters.report import artifacts as A
from shapematters.report import checked as C

SETS = ("screen", "paper")


def main(cube: Path, out: Path) -> dict:
    A.use(cube)
    ds = A.load_cube()
    config = json.loads(ds.attrs.get("campaign_json", "{}"))
    record = {"cube": str(cube), "material": ds.attrs.get("material"),
              "particles_across": config.get("particles_across"),
              "replicates": int(ds.sizes.get("replicate", 1)), "engine": A.default_backend(),
              "specimens": int(ds.sizes["specimen"]), "tally": {}}
    out.mkdir(parents=True, exist_ok=True)
    for name in SETS:
        claims = C.claims_table(name)
        write_text_atomic(out / f"paper_checked_{name}.csv", claims.to_csv(index=False))
        write_text_atomic(out / f"paper_checked_conclusions_{name}.csv",
                          C.conclusions_table(name).to_csv(index=False))
        record["tally"][name] = C.tally(name)
    write_text_atomic(out / "paper_checked.json", json.dumps(record, indent=1) + "\n")
    return record


if __name__ == "__main__":
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__.strip().splitlines()[2].strip())
    result = main(Path(sys.argv[1]), Path(sys.argv[2] if len(sys.argv) == 3
                                         else "benchmarks/results"))
    print(json.dumps(result, indent=1))
