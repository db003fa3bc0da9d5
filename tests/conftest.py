"""Shared fixtures of the suite.

The test folders mirror the package (``tests/descriptors`` for ``descriptors/``,
``tests/backends/bpm`` for ``backends/bpm/``, ``tests/core`` for the bottom layer in
``shapematters/``, ``tests/pipelines`` for ``pipelines/``, ...).  Helper modules shared by
several folders (``toy_backend``, ``needs``, ``_esys_reference``) live in ``tests/`` itself,
which pytest puts on ``sys.path`` (``pythonpath`` in ``pyproject.toml``).
"""

from __future__ import annotations

import subprocess
import textwrap

import pytest

#: A GenGeo packing of the D20 x H10 disk lying on its side (axis along y, loaded along
#: z), radii 0.75-1.5 mm: 386 particles, 859 bonds.  ``seed=False``: GenGeo's own fixed
#: random sequence, so the file is the same on every run.
GENGEO_DISK = textwrap.dedent("""
    import sys
    from gengeo import CylinderVol, InsertGenerator3D, MNTable3D, Vector3
    r_min, r_max = 0.75, 1.5
    volume = CylinderVol(Vector3(0.0, -5.0, 0.0), Vector3(0.0, 1.0, 0.0), 10.0, 10.0)
    table = MNTable3D(Vector3(-10.0 - r_max, -5.0 - r_max, -10.0 - r_max),
                      Vector3(10.0 + r_max, 5.0 + r_max, 10.0 + r_max), 2.5 * r_max, 1)
    InsertGenerator3D(r_min, r_max, 1000, 1000, 1.0e-6, False).generatePacking(
        volume, table, 0, 0)
    table.generateBonds(0, 1.0e-5, 0)
    table.write(sys.argv[1], 1)
""")


@pytest.fixture(scope="session")
def tiny():
    """The contract suite's tiny bonded specimen (``backends.checks.tiny_specimen``)."""
    from shapematters.backends.checks import tiny_specimen

    return tiny_specimen()


def write_gengeo_disk(folder):
    """Run GenGeo (Debian's python3) on :data:`GENGEO_DISK`; returns the ``.geo`` file it
    writes into ``folder``.  The fixture below and ``benchmarks/esys_plain_agreement.py``
    both take the test packing from here."""
    from needs import DEBIAN_PYTHON

    script = folder / "make_disk.py"
    script.write_text(GENGEO_DISK)
    geo = folder / "disk.geo"
    subprocess.run([DEBIAN_PYTHON, str(script), str(geo)], capture_output=True, timeout=600,
                   check=True, cwd=folder)
    return geo


@pytest.fixture(scope="session")
def gengeo_disk(tmp_path_factory):
    """GenGeo's ``.geo`` file of :data:`GENGEO_DISK` (skips without ``python3-gengeo``)."""
    from needs import gengeo_available

    if not gengeo_available():
        pytest.skip("GenGeo (python3-gengeo) not installed")
    return write_gengeo_disk(tmp_path_factory.mktemp("gengeo"))
