"""The specimen library: 18 normalised, resting rocks and the Brazilian disk.

:func:`build_library` writes ``rock_001.stl`` ... ``rock_NNN.stl`` (procedural
rocks from :mod:`shapematters.descriptors.generator`), ``rock_{N+1}.stl`` (the
reference Brazilian disk) and ``manifest.json`` to a folder, every file
atomically.  Lengths are mm; the loading axis is z (platens are the planes
z = 0 and z = h0).  Each rock is

1. drawn from its design point (:func:`design`) and seed, checked, redrawn if
   rejected (:func:`~shapematters.descriptors.generator.generate_valid_rock`);
2. **normalised** (:func:`normalise`): the exact minimum bounding sphere of
   its hull vertices (MiniballCpp, Gaertner's exact Welzl-type algorithm)
   moved to the origin and scaled to a radius of ``TARGET_RADIUS_MM`` = 10 mm,
   as the paper does;
3. **rested** (:func:`rest`): turned into its most stable orientation on a
   horizontal plane, the criterion being :data:`POSE_CRITERION` (highest
   quasi-static probability of ``trimesh.poses.compute_stable_poses``: the
   probability that the rock, dropped in a uniformly random orientation,
   topples onto that hull facet), then placed on z = 0 with its centre of mass
   on the z axis.  ``h0_mm``, the initial platen separation of a static test,
   is the height of the resting rock.

The reference disk (:func:`reference_disk`, D = 20 mm, H = 10 mm) keeps its
size (its own miniball radius is sqrt(10^2 + 5^2) = 11.18 mm) and stands on
its rim with its axis horizontal along x, so platen loading is a Brazilian
test with h0 = D = 20 mm; lying flat it would be a compression test.

The manifest records for every specimen the seed, generator version and
parameters, the rejected draws, the normalisation centre and scale, the pose
transform, probability and criterion, ``h0_mm`` and the STL's sha256; it has no
timestamps, so the same seed and parameters give the same bytes for every
file.  A rebuild keeps any STL whose recipe and checksum match the manifest
(resumable after an interruption); :func:`load_library` verifies checksums.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from shapematters.descriptors import generator
from shapematters.descriptors.design import (  # noqa: F401 - part of this module's API
    DESIGN_ANCHORS,
    L18,
    SMOOTH_ROCK,
    design,
)
from shapematters.descriptors.poses import (  # noqa: F401 - part of this module's API
    POSE_CRITERION,
    TARGET_RADIUS_MM,
    normalise,
    rest,
    stable_poses,
)
from shapematters.descriptors.table1 import PAPER_TABLE1
from shapematters.errors import InputError
from shapematters.io import atomic_path, sha256_file, write_text_atomic

if TYPE_CHECKING:  # pragma: no cover
    import pandas

#: Seed of the default library (the one whose ranges README reports).  Chosen
#: among the four tried (7, 11, 12, 2026; generator 1.1) as the one whose
#: library covers SA/V, Zingg c/a, I3/I1 and concavity depth of the paper's
#: Table 1 best; the others cover I3/I1, SA/V and c/a too but reach
#: concavity depths of only 5.5-5.7 mm (paper 5.83).
LIBRARY_SEED = 7
#: Number of irregular rocks in the paper's library.
LIBRARY_SIZE = 18
#: Preset of the default library.
LIBRARY_PRESET = "paper"

#: Reference Brazilian disk (mm) and the sides of its polygonal cross-section.
DISK_DIAMETER_MM = 20.0
DISK_HEIGHT_MM = 10.0
DISK_SIDES = 128

MANIFEST_NAME = "manifest.json"
MANIFEST_SCHEMA = "shapematters.specimen-library/1"

DISK_POSE_CRITERION = (
    "Brazilian reference: stands on its rim, axis horizontal along x, platens touch "
    "the flats at z = 0 and z = D"
)

#: The paper's Table 1 ranges (n = 19), as printed: descriptor key -> (min, max, unit)
#: (from :data:`~shapematters.descriptors.table1.PAPER_TABLE1`).
PAPER_RANGES = {key: (row.low, row.high, row.unit) for key, row in PAPER_TABLE1.items()}

def rock_seed(library_seed: int, index: int) -> int:
    """Seed of rock ``index`` (1-based) of a library; the design uses index 0."""
    return generator.derive_seed(library_seed, index)


# --------------------------------------------------------------------------- #
# Normalisation, pose, disk
# --------------------------------------------------------------------------- #


def reference_disk(diameter_mm: float = DISK_DIAMETER_MM, height_mm: float = DISK_HEIGHT_MM,
                   sides: int = DISK_SIDES):
    """The Brazilian disk standing on its rim, axis along x, on z = 0.

    A right prism over a regular ``sides``-gon *circumscribed* about the circle
    of diameter ``D`` (apothem ``D/2``), with a flat at the bottom and one at
    the top (``sides`` a multiple of 4), so the platens at z = 0 and z = D touch
    flats and h0 = D exactly.  Then SA/V = 2/H + 4/D exactly (0.400 mm^-1 for
    D20 x H10), the same as the circular disk's, and the miniball radius is
    ``sqrt((D/2 / cos(pi/sides))^2 + (H/2)^2)`` (11.183 mm for 128 sides,
    against 11.180 for the circle).  Caps are fans around their centres.
    """
    import trimesh

    if sides % 4:
        raise InputError(f"disk sides must be a multiple of 4, got {sides}")
    circumradius = 0.5 * diameter_mm / np.cos(np.pi / sides)
    angles = -0.5 * np.pi + np.pi / sides + 2.0 * np.pi * np.arange(sides) / sides
    ring_y = circumradius * np.cos(angles)
    ring_z = circumradius * np.sin(angles) + 0.5 * diameter_mm
    half = 0.5 * height_mm
    vertices = np.concatenate([
        np.column_stack([np.full(sides, -half), ring_y, ring_z]),
        np.column_stack([np.full(sides, half), ring_y, ring_z]),
        [[-half, 0.0, 0.5 * diameter_mm], [half, 0.0, 0.5 * diameter_mm]],
    ])
    i = np.arange(sides)
    j = (i + 1) % sides
    low, high = i, i + sides
    low_next, high_next = j, j + sides
    centre_low, centre_high = 2 * sides, 2 * sides + 1
    # Ring angles increase counter-clockwise seen from +x, so these windings
    # give outward normals (checked: positive volume).
    faces = np.concatenate([
        np.column_stack([low, low_next, high_next]),
        np.column_stack([low, high_next, high]),
        np.column_stack([np.full(sides, centre_high), high, high_next]),
        np.column_stack([np.full(sides, centre_low), low_next, low]),
    ])
    mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
    if not mesh.volume > 0:  # pragma: no cover - construction invariant
        raise AssertionError("reference disk is wound inward")
    return mesh


# --------------------------------------------------------------------------- #
# STL output
# --------------------------------------------------------------------------- #


def stl_bytes(mesh, name: str) -> bytes:
    """Binary STL of ``mesh`` with a fixed header (no timestamp): deterministic bytes.

    The header never starts with ``solid`` (some readers would take the file
    for ASCII STL).
    """
    header = f"shapematters {name} binary STL, units mm".encode("ascii")[:80].ljust(80, b" ")
    triangles = np.asarray(mesh.vertices, dtype=float)[np.asarray(mesh.faces)]
    normals = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = normals / np.where(length > 0, length, 1.0)
    record = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attr", "<u2")])
    data = np.zeros(len(triangles), dtype=record)
    data["normal"] = normals
    data["vertices"] = triangles
    return header + np.uint32(len(triangles)).tobytes() + data.tobytes()


def write_stl(mesh, path: str | os.PathLike, name: str) -> str:
    """Write ``mesh`` atomically as binary STL; return the file's sha256."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(stl_bytes(mesh, name))
    return sha256_file(path)


# --------------------------------------------------------------------------- #
# Building and loading
# --------------------------------------------------------------------------- #


@dataclass(frozen=True)
class Manifest:
    """A specimen library: its folder and the parsed ``manifest.json``.

    ``data`` holds the library-level fields (``seed``, ``preset``, ``design``,
    ...) and ``data["specimens"]`` one record per specimen in order; see the
    module docstring for what each records.
    """

    directory: Path
    data: dict
    #: Names generated by the :func:`build_library` call that returned this
    #: (the rest were reused); empty when loaded.  Not stored in the JSON.
    generated: tuple[str, ...] = ()
    #: Stale STL files of a previous build that this build removed.
    removed: tuple[str, ...] = ()

    @property
    def specimens(self) -> list[dict]:
        return self.data["specimens"]

    @property
    def names(self) -> list[str]:
        return [s["name"] for s in self.specimens]

    def paths(self) -> list[Path]:
        return [self.directory / s["file"] for s in self.specimens]

    def h0_mm(self) -> dict[str, float]:
        return {s["name"]: s["h0_mm"] for s in self.specimens}


def _rock_recipe(library_seed: int, index: int, u: np.ndarray, preset) -> dict:
    params = preset.params_at(u, np.random.default_rng(generator.derive_seed(library_seed,
                                                                            index, 1)))
    return {
        "generator_version": generator.GENERATOR_VERSION,
        "requested_seed": rock_seed(library_seed, index),
        "design_point": [float(x) for x in u],
        "params": params.to_dict(),
    }


def _build_rock(name: str, recipe: dict) -> tuple[dict, object]:
    params = generator.RockParams(**recipe["params"])
    rock = generator.generate_valid_rock(params, recipe["requested_seed"])
    normalised, centre, scale = normalise(rock.mesh)
    rested, transform, probability = rest(normalised)
    record = {
        "name": name,
        "kind": "rock",
        **recipe,
        "seed": rock.seed,
        "attempt": rock.attempt,
        "rejected": [{"seed": s, "reason": r} for s, r in rock.rejected],
        "normalisation": {
            "method": "exact minimum bounding sphere of the hull vertices (MiniballCpp)",
            "centre_mm": [float(x) for x in centre],
            "scale": scale,
            "radius_mm": TARGET_RADIUS_MM,
        },
        "pose": {
            "criterion": POSE_CRITERION,
            "probability": probability,
            "transform": transform.tolist(),
        },
    }
    return record, rested


def _build_disk(name: str) -> tuple[dict, object]:
    from shapematters.descriptors.geometry import minimum_bounding_sphere

    disk = reference_disk()
    centre, radius = minimum_bounding_sphere(np.asarray(disk.vertices))
    record = {
        "name": name,
        "kind": "brazilian_disk",
        "generator_version": generator.GENERATOR_VERSION,
        "disk": {"diameter_mm": DISK_DIAMETER_MM, "height_mm": DISK_HEIGHT_MM,
                 "sides": DISK_SIDES, "polygon": "circumscribed (apothem D/2)",
                 "axis": "x"},
        "normalisation": {
            "method": "none: the reference disk keeps its size",
            "centre_mm": [float(x) for x in centre],
            "scale": 1.0,
            "radius_mm": float(radius),
        },
        "pose": {"criterion": DISK_POSE_CRITERION, "probability": None,
                 "transform": np.eye(4).tolist()},
    }
    return record, disk


def _finish_record(record: dict, mesh, path: Path) -> dict:
    sha = write_stl(mesh, path, record["name"])
    z = np.asarray(mesh.vertices)[:, 2]
    return {
        **record,
        "file": path.name,
        "sha256": sha,
        "faces": int(len(mesh.faces)),
        "volume_mm3": float(mesh.volume),
        "area_mm2": float(mesh.area),
        "h0_mm": float(z.max() - z.min()),
        "centre_of_mass_mm": [float(x) for x in mesh.center_mass],
    }


def _previous_records(out_dir: Path) -> dict[str, dict]:
    path = out_dir / MANIFEST_NAME
    if not path.exists():
        return {}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        return {s["name"]: s for s in data["specimens"]}
    except (ValueError, KeyError, TypeError):
        return {}  # unreadable manifest: rebuild everything


def _written_here(records: dict[str, dict], path: Path) -> bool:
    """True when ``path`` is a file this library wrote, unchanged (manifest name and sha256)."""
    return any(r.get("file") == path.name and r.get("sha256") == sha256_file(path)
               for r in records.values())


def _refuse_foreign_files(out: Path, names: list[str], records: dict[str, dict]) -> None:
    """Refuse, before anything is written, to build over a file this library did not write."""
    for name in names:
        path = out / f"{name}.stl"
        if path.exists() and not _written_here(records, path):
            raise InputError(f"{path} is not a file of this library (its {MANIFEST_NAME} does not "
                             "list it, or it changed since the library wrote it) and is never "
                             f"overwritten; move it out of {out} or build the library with "
                             "another --out")


def _reusable(previous: dict | None, recipe: dict, out_dir: Path) -> bool:
    if previous is None or any(previous.get(k) != v for k, v in recipe.items()):
        return False
    path = out_dir / previous.get("file", "")
    return path.is_file() and sha256_file(path) == previous.get("sha256")


def build_library(out_dir: str | os.PathLike = "data/specimens", n: int = LIBRARY_SIZE,
                  seed: int = LIBRARY_SEED, preset: str = LIBRARY_PRESET, disk: bool = True,
                  force: bool = False, progress: bool | None = None) -> Manifest:
    """Build (or resume) a specimen library in ``out_dir``; return its :class:`Manifest`.

    Parameters
    ----------
    out_dir : path
        Output folder (created).  Files: ``rock_001.stl`` ... and ``manifest.json``.
    n : int
        Number of irregular rocks (18 in the paper).
    seed : int
        Library seed: fixes the design and every rock's seed.
    preset : str
        A name in :data:`~shapematters.descriptors.generator.PRESETS`.
    disk : bool
        Append the reference Brazilian disk as specimen ``n + 1``.
    force : bool
        Regenerate every specimen even when a matching STL exists.
    progress : bool or None
        Progress bar (None: only on a terminal).

    The manifest is rewritten (atomically) after every specimen, so an
    interrupted build resumes where it stopped.
    """
    from shapematters import __version__
    from shapematters.progress import progress as progress_bar

    preset_obj = generator.get_preset(preset)
    if not isinstance(n, int | np.integer) or n < 1 or n > 999:
        raise InputError(f"--n must be an integer in 1..999, got {n!r}")
    if not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"--seed must be a non-negative integer, got {seed!r}")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"output {out} exists and is not a folder; choose another --out")
    out.mkdir(parents=True, exist_ok=True)

    old_records = _previous_records(out)
    names = [f"rock_{i:03d}" for i in range(1, n + 1 + (1 if disk else 0))]
    _refuse_foreign_files(out, names, old_records)  # before any work, so nothing is written
    u, method = design(n, rock_seed(seed, 0))
    previous_files = sorted({r["file"] for r in old_records.values()
                             if re.fullmatch(r"rock_\d{3}\.stl", str(r.get("file", "")))})
    previous = {} if force else old_records
    header = {
        "schema": MANIFEST_SCHEMA,
        "shapematters_version": __version__,
        "generator_version": generator.GENERATOR_VERSION,
        "seed": int(seed),
        "n_rocks": int(n),
        "preset": preset_obj.name,
        "preset_parameters": preset_obj.to_dict(),
        "design": {"method": method, "factors": list(generator.DESIGN_FACTORS)},
        "units": {"length": "mm", "volume": "mm^3", "area": "mm^2"},
        "loading_axis": "z (platens z = 0 and z = h0_mm)",
        "target_radius_mm": TARGET_RADIUS_MM,
    }
    records: list[dict] = []
    generated: list[str] = []
    jobs = [(f"rock_{i:03d}", i) for i in range(1, n + 1)]
    if disk:
        jobs.append((f"rock_{n + 1:03d}", None))
    for name, index in progress_bar(jobs, desc="specimens", enabled=progress):
        path = out / f"{name}.stl"
        if index is None:
            recipe = {"kind": "brazilian_disk", "generator_version": generator.GENERATOR_VERSION,
                      "disk": {"diameter_mm": DISK_DIAMETER_MM, "height_mm": DISK_HEIGHT_MM,
                               "sides": DISK_SIDES, "polygon": "circumscribed (apothem D/2)",
                               "axis": "x"}}
        else:
            recipe = _rock_recipe(seed, index, u[index - 1], preset_obj)
        old = previous.get(name)
        if _reusable(old, recipe, out):
            records.append(old)
        else:
            record, mesh = _build_disk(name) if index is None else _build_rock(name, recipe)
            records.append(_finish_record(record, mesh, path))
            generated.append(name)
        write_text_atomic(out / MANIFEST_NAME,
                          json.dumps({**header, "specimens": records}, indent=2) + "\n")
    # Specimen files of a previous, larger build would be picked up by a glob
    # such as data/specimens/*.stl: remove those the old manifest listed, unchanged
    # (and only those, so no file of the user's is ever touched).
    current = {record["file"] for record in records}
    removed = []
    for old in previous_files:
        if old not in current and (out / old).is_file() and \
                _written_here(old_records, out / old):
            (out / old).unlink()
            removed.append(old)
    return Manifest(out, {**header, "specimens": records}, tuple(generated), tuple(removed))


def load_library(directory: str | os.PathLike = "data/specimens",
                 verify: bool = True) -> Manifest:
    """Read a library's manifest; with ``verify``, check every STL's sha256.

    Raises :class:`~shapematters.errors.InputError` naming the first missing
    or altered file (rebuild with ``shapematters specimens``).
    """
    folder = Path(directory)
    path = folder / MANIFEST_NAME
    if not path.is_file():
        raise InputError(f"no {MANIFEST_NAME} in {folder}; build the library with "
                         f"'shapematters specimens --out {folder}'")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        specimens = data["specimens"]
    except (ValueError, KeyError, TypeError) as err:
        raise InputError(f"{path} is not a specimen manifest ({err}); rebuild it with "
                         f"'shapematters specimens --out {folder} --force'") from None
    manifest = Manifest(folder, data)
    if verify:
        for record in specimens:
            stl = folder / record["file"]
            if not stl.is_file():
                raise InputError(f"{stl} listed in the manifest is missing; rebuild with "
                                 f"'shapematters specimens --out {folder}'")
            if sha256_file(stl) != record["sha256"]:
                raise InputError(f"{stl} does not match its manifest checksum (altered?); "
                                 f"move it out of {folder} (a changed file is never "
                                 f"overwritten) and rebuild with 'shapematters specimens "
                                 f"--out {folder}'")
    return manifest


#: Mesh files a specimen folder without a manifest may hold.
SPECIMEN_SUFFIXES = (".stl", ".ply", ".obj", ".off")
#: The recorded kind of the reference specimen (the Brazilian disk).
REFERENCE_KIND = "brazilian_disk"


@dataclass(frozen=True)
class SpecimenFile:
    """One specimen of a folder: its name, mesh file and recorded kind ("rock", ...)."""

    name: str
    path: Path
    kind: str


def list_specimens(directory: str | os.PathLike,
                   names: Sequence[str] | None = None) -> dict[str, SpecimenFile]:
    """The specimens of a folder, by name: the one way every command lists a library.

    A folder with a ``manifest.json`` (a library made by ``shapematters specimens``) lists
    the manifest's specimens in its order, each with its recorded ``kind``; every listed
    file must exist.  A folder without one (your own scans) lists its visible mesh files
    (:data:`SPECIMEN_SUFFIXES`, name order), with kind ``"unknown"``: hidden files (macOS
    ``._`` files, the temporary names of atomic writes) are never specimens.  ``names``
    selects a subset (refused when one is missing).
    """
    folder = Path(directory)
    if not folder.is_dir():
        raise InputError(f"specimen directory {folder} does not exist; build it with "
                         f"`shapematters specimens --out {folder}`")
    if (folder / MANIFEST_NAME).is_file():
        manifest = load_library(folder, verify=False)
        found = {}
        for record in manifest.specimens:
            path = folder / record["file"]
            if not path.is_file():
                raise InputError(f"{path} listed in the manifest is missing; rebuild with "
                                 f"`shapematters specimens --out {folder}`")
            found[record["name"]] = SpecimenFile(record["name"], path,
                                                 str(record.get("kind", "unknown")))
    else:
        found = {}
        for path in sorted(folder.iterdir()):
            if (path.is_file() and not path.name.startswith(".")
                    and path.suffix.lower() in SPECIMEN_SUFFIXES):
                if path.stem in found:
                    raise InputError(f"two specimens named {path.stem!r} in {folder} "
                                     f"({found[path.stem].path.name} and {path.name}); "
                                     "rename one")
                found[path.stem] = SpecimenFile(path.stem, path, "unknown")
    if not found:
        raise InputError(f"no specimens in {folder} (no manifest.json and no "
                         f"{'/'.join(SPECIMEN_SUFFIXES)} files); build them with "
                         "`shapematters specimens`")
    if names:
        missing = [n for n in names if n not in found]
        if missing:
            raise InputError(f"specimen(s) {', '.join(missing)} not in {folder}; it has "
                             f"{', '.join(found)}")
        found = {n: found[n] for n in names}
    return found


def reference_specimen(specimens: dict[str, SpecimenFile]) -> str | None:
    """The name of the reference Brazilian disk among ``specimens`` (by kind), or None."""
    disks = [s.name for s in specimens.values() if s.kind == REFERENCE_KIND]
    return disks[0] if disks else None


def library_ranges(descriptor_table) -> pandas.DataFrame:
    """The library's min and max of each Table 1 descriptor beside the paper's.

    ``descriptor_table`` has one row per specimen and descriptor keys as
    columns (as ``shapematters descriptors`` writes).  Columns of the result:
    ``unit``, ``paper_min``, ``paper_max``, ``library_min``, ``library_max``,
    ``covers`` (the library's range contains the paper's, to the paper's
    printed precision, half a unit of its last digit).
    """
    import pandas as pd

    rows = []
    for key, (lo, hi, unit) in PAPER_RANGES.items():
        if key not in descriptor_table:
            continue
        values = pd.to_numeric(descriptor_table[key], errors="coerce")
        tolerance = 0.005
        rows.append({
            "descriptor": key, "unit": unit, "paper_min": lo, "paper_max": hi,
            "library_min": float(values.min()), "library_max": float(values.max()),
            "covers": bool(values.min() <= lo + tolerance and values.max() >= hi - tolerance),
        })
    return pd.DataFrame(rows).set_index("descriptor")
