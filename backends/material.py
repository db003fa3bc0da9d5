"""Material parameters: one frozen dataclass, loaded from ``data/materials.toml``.

SI inside (Pa, kg/m^3); the properties with paper units (GPa, MPa) are for
display.  The BrittleBeam bond stiffnesses and strengths that follow from these
parameters are in :mod:`shapematters.backends.bpm.bondlaw`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
from importlib import resources
from pathlib import Path

from shapematters.data import DEFAULT_MATERIAL, PLACEHOLDER_MATERIAL  # noqa: F401 (re-exported)
from shapematters.errors import InputError


@dataclasses.dataclass(frozen=True)
class Material:
    """Bonded-particle rock: BrittleBeam bonds plus frictional contacts (SI units).

    ``contact_friction`` is the sliding (dynamic) Coulomb coefficient of unbonded
    contacts and ``contact_static_friction`` the one a sticking contact must exceed
    to start sliding (ESyS-Particle's ``FrictionPrms(dynamicMu, staticMu)``);
    left out (None), the static coefficient is the dynamic one, also after a
    ``replace(contact_friction=...)``; :attr:`static_friction` is the value in use.
    """

    name: str
    density_kg_m3: float
    bond_youngs_modulus_Pa: float
    bond_poisson_ratio: float
    bond_cohesion_Pa: float
    bond_tan_friction_angle: float
    contact_youngs_modulus_Pa: float
    contact_poisson_ratio: float
    contact_friction: float
    wall_stiffness_factor: float = 1.0
    contact_static_friction: float | None = None
    description: str = ""

    def __post_init__(self) -> None:
        positive = ("density_kg_m3", "bond_youngs_modulus_Pa", "bond_cohesion_Pa",
                    "bond_tan_friction_angle", "contact_youngs_modulus_Pa",
                    "wall_stiffness_factor")
        for field in positive:
            value = getattr(self, field)
            if not value > 0:
                raise InputError(f"material {self.name!r}: {field} must be > 0, got {value!r}")
        for field in ("bond_poisson_ratio", "contact_poisson_ratio"):
            value = getattr(self, field)
            if not -1.0 < value < 0.5:
                raise InputError(
                    f"material {self.name!r}: {field} must be in (-1, 0.5), got {value!r}")
        if not self.contact_friction >= 0:
            raise InputError(f"material {self.name!r}: contact_friction must be >= 0")
        if self.contact_static_friction is not None and not (
                self.contact_static_friction >= self.contact_friction):
            raise InputError(
                f"material {self.name!r}: contact_static_friction "
                f"({self.contact_static_friction!r}) must be >= contact_friction "
                f"({self.contact_friction!r}), the sliding coefficient; leave it out to use "
                "the same value")

    @property
    def bond_shear_modulus_Pa(self) -> float:
        """G = E / (2 (1 + nu)), as ESyS-Particle's BrittleBeamPrms."""
        return self.bond_youngs_modulus_Pa / (2.0 * (1.0 + self.bond_poisson_ratio))

    @property
    def static_friction(self) -> float:
        """Static Coulomb coefficient of contacts in use (``contact_static_friction`` or,
        when that is left out, ``contact_friction``)."""
        if self.contact_static_friction is None:
            return self.contact_friction
        return self.contact_static_friction

    def replace(self, **changes) -> Material:
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict:
        """The fields, with the static friction coefficient in use (never None)."""
        values = dataclasses.asdict(self)
        values["contact_static_friction"] = self.static_friction
        return values


@dataclasses.dataclass(frozen=True)
class Steel:
    """Elastic steel of the SILC ball, rod and platens (SI units)."""

    density_kg_m3: float = 7850.0
    youngs_modulus_Pa: float = 210.0e9
    poisson_ratio: float = 0.30
    description: str = ""

    @property
    def bar_wave_speed_m_s(self) -> float:
        return (self.youngs_modulus_Pa / self.density_kg_m3) ** 0.5


def _installed_table() -> dict:
    text = resources.files("shapematters.data").joinpath("materials.toml").read_text("utf-8")
    return tomllib.loads(text)


def _read_table(path: Path) -> dict:
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise InputError(f"cannot read material file {path}: {err.strerror}") from None
    except tomllib.TOMLDecodeError as err:
        raise InputError(f"material file {path} is not valid TOML ({err}); fix it") from None


#: Sub-tables of a material record that describe it without setting a parameter: the
#: record ``shapematters calibrate`` writes (targets, achieved values, surrogate errors).
RECORD_TABLES = ("calibration",)


def _material(name: str, record, where: str) -> Material:
    if not isinstance(record, dict):
        raise InputError(f"{where}: [{name}] is not a table of material parameters")
    record = {k: v for k, v in record.items() if k not in RECORD_TABLES}
    fields = {f.name for f in dataclasses.fields(Material)} - {"name"}
    unknown = sorted(set(record) - fields)
    if unknown:
        raise InputError(f"{where}: material {name!r} has unknown parameter(s) "
                         f"{', '.join(unknown)}; valid: {', '.join(sorted(fields))}")
    required = {f.name for f in dataclasses.fields(Material)
                if f.default is dataclasses.MISSING} - {"name"}
    missing = sorted(required - set(record))
    if missing:
        raise InputError(f"{where}: material {name!r} lacks {', '.join(missing)}")
    try:
        return Material(name=name, **record)
    except TypeError as err:
        raise InputError(f"{where}: material {name!r}: {err}") from None


def available_materials() -> list[str]:
    return [name for name in _installed_table() if name != "steel"]


def load_material(name_or_file: str = DEFAULT_MATERIAL,
                  search: tuple[str | os.PathLike, ...] = ()) -> Material:
    """A rock material by name or from a TOML file.

    ``name_or_file``: a name, looked up in ``materials.toml`` of each folder of
    ``search`` (e.g. a user's data directory) and then in the installed
    ``data/materials.toml``; or a ``.toml`` file (``FILE.toml`` with one rock material
    table, or ``FILE.toml:NAME``), such as the one ``shapematters calibrate`` writes.
    """
    text = str(name_or_file)
    file_part, _, table_name = text.partition(".toml:")
    if table_name or text.endswith(".toml"):
        path = Path(file_part + ".toml" if table_name else text)
        table = _read_table(path)
        rocks = {k: v for k, v in table.items() if k != "steel"}
        if table_name:
            if table_name not in rocks:
                raise InputError(f"no material {table_name!r} in {path}; it has "
                                 f"{', '.join(rocks) or 'none'}")
            return _material(table_name, rocks[table_name], str(path))
        if len(rocks) != 1:
            raise InputError(f"{path} holds {len(rocks)} materials ({', '.join(rocks)}); "
                             f"name one with {path}:NAME")
        (name, record), = rocks.items()
        return _material(name, record, str(path))
    for folder in search:
        path = Path(folder) / "materials.toml"
        if path.is_file():
            table = _read_table(path)
            if text in table and text != "steel":
                return _material(text, table[text], str(path))
    table = _installed_table()
    if text not in table or text == "steel":
        raise InputError(
            f"unknown material {text!r}; choose one of {', '.join(available_materials())}, "
            "or give a materials TOML file (FILE.toml or FILE.toml:NAME)")
    return _material(text, table[text], "data/materials.toml")


def calibration_record(name_or_file: str) -> dict | None:
    """The calibration record (``[NAME.calibration]``) of a material, None if it has none."""
    text = str(name_or_file)
    file_part, _, table_name = text.partition(".toml:")
    if table_name or text.endswith(".toml"):
        table = _read_table(Path(file_part + ".toml" if table_name else text))
    else:
        table = _installed_table()
    material = load_material(name_or_file)
    record = table.get(table_name or material.name, {})
    return record.get("calibration") if isinstance(record, dict) else None


def _toml_value(value) -> str:
    import json

    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("nan" if value != value else
                                                          ("inf" if value > 0 else "-inf"))
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def _toml_table(header: str, table: dict) -> list[str]:
    lines = [f"[{header}]"]
    lines += [f"{k} = {_toml_value(v)}" for k, v in table.items() if not isinstance(v, dict)]
    for k, v in table.items():
        if isinstance(v, dict):
            lines += ["", *_toml_table(f"{header}.{k}", v)]
    return lines


def material_toml(material: Material, calibration: dict | None = None,
                  comment: str = "") -> str:
    """A material as a TOML table that :func:`load_material` reads back exactly.

    Floats are written with ``repr`` (shortest exact round trip); ``calibration``, when
    given, becomes the ``[NAME.calibration]`` record.
    """
    values = material.as_dict()
    name = values.pop("name")
    head = [f"# {line}" for line in comment.splitlines()]
    return "\n".join([*head, *_toml_table(name, {**values, **(
        {"calibration": calibration} if calibration else {})})]) + "\n"


def load_steel() -> Steel:
    return Steel(**_installed_table()["steel"])
