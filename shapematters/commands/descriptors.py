"""``shapematters descriptors``: the 21 shape descriptors of closed meshes, as a CSV.

Output: one row per mesh, index column ``specimen`` (the file stem), one
column per descriptor key, in mm units.  Units live in a JSON sidecar
``<out>.units.json`` so the CSV stays a plain one-header table for pandas
(``pd.read_csv(out, index_col="specimen")``); the sidecar also records each
descriptor's name, the input unit, the angularity sampling, the repairs done
and each input file's SHA-256.
"""

from __future__ import annotations

import argparse

HELP = "compute the 21 shape descriptors of closed meshes (STL, PLY, OBJ, OFF) into a CSV"

DESCRIPTION = """\
Compute the 21 shape descriptors of "Shape matters" for each mesh and write one
CSV row per file (index column `specimen` = file stem).  Units (mm, mm^-1 or 1)
go to a sidecar OUT.units.json.  Every mesh must be a closed, consistently wound,
single-body manifold with positive volume; any other gets a one-line error and
nothing is written, unless --repair fixes it or --skip-bad leaves it out.

example:
  shapematters descriptors data/specimens/*.stl --out data/descriptors.csv
  shapematters descriptors scans/*.ply --units m --repair --out scans.csv
"""


def register(subparsers):
    from shapematters.descriptors.catalogue import METHODS

    parser = subparsers.add_parser(
        "descriptors", help=HELP, description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("files", nargs="+", metavar="FILE",
                        help="mesh files (STL, PLY, OBJ or OFF), one specimen each")
    parser.add_argument("--out", required=True, metavar="CSV",
                        help="output table (CSV); units go to CSV.units.json beside it")
    parser.add_argument("--units", default="mm", choices=("mm", "m", "cm", "in"),
                        help="length unit of the mesh coordinates (default: mm); "
                             "results are always in mm")
    parser.add_argument("--repair", action="store_true",
                        help="try trimesh's repairs (NaN vertices, degenerate/duplicate faces, "
                             "holes, winding) and report what changed")
    parser.add_argument("--keep-largest", action="store_true",
                        help="with --repair: keep only the largest body of a multi-body mesh")
    parser.add_argument("--sampling", default="vertices", choices=("vertices", "uniform"),
                        help="directions of the Masad angularity index: mesh vertices "
                             "(default, as the paper) or uniform in solid angle")
    parser.add_argument("--roughness", default=None, choices=list(METHODS["rms_roughness"]),
                        help="reference surface of Sq and Sa (default: "
                             f"{next(iter(METHODS['rms_roughness']))}; see the README)")
    parser.add_argument("--roundness", default=None, choices=list(METHODS["roundness"]),
                        help="definition of Wadell roundness (default: "
                             f"{next(iter(METHODS['roundness']))}; see the README)")
    parser.add_argument("--skip-bad", action="store_true",
                        help="leave out meshes that fail validation (named on stderr) "
                             "instead of stopping")
    parser.set_defaults(func=run)
    return parser


def run(args) -> int:
    from shapematters.descriptors.table import write_descriptor_table
    from shapematters.errors import InputError
    from shapematters.io import check_output_file

    if args.keep_largest and not args.repair:
        raise InputError("--keep-largest needs --repair")
    check_output_file(args.out)
    table, skipped = write_descriptor_table(
        args.files, args.out, units=args.units, repair=args.repair,
        keep_largest_body=args.keep_largest, sampling=args.sampling, skip_bad=args.skip_bad,
        roughness=args.roughness, roundness=args.roundness)
    note = f" ({len(skipped)} skipped: {', '.join(skipped)})" if skipped else ""
    print(f"wrote {len(table)} specimen(s) x {table.shape[1]} descriptors to {args.out}{note}")
    return 0
