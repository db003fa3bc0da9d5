"""``shapematters paper``: the main job, every stage of the paper from nothing to the report.

Stages, each resumable (a finished stage's files are kept and reused on a rerun):

1. the specimen library (``<data>/specimens``; STLs that match the manifest are kept),
2. the descriptor table (``<data>/descriptors.csv``; recomputed only when an STL changed),
3. the DEM campaign, static and dynamic, on the built-in Numba engine
   (``<data>/campaigns/paper``: one run file per finished run, then ``cube.nc``),
4. the report (``<report-dir>/shape-matters.html`` and ``.pdf``), rendered offline.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from shapematters.commands import positive_float, positive_int
from shapematters.data import DEFAULT_MATERIAL, DEFAULT_REPLICATES, QUICK_REPLICATES
from shapematters.errors import InputError

#: The campaign directory of the paper job, under the data directory.
PAPER_CAMPAIGN = Path("campaigns") / "paper"


def register(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "paper", help="the main job: specimens, descriptors, DEM campaign, cube, report",
        description="Reproduce the paper end to end: the specimen library, its descriptor "
        "table, the static and dynamic DEM campaign (Numba engine), the results cube and the "
        "report.  Every stage is resumable: rerun the same command after an interruption and "
        "finished work is kept.")
    parser.add_argument("--data", default="data", help="data directory, default %(default)s")
    parser.add_argument("--report-dir", default="report/_build",
                        help="where the rendered report goes, default %(default)s")
    parser.add_argument("--particles-across", type=positive_float, default=None,
                        help="DEM resolution: mean particle diameters across h0 "
                        "(default: the campaign default, 12)")
    parser.add_argument("--replicates", type=positive_int, default=None,
                        help="packings per specimen (packing seeds 0, 1, ...); the analysis "
                        "takes specimen means (default: the speed-accuracy study's rule at "
                        f"the default resolution, {DEFAULT_REPLICATES})")
    parser.add_argument("--quick", action="store_true",
                        help=f"a quick look: {QUICK_REPLICATES} packing per specimen, about "
                        f"1/{DEFAULT_REPLICATES} of the cost; each specimen's F_f then carries "
                        "the whole packing-seed spread (README, 'Speed against accuracy')")
    parser.add_argument("--backend", default="numba",
                        help="DEM engine of the campaign: numba (default), esys or yade "
                        "(the same packings; see `shapematters crossval`)")
    parser.add_argument("--material", default=None,
                        help="rock material: a name (looked up in <data>/materials.toml, then in "
                        "the package's) or a TOML file (FILE.toml or FILE.toml:NAME); default "
                        f"the package's {DEFAULT_MATERIAL}")
    parser.add_argument("--specimens", default=None,
                        help="comma-separated subset of the library to run (default: all 19)")
    parser.add_argument("--scheduler", choices=("local", "slurm", "serial"), default="local",
                        help="Dask LocalCluster (default), SLURM via dask-jobqueue, or serial")
    parser.add_argument("--workers", type=positive_int, default=None,
                        help="local: worker processes (default: cores); slurm: jobs")
    parser.add_argument("--skip-report", action="store_true", help="stop after the cube")
    parser.set_defaults(func=run)
    return parser


def descriptors_up_to_date(csv_path: Path, stls: list[Path]) -> bool:
    """True when ``csv_path`` is the whole table computed from exactly these STL files with
    today's descriptor definitions (``catalogue.DEFINITIONS_VERSION``).

    The sidecar records each STL's SHA-256, the definitions' version and the table's own
    SHA-256; a table whose checksum is not the recorded one (cut short, edited, left stale
    by a failed write), or a sidecar that cannot be read, means the table is computed again.
    """
    from shapematters.descriptors.catalogue import DEFINITIONS_VERSION
    from shapematters.io import sha256_file

    sidecar = csv_path.with_name(csv_path.name + ".units.json")
    if not (csv_path.is_file() and sidecar.is_file()):
        return False
    try:
        record = json.loads(sidecar.read_text())
        recorded = {k: v.get("sha256") for k, v in record.get("specimens", {}).items()}
    except (ValueError, UnicodeDecodeError, AttributeError):
        return False
    if record.get("definitions_version") != DEFINITIONS_VERSION:
        return False
    if record.get("table_sha256") != sha256_file(csv_path):
        return False
    return recorded == {p.stem: sha256_file(p) for p in stls}


def run(args) -> int:
    from shapematters.descriptors.library import build_library, list_specimens
    from shapematters.descriptors.table import write_descriptor_table
    from shapematters.io import check_output_folder
    from shapematters.pipelines.campaign import Campaign, CampaignConfig

    if args.quick and args.replicates is not None:
        raise InputError("--quick sets the replicates; give --quick or --replicates, not both")
    data = check_output_folder(args.data)
    if not args.skip_report:
        check_output_folder(args.report_dir)
    specimen_dir = data / "specimens"
    build_library(specimen_dir, progress=None)
    stls = [entry.path for entry in list_specimens(specimen_dir).values()]
    print(f"[1/4] specimen library: {len(stls)} specimens in {specimen_dir}", flush=True)

    descriptors_csv = data / "descriptors.csv"
    if not descriptors_up_to_date(descriptors_csv, stls):
        write_descriptor_table(stls, descriptors_csv)
    print(f"[2/4] descriptor table {descriptors_csv}", flush=True)

    options = {"backends": (args.backend,), "material_search": (str(data),)}
    if args.material is not None:
        options["material"] = args.material
    if args.particles_across is not None:
        options["particles_across"] = args.particles_across
    if args.replicates is not None or args.quick:
        options["replicates"] = QUICK_REPLICATES if args.quick else args.replicates
    if args.specimens:
        options["specimens"] = tuple(s.strip() for s in args.specimens.split(",") if s.strip())
    campaign_dir = data / PAPER_CAMPAIGN if args.backend == "numba" else \
        data / f"{PAPER_CAMPAIGN}-{args.backend}"
    campaign = Campaign(campaign_dir,
                        CampaignConfig(specimen_dir=str(specimen_dir), **options))
    campaign.check()  # every refusal before any work
    campaign.descriptor_table(descriptors_csv)
    with campaign.locked():
        campaign.pack()
        todo = campaign.tasks()
        total = len(todo)
        for note in dict.fromkeys(campaign.notes):
            print(f"      note: {note}", flush=True)
        done: list[str] = []

        def report_run(path: str) -> None:  # one line per finished run: progress in any log
            done.append(path)
            run = Path(path)
            print(f"      run {len(done)}/{total}: {run.parent.parent.name} {run.parent.name} "
                  f"{run.stem}", flush=True)

        written = campaign.run(scheduler=args.scheduler, n_workers=args.workers,
                               on_done=report_run, tasks=todo)
        cube_path = campaign.build_cube(descriptors_csv)
    print(f"[3/4] results cube {cube_path} ({len(written)} new run(s))", flush=True)

    if args.skip_report:
        return 0
    from shapematters.report.render import render_cube

    written_report = render_cube(cube_path, args.report_dir, backend=args.backend,
                                 campaign_dir=campaign.directory)
    print(f"[4/4] report {written_report.get('html')} and {written_report.get('pdf')}")
    return 0
