"""The fault corpus: every case, and its figures by outcome.

``python tests/faults/corpus.py [--subprocess] [NAME ...]`` runs the cases (all, or those
whose name contains a NAME) and prints one line per case and the figures README quotes;
``--subprocess`` runs each in a fresh interpreter with its time limit (for an older
checkout, where a case may hang).  The suite runs the same cases
(``tests/faults/test_corpus.py``, ``test_signals.py``).
"""

from __future__ import annotations

import sys
import tempfile
from collections import Counter
from pathlib import Path

if __name__ == "__main__":  # run as a script: the suite's sys.path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from faults import cases_campaign, cases_inputs, cases_other  # noqa: E402
from faults.harness import OUTCOMES, run_case  # noqa: E402

CASES = cases_inputs.CASES + cases_campaign.CASES + cases_other.CASES


def figures(outcomes: list[str]) -> dict[str, int]:
    counts = Counter(outcomes)
    return {"cases": len(outcomes), **{name: counts.get(name, 0) for name in OUTCOMES}}


def main(argv: list[str]) -> int:
    from pytest import MonkeyPatch

    in_process = "--subprocess" not in argv
    names = [a for a in argv if not a.startswith("--")]
    chosen = [c for c in CASES if not names or any(n in c.name for n in names)]
    outcomes = []
    with tempfile.TemporaryDirectory(prefix="shapematters-corpus-") as tmp:
        for case in chosen:
            with MonkeyPatch.context() as patch:
                outcome, detail = run_case(case, Path(tmp) / case.name, patch, in_process)
            outcomes.append(outcome)
            print(f"{case.name:36s} {outcome:20s} {detail}", flush=True)
    print(figures(outcomes))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
