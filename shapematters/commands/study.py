"""``shapematters study``: the speed-accuracy study (convergence, seeds, shortcuts, stability)."""

from __future__ import annotations

import argparse

from shapematters.commands import positive_int
from shapematters.data import DEFAULT_MATERIAL


def _csv(text: str) -> tuple[str, ...]:
    return tuple(part.strip() for part in text.split(",") if part.strip())


def register(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "study", help="the speed-accuracy study: resolution, packing seeds, shortcuts, stability",
        description="Run the speed-accuracy study on a study set of the library (the reference "
        "disk, rock_004, rock_011 and the rocks of lowest, median and highest SA/V by default): "
        "resolution and packing-seed sweeps in both modes, platen speed x density scaling, dt x "
        "damping, and the impact scene's choices.  Resumable: each point is one run file named "
        "by its run key; rerun the same command to continue.  Writes study.csv and, with "
        "--figures, the speed-accuracy chart and the stability map.")
    parser.add_argument("--specimen-dir", default="data/specimens",
                        help="library of resting specimens, default %(default)s")
    parser.add_argument("--descriptors", default="data/descriptors.csv",
                        help="descriptor table (picks the SA/V extremes of the default study "
                        "set), default %(default)s")
    parser.add_argument("--out", default="data/study", help="study directory, default %(default)s")
    parser.add_argument("--preset", choices=("paper", "tiny"), default="paper",
                        help="the sweeps: paper (issue 17's study) or tiny (a test-sized one)")
    parser.add_argument("--specimens", type=_csv, default=None,
                        help="comma-separated study set (default: see above)")
    parser.add_argument("--fine", type=_csv, default=(),
                        help="specimens also run at 32 particles across (e.g. rock_019,rock_004)")
    parser.add_argument("--sweeps", type=_csv, default=None,
                        help="run only these sweeps (names as in study.csv), default all")
    parser.add_argument("--material", default=DEFAULT_MATERIAL,
                        help="rock material: a name or a TOML file, default %(default)s")
    parser.add_argument("--scheduler", choices=("local", "slurm", "serial"), default="local")
    parser.add_argument("--workers", type=positive_int, default=None,
                        help="local worker processes (default: cores)")
    parser.set_defaults(func=run)
    return parser


def run(args) -> int:
    from pathlib import Path

    from shapematters.errors import InputError
    from shapematters.pipelines.study import PRESETS, Study, StudyConfig, default_study_set

    specimens = args.specimens or default_study_set(
        args.specimen_dir, args.descriptors if Path(args.descriptors).exists() else None)
    sweeps = PRESETS[args.preset](specimens, args.fine)
    if args.sweeps:
        unknown = sorted(set(args.sweeps) - {s.name for s in sweeps})
        if unknown:
            raise InputError(f"unknown sweep(s) {', '.join(unknown)}; the {args.preset} preset "
                             f"has {', '.join(sorted({s.name for s in sweeps}))}")
        sweeps = tuple(s for s in sweeps if s.name in args.sweeps)
    study = Study(args.out, StudyConfig(specimen_dir=args.specimen_dir, specimens=specimens,
                                        sweeps=sweeps, material=args.material))
    written = study.run(scheduler=args.scheduler, n_workers=args.workers)
    print(f"{len(written)} new run(s); {study.table_path} holds {len(study.table())} point(s)")
    return 0
