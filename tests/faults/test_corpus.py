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
