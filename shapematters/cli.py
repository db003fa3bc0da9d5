"""The ``shapematters`` command-line program.

Each subcommand lives in its own module under :mod:`shapematters.commands`
and exposes ``register(subparsers)``; this module only wires them together
and turns errors into exit statuses:

* 0 success;
* 1 a :class:`~shapematters.errors.ShapemattersError` (bad input, engine
  missing, run failed) or an operating-system error (a full disk, a file that
  cannot be read) printed as one line ``shapematters: error: ...``;
* 2 a usage error (unknown option, missing argument, an option value out of
  range), printed by argparse;
* 130 interrupted (Ctrl-C), 143 terminated (SIGTERM): one line, finished work
  kept, the same command resumes.

Warnings are one line each (``shapematters: warning: ...``); numerical warnings
raised inside third-party libraries are not shown.  Anything else is a bug: one
line ``shapematters: internal error: ...`` (``SHAPEMATTERS_DEBUG=1`` shows the
traceback).
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys

from shapematters import __version__
from shapematters.errors import ShapemattersError, one_line_warnings

#: Terminal colour codes (a kernel's coloured traceback reaching an error message).
ANSI_ESCAPE = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")

#: Subcommand modules, in the order ``--help`` lists them (pipeline order).
COMMAND_MODULES = (
    "shapematters.commands.specimens",
    "shapematters.commands.descriptors",
    "shapematters.commands.run",
    "shapematters.commands.predict",
    "shapematters.commands.crossval",
    "shapematters.commands.study",
    "shapematters.commands.calibrate",
    "shapematters.commands.report",
    "shapematters.commands.export_vtk",
    "shapematters.commands.paper",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="shapematters",
        description="Learn rock strength from drill-cutting shape: specimens, descriptors, "
        "bonded-particle DEM runs and the statistics of 'Shape matters'.",
    )
    parser.add_argument("--version", action="version", version=f"shapematters {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers.required = True
    for module_name in COMMAND_MODULES:
        importlib.import_module(module_name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    from shapematters.interrupts import Terminated, terminate_as_interrupt

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with terminate_as_interrupt(), one_line_warnings():
            status = args.func(args)
    except ShapemattersError as err:
        print(f"shapematters: error: {ANSI_ESCAPE.sub('', str(err))}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as err:
        what = "terminated" if isinstance(err, Terminated) else "interrupted"
        print(f"shapematters: {what}; finished work is saved, rerun the same command to resume",
              file=sys.stderr)
        return 143 if isinstance(err, Terminated) else 130
    except OSError as err:  # the machine's answer: a full disk, a permission, a lost file
        where = f" ({err.filename})" if getattr(err, "filename", None) else ""
        print(f"shapematters: error: {err.strerror or err}{where}", file=sys.stderr)
        return 1
    except Exception as err:  # noqa: BLE001 - a bug: one line, the traceback on request
        if os.environ.get("SHAPEMATTERS_DEBUG") == "1":
            raise
        text = str(err).strip().splitlines()[0] if str(err).strip() else ""
        print(f"shapematters: internal error: {type(err).__name__}: {text} (a bug; please "
              "report it, with the traceback that SHAPEMATTERS_DEBUG=1 prints)", file=sys.stderr)
        return 1
    return 0 if status is None else int(status)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
