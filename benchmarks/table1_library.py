"""The default library's Table 1 beside the paper's, and the correlation screen on it.

Reads a descriptor table (``shapematters descriptors data/specimens/*.stl --out
data/descriptors.csv``), scores the seven retained descriptors against the
paper's Table 1 by the criteria of :mod:`shapematters.descriptors.table1`, runs
the |r| > 0.85 screen over all 21 (with and without the paper's priority) and
writes ``benchmarks/results/table1_library.csv`` (the statistics) and
``table1_library.md`` (the printed table, the criteria, the screen's count).

Run: ``python benchmarks/table1_library.py data/descriptors.csv``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

RESULTS = Path(__file__).parent / "results"


def main(table_path: str, library_dir: str | None = None) -> str:
    import pandas as pd

    from shapematters.descriptors import screen, table1
    from shapematters.io import write_text_atomic

    table = pd.read_csv(table_path, index_col="specimen")
    comparison = table1.table1_against_paper(table)
    paper_first = screen(table, 0.85)
    unordered = screen(table, 0.85, priority=[])
    header = ""
    if library_dir:
        manifest = json.loads((Path(library_dir) / "manifest.json").read_text())
        header = (f"Library: preset `{manifest['preset']}`, seed {manifest['seed']}, generator "
                  f"{manifest['generator_version']}, n = {len(table)} (the disk included). ")
    lines = [
        "# The default library's Table 1 beside the paper's", "",
        header + f"Criteria: {comparison.attrs['criteria']}. Written by "
        "`benchmarks/table1_library.py`; statistics in `table1_library.csv`.", "",
        table1.format_table1_against_paper(comparison).to_markdown(index=False), "",
        f"|r| > 0.85 screen over the 21 descriptors: keeps {len(paper_first.retained)} with the "
        f"paper's seven first ({', '.join(paper_first.retained)}); "
        f"{len(unordered.retained)} with no priority. Largest |r| among the seven: "
        f"{_max_offdiagonal(table[list(table1.PAPER_TABLE1)].corr()):.3f}.", ""]
    RESULTS.mkdir(exist_ok=True)
    comparison.to_csv(RESULTS / "table1_library.csv", float_format="%.6g")
    text = "\n".join(lines)
    write_text_atomic(RESULTS / "table1_library.md", text)
    return text


def _max_offdiagonal(corr) -> float:
    import numpy as np

    values = np.abs(corr.to_numpy(dtype=float))
    np.fill_diagonal(values, 0.0)
    return float(values.max())


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("table", help="descriptor CSV of the library")
    parser.add_argument("--library", default=None, help="the library folder (for its manifest)")
    args = parser.parse_args()
    print(main(args.table, args.library))
