"""``shapematters predict``: F_f, sigma_f, K_a and E of scanned cuttings, with intervals."""

from __future__ import annotations

import argparse

DESCRIPTION = """\
Compute the shape descriptors of each scan (closed mesh), predict F_f, sigma_f, K_a and
E in both loading modes with the report's Table 2 models of a campaign cube, each with
its 95%% prediction interval, check whether the scan lies inside the library (each
descriptor's range, leverage, Mahalanobis distance) and give the ISRM point-load index
I_s(50), the Hiramatsu-Oka strength and the implied UCS range.  Without --cube the
package's small example cube is used (or data/campaigns/paper/cube.nc when it exists
here); the output names the cube, its material and engine.

example:
  shapematters predict scan.ply --units m
  shapematters predict cuttings/*.stl --cube data/campaigns/paper/cube.nc --out results
  shapematters predict scan.ply --units m --simulate --particles-across 4
"""


def register(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "predict", help="predict F_f, sigma_f, K_a, E of scanned cuttings from their shape",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("files", nargs="+", metavar="FILE",
                        help="closed meshes (STL/PLY/OBJ/OFF), one cutting each")
    parser.add_argument("--cube", default=None,
                        help="campaign cube with descriptors and outputs (default: "
                        "data/campaigns/paper/cube.nc if it exists, else the package's example)")
    parser.add_argument("--backend", default=None,
                        help="which engine's results to learn from (default: the cube's first)")
    parser.add_argument("--units", default="mm", choices=("mm", "m", "cm", "in"),
                        help="length unit of the mesh coordinates (default mm)")
    parser.add_argument("--repair", action="store_true", help="try trimesh's repairs first")
    parser.add_argument("--simulate", action="store_true",
                        help="also pack each scan and run it in both modes (minutes per scan)")
    parser.add_argument("--particles-across", type=float, default=None,
                        help="with --simulate: resolution (default: the cube's)")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="write predictions.csv, descriptors.csv, index_values.csv, "
                        "report.json and report.png into DIR (never overwriting)")
    parser.set_defaults(func=run)
    return parser


def run(args) -> int:
    from pathlib import Path

    from shapematters.errors import InputError
    from shapematters.io import check_output_folder
    from shapematters.pipelines.scan_output import OUTPUT_FILES, summary_text, write_report
    from shapematters.pipelines.scan_report import scan_report

    if args.particles_across is not None and not args.simulate:
        raise InputError("--particles-across needs --simulate")
    if args.out is not None:  # refuse before the slow part, not after it
        check_output_folder(args.out)
        existing = [str(Path(args.out) / n) for n in OUTPUT_FILES if (Path(args.out) / n).exists()]
        if existing:
            raise InputError(f"{', '.join(existing)} already exist(s); choose another --out "
                             "directory (shapematters never overwrites your files)")
    report = scan_report(args.files, cube_path=args.cube, backend=args.backend,
                         units=args.units, repair=args.repair, simulate=args.simulate,
                         particles_across=args.particles_across)
    print(summary_text(report))
    if args.out is not None:
        written = write_report(report, args.out)
        print(f"wrote {', '.join(str(p) for p in written)}")
    return 0
