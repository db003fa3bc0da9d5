"""README's table "The default library against the paper" is the default library's.

The default library (seed 7, preset paper, 19 specimens) is built and described here; each
range README prints is the library's minimum and maximum at README's three decimals, the disk
column is rock_019's value, the paper column is ``library.PAPER_RANGES`` (the code's copy of
the paper's Table 1), and the largest |r| among the seven and the screen's verdict on the
seven (all kept, or the one it drops) are the ones README states.  Slow (the library and its
21 descriptors: about 40 s on an idle core).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from shapematters.descriptors import RETAINED, compute, library, screen

pytestmark = pytest.mark.slow

README = Path(__file__).resolve().parents[2] / "README.md"


def readme_table() -> list[list[str]]:
    """The rows of README's library table, in order: [name, paper, library, disk]."""
    text = README.read_text(encoding="utf-8")
    block = text.split("| descriptor | paper (n = 19) |", 1)[1].split("\n\n", 1)[0]
    rows = [[c.strip() for c in line.strip().strip("|").split("|")]
            for line in block.splitlines()[2:] if line.startswith("|")]
    return rows


def span(cell: str) -> tuple[float, float]:
    lo, hi = cell.split("-")
    return float(lo), float(hi)


@pytest.fixture(scope="module")
def described(tmp_path_factory):
    manifest = library.build_library(tmp_path_factory.mktemp("library") / "default",
                                     progress=False)
    assert len(manifest.specimens) == 19
    return pd.DataFrame({path.stem: compute(path) for path in manifest.paths()}).T


def test_readme_library_table_is_the_default_library(described):
    rows = readme_table()
    assert len(rows) == len(RETAINED) == 7
    for key, (name, paper, ours, disk) in zip(RETAINED, rows, strict=True):
        assert span(paper) == pytest.approx(library.PAPER_RANGES[key][:2], abs=1e-12), name
        values = described[key]
        assert (f"{values.min():.3f}", f"{values.max():.3f}") == tuple(ours.split("-")), name
        assert f"{described.loc['rock_019', key]:.3f}" == disk, name
    seven = described[list(RETAINED)].astype(float)
    r = np.corrcoef(seven.to_numpy().T)
    largest = np.abs(r[np.triu_indices(7, 1)]).max()
    text = " ".join(README.read_text(encoding="utf-8").split())
    stated = re.search(r"The largest \|r\| among the seven is (\d\.\d+)", text).group(1)
    assert f"{largest:.3f}" == stated
    verdict = re.search(r"the \|r\| > 0\.85 screen of the seven (keeps all seven|drops `(\w+)`)",
                        text)
    assert verdict, "README states no verdict of the screen on the seven"
    result = screen(seven, 0.85)
    assert [d.key for d in result.dropped] == ([verdict.group(2)] if verdict.group(2) else [])
    assert result.retained == [key for key in RETAINED if key != verdict.group(2)]
    if not result.dropped:
        assert result.max_retained_abs_r == pytest.approx(largest, rel=1e-12)
