"""Calibration targets: a rock's UCS, Brazilian strength and Young's modulus, from a TOML file.

``data/calibration/<name>.toml``::

    [targets]
    name = "siltstone"                 # the material the calibration writes
    source = "..."                     # where the numbers come from (required)
    ucs_MPa = 120.0
    bts_MPa = 10.0
    youngs_modulus_GPa = 30.0
    tolerance = 0.05                   # relative, every target
    priority = ["youngs_modulus_GPa", "ucs_MPa", "bts_MPa"]
    base_material = "siltstone_placeholder"   # density, contact friction, walls kept

``priority`` orders the targets when they cannot all be met at once: the inversion
weighs them 100 : 10 : 1 in that order, nearly lexicographic.  Every problem is a
one-line :class:`~shapematters.errors.InputError` naming the file, the key and the fix.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

from shapematters.data import PLACEHOLDER_MATERIAL
from shapematters.errors import InputError

#: The three targets, in the units of the file.
TARGET_KEYS = ("ucs_MPa", "bts_MPa", "youngs_modulus_GPa")
#: Inversion weights of the targets in priority order.
PRIORITY_WEIGHTS = (100.0, 10.0, 1.0)


@dataclasses.dataclass(frozen=True)
class Targets:
    name: str
    source: str
    values: dict
    tolerance: float
    priority: tuple[str, ...]
    base_material: str
    path: str = ""

    def weight(self, key: str) -> float:
        return PRIORITY_WEIGHTS[self.priority.index(key)]

    def as_dict(self) -> dict:
        return {"name": self.name, "source": self.source, **self.values,
                "tolerance": self.tolerance, "priority": list(self.priority),
                "base_material": self.base_material}


def _positive(table: dict, key: str, where: str) -> float:
    if key not in table:
        raise InputError(f"{where}: [targets] lacks {key}; add it (a positive number)")
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value) or value <= 0:
        raise InputError(f"{where}: [targets] {key} must be a positive number, got {value!r}")
    return float(value)


def load_targets(path) -> Targets:
    """The targets of a calibration file (module docstring)."""
    path = Path(path)
    where = str(path)
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise InputError(f"cannot read targets file {path}: {err.strerror}") from None
    except tomllib.TOMLDecodeError as err:
        raise InputError(f"targets file {path} is not valid TOML ({err}); fix it") from None
    targets = table.get("targets")
    if not isinstance(targets, dict):
        raise InputError(f"{where}: no [targets] table; see data/calibration/siltstone.toml")
    known = {"name", "source", "tolerance", "priority", "base_material", *TARGET_KEYS}
    unknown = sorted(set(targets) - known)
    if unknown:
        raise InputError(f"{where}: [targets] has unknown key(s) {', '.join(unknown)}; "
                         f"valid: {', '.join(sorted(known))}")
    values = {key: _positive(targets, key, where) for key in TARGET_KEYS}
    tolerance = _positive(targets, "tolerance", where) if "tolerance" in targets else 0.05
    if tolerance >= 1:
        raise InputError(f"{where}: [targets] tolerance is relative and must be < 1, "
                         f"got {tolerance!r}")
    for key in ("name", "source"):
        if not isinstance(targets.get(key), str) or not targets[key].strip():
            raise InputError(f"{where}: [targets] {key} must be a non-empty string")
    name = targets["name"].strip()
    if not name.replace("_", "").isalnum():
        raise InputError(f"{where}: [targets] name {name!r} must be letters, digits and _ "
                         "(it becomes a material name)")
    priority = tuple(targets.get("priority", TARGET_KEYS))
    if sorted(priority) != sorted(TARGET_KEYS):
        raise InputError(f"{where}: [targets] priority must list each of "
                         f"{', '.join(TARGET_KEYS)} once, got {list(priority)!r}")
    base = targets.get("base_material", PLACEHOLDER_MATERIAL)
    if not isinstance(base, str) or not base:
        raise InputError(f"{where}: [targets] base_material must be a material name or file")
    return Targets(name=name, source=targets["source"].strip(), values=values,
                   tolerance=tolerance, priority=priority, base_material=base, path=where)
