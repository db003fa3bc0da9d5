"""DEM campaigns: every (specimen, mode, backend) run of a library, resumable, on Dask.

A campaign directory holds::

    campaign.json                 the configuration (backends, modes, resolution, seed,
                                  the material's values, scenes)
    packings/<specimen>.npz       each specimen packed once, shared by every backend
                                  (<specimen>-r<k>.npz: replicate k, packing seed seed + k)
    runs/<backend>/<mode>/<specimen>.nc   one run file per run (shapematters.cube;
                                  <specimen>-r<k>.nc for replicate k)
    loading.json                  each specimen's point-load geometry (D, A, D_e), keyed by
                                  the SHA-256 of its STL (computed once)
    cube.nc                       every finished run, the descriptor table and the field's
                                  index values (point-load I_s, I_s(50), Hiramatsu-Oka, UCS)

Each run file is written atomically when its run finishes and records its run key
(:mod:`shapematters.runkey`: the values of the packing, material, scene and engine),
so an interrupted campaign rerun with the same configuration skips every finished
run and loses nothing.  A run file whose key is not the one the configuration gives
(another engine version, a packing redone because its STL changed) is recomputed,
with a note (:attr:`Campaign.notes`).  A changed configuration (another material
value, resolution, seed or scene option) is refused rather than mixed with old runs.
Each packing records the SHA-256 of the STL it was made from: a specimen whose STL
changed is packed again, so its runs get new keys and are redone.

Faults a rerun repairs, each with a note: a packing or run file that cannot be read
(cut short by a kill, a full disk) is made again; the temporary files of writes that
were killed are removed.  Faults it refuses, in one line and before anything is written
(:meth:`Campaign.check`): an output folder it cannot write, another configuration, a
backend that is not installed, a missing specimen or a mesh that is not a closed solid,
and a descriptor table that does not cover the library (:func:`read_descriptor_table`).

A campaign directory is guarded by a lock file (``campaign.lock``, an exclusive
``flock`` held while a process packs, runs or gathers; it goes when that process ends,
however it ends): a second process on the same directory is refused instead of running
the same work twice.

Runs execute through :func:`shapematters.pipelines.execution.execute` (Dask
``LocalCluster``, SLURM or serial, longest runs first).
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import json
import os
from collections.abc import Callable, Iterator
from pathlib import Path

from shapematters.data import DEFAULT_MATERIAL, DEFAULT_REPLICATES
from shapematters.errors import EngineNotInstalled, InputError
from shapematters.io import ATOMIC_TEMPORARY, check_output_folder, write_text_atomic
from shapematters.pipelines.execution import SCHEDULERS, RunTask, execute, slurm_cluster

__all__ = ["SCHEDULERS", "Campaign", "CampaignConfig", "read_descriptor_table",
           "slurm_cluster"]

#: The lock file of a campaign directory (see the module docstring).
LOCK_NAME = "campaign.lock"


@dataclasses.dataclass(frozen=True)
class CampaignConfig:
    """What a campaign runs.  Everything that changes a number is in here.

    ``material`` is a name or a TOML file (:func:`~shapematters.backends.material.
    load_material`, looked up first in the folders of ``material_search``); the
    campaign is identified by the material's *values* (``material_values``), so a
    material edited under the same name is a different campaign.
    """

    specimen_dir: str
    backends: tuple[str, ...] = ("numba",)
    modes: tuple[str, ...] = ("static", "dynamic")
    specimens: tuple[str, ...] | None = None  # None: every specimen of the library
    particles_across: float = 12.0
    seed: int = 0
    #: Packings per specimen (replicates): replicate k is packed with seed ``seed + k``.
    replicates: int = DEFAULT_REPLICATES
    material: str = DEFAULT_MATERIAL
    material_search: tuple[str, ...] = ()
    static_options: tuple[tuple[str, object], ...] = ()
    dynamic_options: tuple[tuple[str, object], ...] = ()
    #: The packer that made (or will make) ``packings/``: a campaign packed by another
    #: packer version is refused instead of mixing packings.
    packing: str = dataclasses.field(default_factory=lambda: _packing_version())

    def __post_init__(self) -> None:
        from shapematters.backends import registry

        known = registry()
        unknown = [b for b in self.backends if b not in known]
        if unknown:
            raise InputError(f"unknown backend(s) {', '.join(unknown)}; "
                             f"known: {', '.join(known)}")
        bad = [m for m in self.modes if m not in ("static", "dynamic")]
        if bad:
            raise InputError(f"unknown mode(s) {', '.join(bad)}; use static and/or dynamic")
        if not self.particles_across > 0:
            raise InputError("particles_across must be > 0")
        if not (isinstance(self.seed, int) and self.seed >= 0):
            raise InputError(f"the seed must be a non-negative integer, got {self.seed!r}")
        if not (isinstance(self.replicates, int) and self.replicates >= 1):
            raise InputError(f"replicates must be an integer >= 1 (packing seeds per "
                             f"specimen), got {self.replicates!r}")

    def load_material(self):
        from shapematters.backends.material import load_material

        return load_material(self.material, search=self.material_search)

    def options(self, mode: str) -> dict:
        return dict(self.static_options if mode == "static" else self.dynamic_options)

    def as_dict(self) -> dict:
        """The configuration as stored in ``campaign.json``, material values included."""
        from shapematters.runkey import material_values

        record = json.loads(json.dumps(dataclasses.asdict(self)))
        record.pop("material_search")
        record["material_values"] = material_values(self.load_material())
        return record


def _packing_version() -> str:
    from shapematters.backends.packing import PACKING_ALGORITHM, PACKING_VERSION

    return f"{PACKING_ALGORITHM} {PACKING_VERSION}"


class Campaign:
    """A resumable campaign in ``directory`` (see the module docstring)."""

    #: Configuration fields that may change between reruns of one campaign directory.
    FREE_FIELDS = ("specimens", "backends", "modes", "material", "replicates")

    def __init__(self, directory: str | os.PathLike, config: CampaignConfig) -> None:
        self.directory = Path(directory)
        self.config = config
        self.material = config.load_material()
        #: What a rerun found and did about it (a recomputed run, ...), one line each.
        self.notes: list[str] = []
        self._lock_depth = 0

    # ------------------------------------------------------------------ layout
    @property
    def cube_path(self) -> Path:
        return self.directory / "cube.nc"

    def packing_path(self, specimen: str, replicate: int = 0) -> Path:
        return self.directory / "packings" / f"{specimen}{_suffix(replicate)}.npz"

    def run_path(self, specimen: str, mode: str, backend: str, replicate: int = 0) -> Path:
        return self.directory / "runs" / backend / mode / f"{specimen}{_suffix(replicate)}.nc"

    @property
    def replicates(self) -> range:
        return range(self.config.replicates)

    def library(self, subset: bool = True) -> dict[str, Path]:
        """Specimen name -> mesh path (``descriptors.library.list_specimens``).

        ``subset=False``: every specimen of the library, not only the configured subset.
        """
        from shapematters.descriptors.library import list_specimens

        names = self.config.specimens if subset else None
        return {name: entry.path for name, entry in
                list_specimens(self.config.specimen_dir, names).items()}

    # ------------------------------------------------------------------ guard
    @contextlib.contextmanager
    def locked(self) -> Iterator[None]:
        """Hold the directory's lock for the block (re-entrant); refuse if another has it.

        The lock file is removed on release, and a directory this call made is removed
        again when the block leaves it empty (a refused command writes nothing).
        """
        if self._lock_depth:
            self._lock_depth += 1
            try:
                yield
            finally:
                self._lock_depth -= 1
            return
        check_output_folder(self.directory)
        made = not self.directory.exists()
        self.directory.mkdir(parents=True, exist_ok=True)
        path = self.directory / LOCK_NAME
        while True:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.read(fd, 64).decode(errors="replace").strip() or "unknown"
                os.close(fd)
                raise InputError(f"{self.directory} is in use by another shapematters process "
                                 f"(pid {holder}); wait for it to finish or use another "
                                 "--out") from None
            try:  # the holder that just let go removes the file: lock the file that is there
                if os.stat(path).st_ino == os.fstat(fd).st_ino:
                    break
            except FileNotFoundError:
                pass
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._lock_depth = 1
        try:
            yield
        finally:
            self._lock_depth = 0
            with contextlib.suppress(FileNotFoundError):
                os.unlink(path)
            os.close(fd)
            if made:
                with contextlib.suppress(OSError):
                    self.directory.rmdir()  # only if empty

    def check(self) -> None:
        """Every refusal that needs no work, before anything is written.

        The output folder, the configuration against ``campaign.json``, the backends
        being installed here, and the library listing (every configured specimen).
        """
        check_output_folder(self.directory)
        self._check_config(write=False)
        from shapematters.backends import load_class

        for name in self.config.backends:
            check = getattr(load_class(name), "availability", None)
            ok, reason = check() if check else (True, "")
            if not ok:
                raise EngineNotInstalled(f"backend {name!r} is not usable: {reason}")
        self.library()

    def _remove_leftovers(self) -> None:
        """Remove the temporary files of atomic writes that a killed process left."""
        left = [p for p in self.directory.rglob(".*") if p.is_file()
                and ATOMIC_TEMPORARY.match(p.name) and p.name != LOCK_NAME]
        for path in left:
            path.unlink()
        if left:
            self.notes.append(f"removed {len(left)} temporary file(s) left by an interrupted "
                              f"write ({', '.join(str(p) for p in left[:3])})")

    # ------------------------------------------------------------------ stages
    def _has_work(self) -> bool:
        return any(self.directory.glob("packings/*.npz")) or \
            any(self.directory.glob("runs/*/*/*.nc"))

    def _check_config(self, write: bool = True) -> None:
        """Refuse a directory holding another configuration; with ``write``, record ours.

        A ``campaign.json`` beside no packing and no run file (a configuration that was
        refused later) holds nothing to mix with, and is replaced.
        """
        path = self.directory / "campaign.json"
        mine = self.config.as_dict()
        if path.exists():
            try:
                theirs = json.loads(path.read_text())
                if not isinstance(theirs, dict):
                    raise ValueError
            except (ValueError, UnicodeDecodeError):
                raise InputError(f"{path} is not a campaign file (corrupt?); delete it to "
                                 "start the campaign afresh (run files are kept)") from None
            differ = sorted(k for k in set(theirs) | set(mine)
                            if k not in self.FREE_FIELDS and theirs.get(k) != mine.get(k))
            if differ and self._has_work():
                what = ", ".join(f"{k}: {theirs.get(k)!r} there, {mine.get(k)!r} now"
                                 for k in differ)
                raise InputError(
                    f"{self.directory} holds a campaign with another configuration ({what}); "
                    "use a new --out directory (or delete it) instead of mixing runs")
            if not differ:
                return
        if write:
            write_text_atomic(path, json.dumps(mine, indent=2, sort_keys=True) + "\n")

    def _load_packing(self, name: str, replicate: int = 0):
        """The stored packing of ``name`` (one replicate), or None when there is none or it
        cannot be read."""
        from shapematters.backends import Specimen

        path = self.packing_path(name, replicate)
        if not path.exists():
            return None
        try:
            return Specimen.load(path)
        except InputError:
            self.notes.append(f"{path}: unreadable (corrupt or cut short); packed again")
            return None

    def pack(self, progress: bool | None = None) -> dict[str, Path]:
        """Pack every specimen once (cached in ``packings/``).

        Every check comes first (:meth:`check`, each mesh to pack read and validated),
        so a refused campaign writes nothing.
        """
        from shapematters.backends import Specimen
        from shapematters.descriptors import load_mesh
        from shapematters.io import sha256_file
        from shapematters.progress import progress as bar

        self.check()
        with self.locked():
            self._check_config(write=False)  # another process may have started meanwhile
            out, todo = {}, {}
            for name, stl in self.library().items():
                source = sha256_file(stl)
                for k in self.replicates:
                    stored = self._load_packing(name, k)
                    # a packing records the STL it was made from; one made from an older
                    # version of the specimen is redone (packings imported without a record
                    # are kept)
                    if stored is not None and \
                            stored.packing_info.get("source_sha256") in (None, source):
                        out[(name, k)] = self.packing_path(name, k)
                        continue
                    todo[(name, k)] = (stl, source)
            for stl, _ in dict.fromkeys(todo.values()):
                load_mesh(stl)  # a mesh that is not a closed solid: one line now, nothing written
            self._check_config(write=True)
            self._remove_leftovers()
            for (name, k), (stl, source) in bar(todo.items(), desc="packing", total=len(todo),
                                                enabled=progress):
                specimen = Specimen.from_mesh(stl, particles_across=self.config.particles_across,
                                              seed=self.config.seed + k, name=name, rest=False)
                specimen.packing_info["source_sha256"] = source
                specimen.save(self.packing_path(name, k))
                out[(name, k)] = self.packing_path(name, k)
        return out

    def _engines(self, names) -> dict:
        from shapematters import backends

        return {name: backends.get(name, material=self.material, seed=self.config.seed)
                for name in names}

    def _stored_run(self, path: Path):
        """The Result in run file ``path`` and its run key, or (None, None) if unreadable."""
        from shapematters import cube

        try:
            result = cube.read_run(path)
        except (InputError, KeyError, ValueError, TypeError):  # cut short, or not ours
            return None, None
        return result, result.provenance.get("run_key")

    def tasks(self) -> list[RunTask]:
        """Every run of the campaign that has no readable run file with its key yet."""
        from shapematters.backends import spec

        self._check_config(write=False)
        specimens = {(name, k): packing for name in self.library() for k in self.replicates
                     if (packing := self._load_packing(name, k)) is not None}
        engines = self._engines(self.config.backends)
        todo = []
        for backend, engine in engines.items():
            for mode in self.config.modes:
                options = self.config.options(mode)
                for (name, k), specimen in specimens.items():
                    key = engine.run_key(specimen, mode, **options)
                    path = self.run_path(name, mode, backend, k)
                    if path.exists():
                        result, stored = self._stored_run(path)
                        if result is None:
                            self.notes.append(f"{path}: unreadable (corrupt or cut short); "
                                              "recomputed")
                        elif stored == key:
                            continue
                        else:
                            self.notes.append(f"{path}: made with other values (another "
                                              "engine version or packing); recomputed")
                    cost = specimen.n_particles ** (4.0 / 3.0) * (3.0 if mode == "static"
                                                                  else 1.0)
                    seed = self.config.seed + k
                    todo.append(RunTask(name, mode, backend, spec(backend),
                                        str(self.packing_path(name, k)), str(path), key,
                                        self.material, seed, options, cost,
                                        tags=(("replicate", k), ("packing_seed", seed))))
        return todo

    def run(self, scheduler: str = "local", n_workers: int | None = None,
            progress: bool | None = None, slurm_options: dict | None = None,
            on_done: Callable[[str], None] | None = None,
            tasks: list[RunTask] | None = None) -> list[str]:
        """Pack, then execute every missing run (or ``tasks``); returns the run files written."""
        if scheduler not in SCHEDULERS:
            raise InputError(f"unknown scheduler {scheduler!r}; use one of {', '.join(SCHEDULERS)}")
        with self.locked():
            if tasks is None:
                self.pack(progress=progress)
                tasks = self.tasks()
            return execute(tasks, scheduler=scheduler, n_workers=n_workers,
                           progress=progress, slurm_options=slurm_options, on_done=on_done)

    def results(self) -> list:
        """Every finished run of this configuration: all specimens and backends on disk.

        A campaign rerun on a subset of the library keeps the other specimens' runs in
        the cube; a run file whose key the configuration would not give, or that cannot
        be read, is left out (:meth:`tasks` recomputes it).
        """
        from shapematters import backends

        known = backends.registry()
        found = sorted(p for p in self.directory.glob("runs/*/*/*.nc")
                       if not p.name.startswith(".") and p.parts[-3] in known
                       and p.parts[-2] in ("static", "dynamic"))
        engines = self._engines(sorted({p.parts[-3] for p in found}))
        packings: dict[tuple[str, int], object] = {}
        out = []
        names = set(self.library(subset=False))
        for path in found:
            backend, mode = path.parts[-3], path.parts[-2]
            name, k = _split_replicate(path.stem, names)
            if (name, k) not in packings:
                packings[(name, k)] = self._load_packing(name, k)
            if packings[(name, k)] is None:
                continue
            result, stored = self._stored_run(path)
            key = engines[backend].run_key(packings[(name, k)], mode,
                                           **self.config.options(mode))
            if result is not None and stored == key:
                out.append(result)
        return out

    def descriptor_table(self, path: str | os.PathLike):
        """(table, units) of a descriptor table checked against this library (one line if not).

        Every specimen of the library needs its row; rows of other specimens are left
        out of the cube, with a note.
        """
        table, units = read_descriptor_table(path)
        library = list(self.library(subset=False))
        missing = [name for name in library if name not in table.index]
        if missing:
            raise InputError(f"descriptor table {path} lacks the specimen(s) "
                             f"{', '.join(missing[:6])}{' ...' if len(missing) > 6 else ''} of "
                             f"{self.config.specimen_dir}; recompute it with `shapematters "
                             f"descriptors {self.config.specimen_dir}/*.stl --out {path}`")
        extra = [name for name in table.index if name not in library]
        if extra:
            self.notes.append(f"descriptor table {path}: rows {', '.join(extra[:6])} are not "
                              f"specimens of {self.config.specimen_dir}; left out of the cube")
        return table.loc[library], units

    def build_cube(self, descriptors_csv: str | os.PathLike | None = None) -> Path:
        """Gather the finished runs (and the descriptor table) into ``cube.nc``."""
        from shapematters import cube
        from shapematters.descriptors.library import list_specimens

        with self.locked():
            descriptors, units = (None, None)
            if descriptors_csv is not None:
                descriptors, units = self.descriptor_table(descriptors_csv)
            kinds = {name: entry.kind for name, entry in
                     list_specimens(self.config.specimen_dir).items()}
            data = cube.build_cube(self.results(), descriptors, units, specimen_kinds=kinds,
                                   loading=self.loading_geometry())
            data.attrs["campaign_json"] = json.dumps(self.config.as_dict(), sort_keys=True)
            data.attrs["material"] = self.material.name
            return cube.write_cube(self.cube_path, data)


    def loading_geometry(self):
        """Each library specimen's point-load geometry (rows: specimens), as resting in its
        STL; computed once per STL version and kept in ``loading.json``."""
        import pandas as pd

        from shapematters.descriptors import load_mesh
        from shapematters.descriptors.pointload import loading_geometry
        from shapematters.io import sha256_file

        path = self.directory / "loading.json"
        stored = {}
        if path.exists():
            try:
                stored = json.loads(path.read_text())
                if not isinstance(stored, dict):
                    raise ValueError
            except (ValueError, UnicodeDecodeError):  # cut short by a kill: computed again
                stored = {}
                self.notes.append(f"{path}: unreadable (corrupt or cut short); computed again")
        rows, changed = {}, False
        for name, stl in self.library(subset=False).items():
            source = sha256_file(stl)
            record = stored.get(name)
            if record is None or record.get("source_sha256") != source:
                geometry = loading_geometry(load_mesh(stl))
                record = {"source_sha256": source, **geometry.as_dict()}
                changed = True
            rows[name] = record
        if changed:
            write_text_atomic(path, json.dumps(rows, indent=1, sort_keys=True) + "\n")
        return pd.DataFrame.from_dict(rows, orient="index").drop(columns="source_sha256")


def _suffix(replicate: int) -> str:
    """File-name suffix of a replicate: none for the first (campaigns of one seed keep their
    names), ``-r<k>`` for the others."""
    return f"-r{replicate}" if replicate else ""


def _split_replicate(stem: str, names: set[str]) -> tuple[str, int]:
    """(specimen, replicate) of a run or packing file's stem."""
    if stem in names:
        return stem, 0
    base, sep, k = stem.rpartition("-r")
    if sep and k.isdigit() and base in names:
        return base, int(k)
    return stem, 0


def read_descriptor_table(path: str | os.PathLike):
    """(table indexed by specimen, units dict) from a ``shapematters descriptors`` CSV.

    Refused in one line: a missing or unreadable file, a table without numeric
    descriptor columns (a semicolon-separated file reads as one column), repeated
    specimen names, and a table that is not the one its sidecar ``.units.json``
    describes (its SHA-256, or its specimens, differ: a table cut short or replaced).
    """
    import pandas as pd

    from shapematters.io import sha256_file

    path = Path(path)
    if not path.is_file():
        raise InputError(f"descriptor table {path} not found; make it with `shapematters "
                         f"descriptors data/specimens/*.stl --out {path}`")
    try:
        table = pd.read_csv(path, index_col=0)
    except (ValueError, UnicodeDecodeError, pd.errors.ParserError) as err:
        raise InputError(f"cannot read descriptor table {path}: {str(err).splitlines()[0]}; "
                         "write it with `shapematters descriptors`") from None
    fix = "make it with `shapematters descriptors`"
    if table.shape[1] == 0 or table.empty:
        raise InputError(f"descriptor table {path} has no descriptor columns or no rows (is "
                         f"it comma-separated, as `shapematters descriptors` writes?); {fix}")
    text = [c for c in table.columns if not pd.api.types.is_numeric_dtype(table[c])]
    if text:
        raise InputError(f"descriptor table {path}: column {text[0]!r} is not numeric (is the "
                         f"file comma-separated, with a '.' decimal point?); {fix}")
    table.index = table.index.astype(str)
    repeated = sorted(set(table.index[table.index.duplicated()]))
    if repeated:
        raise InputError(f"descriptor table {path} has specimen(s) {', '.join(repeated)} twice; "
                         f"{fix}")
    units: dict[str, str] = {}
    sidecar = path.with_name(path.name + ".units.json")
    if sidecar.exists():  # written by `shapematters descriptors`
        try:
            record = json.loads(sidecar.read_text())
        except (ValueError, UnicodeDecodeError):
            raise InputError(f"{sidecar} is not a descriptor-table sidecar (corrupt?); "
                             f"{fix}") from None
        units = record.get("units", {})
        recorded = record.get("table_sha256")
        names = sorted(record.get("specimens", {}))
        if (recorded is not None and recorded != sha256_file(path)) or \
                (recorded is None and names and names != sorted(table.index)):
            raise InputError(f"descriptor table {path} is not the table its sidecar {sidecar.name} "
                             f"describes (cut short or replaced?); {fix}")
    return table, units
