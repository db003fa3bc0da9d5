"""No function of the package is longer than 80 lines; hot kernels are excepted, with a reason.

A function's length runs from its ``def`` line to its last line, docstring included
(``ast``'s ``lineno`` to ``end_lineno``; decorators are not counted).  Every function is
measured, methods and nested functions too, in the folders ``pyproject.toml`` installs and
in ``benchmarks/``.

:data:`ALLOWED` names the functions still over the limit, each with its reason.  The list
can only shrink: a function over the limit that is not on it fails, and so does an entry
whose function is now within the limit or gone, so that a split removes its entry.
"""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MAX_LINES = 80

_NUMBA = "Numba hot kernel: one compiled loop nest, "
_BEING_SPLIT = "being split into named steps (issue 11)"

#: "path::qualified name" -> why it is still over MAX_LINES.
ALLOWED = {
    # --- Numba hot kernels (the rule excepts them); the reason each stays one function
    "backends/bpm/bondlaw.py::brittle_beam": _NUMBA + (
        "one bond's force law as straight-line scalar arithmetic (rotations, the "
        "small-angle series), inlined into the bond loop (inline='always')"),
    "backends/bpm/bondlaw.py::brittle_beam_lanes": _NUMBA + (
        "written branch-free with constant offsets into one buffer so that LLVM "
        "vectorises the lane loop; a call inside it would stop the vectorisation"),
    "backends/bpm/integrator.py::gather_and_integrate": _NUMBA + (
        "a parallel loop that gathers every particle's force and moment and integrates "
        "it in the same pass over memory"),
    "backends/bpm/neighbours.py::build_pairs": _NUMBA + (
        "the cell list and the pair sweep, counted and filled in one compiled pass"),
    "descriptors/_kernels.py::face_flush_boxes": _NUMBA + (
        "per normal, the projected hull (monotone chain) and the rotating-edge box "
        "search in one loop over the normals"),
    "backends/packing/closing.py::_close": _NUMBA + (
        "one Gauss-Seidel sweep over the three kinds of constraint, in place"),
    "backends/packing/relaxation.py::_relax": _NUMBA + (
        "one Gauss-Seidel overlap-removal sweep with its Verlet-list and wall-distance "
        "checks, in place"),
    "backends/packing/meshdistance.py::_signed_distance_point": _NUMBA + (
        "the exact point-mesh distance and its pseudonormal side test, called per "
        "particle from the relaxation sweep"),
    # --- pure Python, being split by other engineers now (issue 11)
    "backends/packing/__init__.py::pack_mesh": _BEING_SPLIT,
    "backends/packing/closing.py::_close_bonds": _BEING_SPLIT,
    "backends/packing/diagnostics.py::_packing_info": _BEING_SPLIT,
    "descriptors/poses.py::stable_poses": _BEING_SPLIT,  # moved out of library.py
    "descriptors/library.py::build_library": _BEING_SPLIT,
    "descriptors/geometry.py::maximum_inscribed_sphere": _BEING_SPLIT,
    "descriptors/screen.py::screen": _BEING_SPLIT,
}


def source_folders() -> list[Path]:
    """The folders the package installs (``tool.setuptools.package-dir``) and benchmarks/."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    folders = {ROOT / folder for folder in config["package-dir"].values()}
    return sorted(folders | {ROOT / "benchmarks"})


def function_lengths(path: Path) -> dict[str, int]:
    """Length in lines of every function in ``path``, by qualified name (Class.method)."""
    lengths: dict[str, int] = {}

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                name = prefix + child.name
                lengths[name] = max(lengths.get(name, 0), child.end_lineno - child.lineno + 1)
                visit(child, name + ".")
            elif isinstance(child, ast.ClassDef):
                visit(child, prefix + child.name + ".")

    visit(ast.parse(path.read_text(), filename=str(path)), "")
    return lengths


def all_lengths() -> dict[str, int]:
    out = {}
    for folder in source_folders():
        for path in sorted(folder.rglob("*.py")):
            relative = path.relative_to(ROOT).as_posix()
            for name, length in function_lengths(path).items():
                out[f"{relative}::{name}"] = length
    return out


def test_the_length_is_measured_from_def_to_the_last_line(tmp_path):
    source = tmp_path / "m.py"
    source.write_text("@decorator\ndef f():\n    '''doc'''\n    return 1\n\n\n"
                      "class C:\n    def g(self):\n        def h():\n            pass\n")
    assert function_lengths(source) == {"f": 3, "C.g": 3, "C.g.h": 2}


def test_no_function_is_over_80_lines_except_the_allowed():
    lengths = all_lengths()
    assert len(lengths) > 500  # the whole package was read
    over = {name: n for name, n in lengths.items() if n > MAX_LINES}
    new = sorted(f"{name} ({over[name]} lines)" for name in set(over) - set(ALLOWED))
    assert not new, (f"function(s) over {MAX_LINES} lines: {', '.join(new)}; split them into "
                     "named steps (a hot kernel may be allowed in ALLOWED, with its reason)")


def test_the_allow_list_only_shrinks():
    lengths = all_lengths()
    stale = sorted(f"{name} ({lengths[name]} lines)" if name in lengths else f"{name} (gone)"
                   for name in ALLOWED if lengths.get(name, 0) <= MAX_LINES)
    assert not stale, (f"within {MAX_LINES} lines now or gone: {', '.join(stale)}; remove "
                       "them from ALLOWED in tests/core/test_function_length.py")
    assert all(reason.strip() for reason in ALLOWED.values())
