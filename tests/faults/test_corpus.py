"""The fault corpus (``tests/faults/corpus.py``): every case gets a clean answer.

A clean answer is a one-line error naming the problem and the fix (exit 1, or 2 for a
usage error) with nothing written, or, for a fault the program can repair (a corrupt run
file, a truncated packing), the repair and a note; never a traceback, a hang, a partial
output, a silent wrong result or a lost file (``harness.classify``).
"""

import pytest

from faults.corpus import CASES
from faults.harness import run_case


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_fault_gets_a_clean_answer(case, tmp_path, monkeypatch):
    outcome, detail = run_case(case, tmp_path / "case", monkeypatch)
    assert outcome == "clean", detail


def test_readme_states_the_corpus_figures():
    """README's corpus row is this corpus: its case count, every case clean (the test above
    holds each case to that), nothing else."""
    import re
    from pathlib import Path

    from faults.corpus import figures

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    row = re.search(r"^\| (\d+) command lines \|(.*)\|$", readme, flags=re.M)
    assert row, "README has no row of the fault corpus's figures"
    stated = [int(row.group(1)), *(int(c) for c in row.group(2).split("|"))]
    header = readme[:row.start()].rstrip().splitlines()[-2]
    assert header == ("| cases | clean | tracebacks | hangs | partial outputs | silent wrong "
                      "results | data lost | unclear errors |")
    expected = figures(["clean"] * len(CASES))
    assert stated == [expected[k] for k in ("cases", "clean", "traceback", "hang",
                                            "partial output", "silent wrong result",
                                            "data lost", "unclear error")]
