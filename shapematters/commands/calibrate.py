"""``shapematters calibrate``: bond micro-parameters fitted to a rock's UCS, BTS and modulus."""

from __future__ import annotations

import argparse

from shapematters.commands import non_negative_int, positive_float, positive_int


def register(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "calibrate", help="fit the bond micro-parameters to UCS, Brazilian strength and E",
        description="Run UCS (D10 x H20 cylinder) and Brazilian (D10 x t5 disk) tests on a "
        "Latin hypercube of the dimensionless bond parameters (log10 C/E, tan phi, bond "
        "Poisson ratio), fit a Gaussian process per response, invert it for the targets, "
        "refine around the optimum, validate on fresh packing seeds and write the calibrated "
        "material (OUT/<name>.toml, usable with --material) with its calibration record.  "
        "Resumable: rerun the same command to continue.")
    parser.add_argument("--targets", default="data/calibration/siltstone.toml",
                        help="targets file, default %(default)s")
    parser.add_argument("--out", default="data/calibration/siltstone",
                        help="calibration directory, default %(default)s")
    parser.add_argument("--mean-radius-mm", type=positive_float, default=0.6,
                        help="resolution: mean particle radius of the lab specimens in mm "
                        "(0.6: about 8 across the 10 mm diameter), default %(default)s")
    parser.add_argument("--design-points", type=positive_int, default=40,
                        help="Latin hypercube size, default %(default)s")
    parser.add_argument("--refine-rounds", type=non_negative_int, default=2,
                        help="refinement rounds around the optimum, default %(default)s")
    parser.add_argument("--refine-points", type=positive_int, default=6,
                        help="points per refinement round, default %(default)s")
    parser.add_argument("--packings", type=positive_int, default=4,
                        help="packing seeds the design cycles through, default %(default)s")
    parser.add_argument("--validation-seeds", type=positive_int, default=3,
                        help="fresh packing seeds of the validation runs, default %(default)s")
    parser.add_argument("--validation-rounds", type=positive_int, default=2,
                        help="validations at most: after one that misses a target its runs "
                        "join the design and the optimum is refitted, default %(default)s")
    parser.add_argument("--seed", type=non_negative_int, default=0,
                        help="design seed, default %(default)s")
    parser.add_argument("--scheduler", choices=("local", "slurm", "serial"), default="local",
                        help="Dask LocalCluster (default), SLURM via dask-jobqueue, or serial")
    parser.add_argument("--workers", type=positive_int, default=None,
                        help="local worker processes (default: cores)")
    parser.set_defaults(func=run)
    return parser


def run(args) -> int:
    from shapematters.pipelines.calibration import Calibration, CalibrationConfig

    config = CalibrationConfig(targets=args.targets, mean_radius_mm=args.mean_radius_mm,
                               design_points=args.design_points, design_seed=args.seed,
                               packings=args.packings, refine_rounds=args.refine_rounds,
                               refine_points=args.refine_points,
                               validation_seeds=args.validation_seeds,
                               validation_rounds=args.validation_rounds)
    calibration = Calibration(args.out, config)
    summary = calibration.run(scheduler=args.scheduler, n_workers=args.workers)
    for note in calibration.notes:
        print(f"note: {note}")
    for key, value in summary["achieved"].items():
        target = summary["targets"][key]
        print(f"{key}: {value['mean']:.4g} +- {value['std']:.2g} (target {target:.4g}, "
              f"{100 * value['relative_error']:+.1f} %, {value['runs']} runs)")
    met = "met" if summary["targets_met"] else "NOT met"
    print(f"targets {met} within {100 * summary['targets']['tolerance']:.0f} %; material "
          f"{args.out}/{summary['targets']['name']}.toml; surrogate LOO RMS "
          + ", ".join(f"{k} {v:.3g}" for k, v in summary["surrogate_loo_rms"].items()))
    return 0
