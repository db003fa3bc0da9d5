"""Error types shared by every stage.

Every error a user can cause is a :class:`ShapemattersError` whose message is
one line naming the problem and the fix; the command-line program prints that
line and exits with status 1, never a traceback.  Errors come by phase, as in
ASE's calculators: set-up errors before any work starts, calculation errors
(with command, directory and exit code) after.  Warnings are shown one line each
(:func:`one_line_warnings`), by the command-line program and by every worker process
that runs a campaign's work.
"""

from __future__ import annotations

import contextlib
import sys
import warnings
from collections.abc import Iterator

#: Third-party packages whose numerical RuntimeWarnings are not shown (a NaN in an
#: intermediate array is theirs to handle; ours are checked and raised as errors).
QUIET_PACKAGES = ("numpy", "scipy", "trimesh", "pandas", "xarray", "statsmodels", "sklearn",
                  "distributed", "dask")


class ShapemattersError(Exception):
    """Base class: a problem the user can fix; ``str(err)`` is one line."""


class InputError(ShapemattersError, ValueError):
    """Bad input (file, table, parameter) detected before any work starts."""


class MeshError(InputError):
    """A mesh is not usable: empty, not a mesh, open, several bodies, NaN, zero volume."""


class SetupError(ShapemattersError):
    """A backend cannot start: engine not installed, bad options, unstable time step."""


class EngineNotInstalled(SetupError):
    """An external engine (YADE, ESyS-Particle) is missing; the message gives the apt-get line."""


class CalculationFailed(ShapemattersError):
    """A run started and failed: NaN, runaway energy, engine crash or time-out."""


class StabilityError(CalculationFailed):
    """The explicit integration went unstable (NaN or runaway energy) at a named step."""


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    first = str(message).strip().splitlines()[0] if str(message).strip() else ""
    print(f"shapematters: warning: {first} ({category.__name__})", file=sys.stderr)


@contextlib.contextmanager
def one_line_warnings() -> Iterator[None]:
    """Warnings as one line each, ``shapematters: warning: ... (Category)``, on stderr;
    third-party numerical warnings not shown."""
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        for module in QUIET_PACKAGES:
            warnings.filterwarnings("ignore", category=RuntimeWarning, module=module)
        yield
