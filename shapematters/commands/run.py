"""``shapematters run``: a resumable DEM campaign over a specimen library, on Dask."""

from __future__ import annotations

import argparse

from shapematters.commands import non_negative_int, positive_float, positive_int
from shapematters.data import DEFAULT_MATERIAL, DEFAULT_REPLICATES

#: The descriptor table a campaign puts in its cube when --descriptors is not given.
DEFAULT_DESCRIPTORS = "data/descriptors.csv"

#: The descriptor table a campaign puts in its cube when --descriptors is not given.
DEFAULT_DESCRIPTORS = "data/descriptors.csv"


def _csv(text: str) -> tuple[str, ...]:
    return tuple(part.strip() for part in text.split(",") if part.strip())


def register(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "run", help="run the DEM campaign (every specimen x mode x backend), resumable",
        description="Pack every specimen once, run each (specimen, mode, backend) on a Dask "
        "cluster and gather the run files into cube.nc.  Rerunning the same command resumes: "
        "finished runs are kept.")
    parser.add_argument("--specimen-dir", default="data/specimens",
                        help="library of resting specimens (STL), default %(default)s")
    parser.add_argument("--descriptors", default=None,
                        help="descriptor table to put in the cube (checked before any run: "
                        "a row for every specimen of the library); default "
                        f"{DEFAULT_DESCRIPTORS} when it exists")
    parser.add_argument("--out", default="data/campaigns/default",
                        help="campaign directory, default %(default)s")
    parser.add_argument("--backends", type=_csv, default=("numba",),
                        help="comma-separated backends, default numba")
    parser.add_argument("--modes", type=_csv, default=("static", "dynamic"),
                        help="comma-separated modes, default static,dynamic")
    parser.add_argument("--specimens", type=_csv, default=None,
                        help="comma-separated subset, e.g. rock_019,rock_004 (default: all)")
    parser.add_argument("--particles-across", type=positive_float, default=12.0,
                        help="resolution: mean particle diameters across h0 (default %(default)s)")
    parser.add_argument("--seed", type=non_negative_int, default=0, help="packing and engine seed")
    parser.add_argument("--replicates", type=positive_int, default=DEFAULT_REPLICATES,
                        help="packings per specimen (seeds seed, seed+1, ...); the analysis "
                        "takes specimen means, default %(default)s")
    parser.add_argument("--material", default=DEFAULT_MATERIAL,
                        help="rock material: a name from the package's materials.toml or a TOML "
                        "file (FILE.toml or FILE.toml:NAME), default %(default)s")
    parser.add_argument("--scheduler", choices=("local", "slurm", "serial"), default="local",
                        help="Dask LocalCluster (default), SLURM via dask-jobqueue, or serial")
    parser.add_argument("--workers", type=positive_int, default=None,
                        help="local: worker processes (default: cores); slurm: jobs")
    parser.add_argument("--slurm-queue", default=None)
    parser.add_argument("--slurm-account", default=None)
    parser.add_argument("--slurm-walltime", default="04:00:00")
    parser.add_argument("--slurm-memory", default="4GB")
    parser.add_argument("--print-slurm-script", action="store_true",
                        help="print the SLURM job script the cluster would submit, and stop")
    parser.set_defaults(func=run)
    return parser


def slurm_options(args) -> dict:
    return {"queue": args.slurm_queue, "account": args.slurm_account,
            "walltime": args.slurm_walltime, "memory": args.slurm_memory}


def run(args) -> int:
    from pathlib import Path

    from shapematters.pipelines.campaign import Campaign, CampaignConfig, slurm_cluster

    if args.print_slurm_script:
        cluster = slurm_cluster(**slurm_options(args))
        print(cluster.job_script())
        cluster.close()
        return 0
    from shapematters import cube as cube_io

    config = CampaignConfig(specimen_dir=args.specimen_dir, backends=args.backends,
                            modes=args.modes, specimens=args.specimens,
                            particles_across=args.particles_across, seed=args.seed,
                            replicates=args.replicates, material=args.material)
    campaign = Campaign(args.out, config)
    campaign.check()  # every refusal before any work: nothing is written
    descriptors = args.descriptors
    if descriptors is None and Path(DEFAULT_DESCRIPTORS).exists():
        descriptors = DEFAULT_DESCRIPTORS
    if descriptors is not None:
        campaign.descriptor_table(descriptors)  # refused now, not after the campaign
    with campaign.locked():
        written = campaign.run(scheduler=args.scheduler, n_workers=args.workers,
                               slurm_options=slurm_options(args))
        cube = campaign.build_cube(descriptors)
    for note in dict.fromkeys(campaign.notes):
        print(f"note: {note}")
    runs = int(cube_io.read_cube(cube)["peak_force"].notnull().sum())
    print(f"{len(written)} new run(s); cube with {runs} run(s) at {cube}")
    return 0
