"""The paper's report document renders from a results cube and finds what was planted in it."""

import numpy as np
import pandas as pd
import pytest

from shapematters import cube
from shapematters.analysis.synthetic import synthetic_table
from shapematters.backends.result import Result
from shapematters.report.render import render_cube


def shown(markdown: str) -> str:
    """The text as the reader sees it: the markdown's backslash escapes removed (table cells
    and names from the cube are escaped, ``report.display.literal``)."""
    import re

    return re.sub(r"\\([!-/:-@\[-`{-~])", r"\1", markdown)


H0_MM = 10.0


def triangle_result(specimen: str, mode: str, peak_kN: float, stiffness_kN: float) -> Result:
    """A force-strain history rising at K_a to F_f, then softening: outputs known exactly."""
    strain_peak = peak_kN / stiffness_kN
    strain = np.linspace(0.0, 2.0 * strain_peak, 201)
    force = np.where(strain <= strain_peak, stiffness_kN * strain,
                     stiffness_kN * (2.0 * strain_peak - strain))
    n = len(strain)
    history = pd.DataFrame({
        "time_s": strain, "displacement_mm": strain * H0_MM, "strain": strain,
        "force_kN": force, "force_top_kN": force, "force_bottom_kN": force,
        "kinetic_energy_J": np.zeros(n), "stored_energy_J": force * strain,
        "bonds_broken": np.zeros(n, dtype=np.int64)})
    return Result.from_history(specimen=specimen, mode=mode, backend="planted", h0_mm=H0_MM,
                               history=history,
                               quality={"force_imbalance": 0.0, "kinetic_ratio": 0.0},
                               provenance={"backend": "planted", "steps": n, "dt_s": 1.0,
                                           "wall_time_s": 0.0, "n_particles": 100,
                                           "n_bonds": 250})


@pytest.fixture(scope="module")
def planted_cube(tmp_path_factory):
    synthetic = synthetic_table(seed=3)
    table = synthetic.table
    results = [triangle_result(name, mode, row[f"peak_force_kN_{mode}"],
                               row[f"stiffness_kN_{mode}"])
               for name, row in table.iterrows() for mode in ("static", "dynamic")]
    descriptors = table[synthetic.descriptors]
    path = tmp_path_factory.mktemp("cube") / "cube.nc"
    cube.write_cube(path, cube.build_cube(results, descriptors, table.attrs["units"]))
    return path, synthetic


def test_paper_report_renders_from_a_cube(planted_cube, tmp_path):
    import re

    path, synthetic = planted_cube
    # no backend given: the report shows the cube's only one ("planted"); no committed
    # engine runs
    written = render_cube(path, tmp_path / "report", crossval=[], resamples=50)
    assert written["html"].stat().st_size > 50_000  # figures embedded
    assert written["pdf"].read_bytes().startswith(b"%PDF")
    markdown = shown(written["md"].read_text())
    # figures and tables numbered once each, in order, as Quarto numbers them
    for kind in ("Figure", "Table"):
        numbers = [int(n) for n in re.findall(rf"^(?:!\[|: ){kind} (\d+):", markdown, re.M)]
        assert numbers == list(range(1, len(numbers) + 1)) and len(numbers) >= 5, kind
    # the first section: the claims with the paper's value, ours, the interval, a verdict
    assert markdown.index("# The paper, checked") < markdown.index("# Specimens")
    assert "over 50 resamples of specimens and packing seeds" in markdown
    claims = next(line for line in markdown.splitlines() if line.startswith("| claim"))
    assert all(c in claims for c in ("paper", "ours", "95 % interval", "verdict", "reason"))
    assert "the screen keeps 7 of 21 descriptors" in markdown
    assert re.search(r"\| +(reproduced|partly|not reproduced|not testable) +\|", markdown)
    assert "only the planted engine's runs are at hand" in markdown.lower()
    assert "no committed runs" in markdown
    assert "nan" not in re.sub(r"nanmedian|\bnano", "", markdown).lower().split()
    # the numbers in the text are the cube's, not typed: F_f ranges of the planted table
    static = synthetic.table["peak_force_kN_static"]
    assert f"from {static.min():.2f} to {static.max():.2f} kN" in markdown
    # Table 1 carries the descriptors' units from the cube
    assert "| sa_v" in markdown and "mm^-1" in markdown
    # the interval table names each statistic, e.g. the slope of the planted predictor
    assert "slope[sa_v]" in markdown and "adj. R2" in markdown
    # Table 2 recovers the planted structure of F_f (static depends on SA/V only)
    table2 = next(line for line in markdown.splitlines()
                  if "peak_force_kN_static" in line and "|" in line)
    assert "sa_v" in table2


def test_committed_engine_runs_are_tabulated_with_their_rank_agreement(planted_cube):
    from pathlib import Path

    from shapematters.report import artifacts as A
    from shapematters.report import checked as C

    committed = Path(__file__).parents[2] / "data" / "crossval" / "crossval_static.csv"
    A.use(planted_cube[0], crossval=[committed])
    table = C.committed_runs_table()
    assert len(table) == 9 and set(table["engine"]) == {"numba", "esys", "yade"}
    own = table[table["engine"] == "numba"]
    assert own["F_f vs reference (%)"].isna().all()  # the reference has no difference
    esys = table.set_index(["specimen", "engine"]).loc[("rock_004", "esys")]
    assert esys["F_f vs reference (%)"] == pytest.approx(0.0869, abs=1e-3)  # the CSV's 0.09 %
    ranks = C.committed_rank_table()
    assert set(ranks["n"]) == {3} and set(ranks["rho >= 0.8"]) == {"too few specimens"}
    assert "3 specimens: rock_004, rock_011, rock_019" in shown(C.committed_runs_text())


def test_the_verdict_record_is_the_reports_tally(planted_cube, tmp_path):
    """benchmarks/paper_checked.py writes the report's own tables and tally: the record README
    quotes counts the claims table's verdicts, and the section's opening states the same."""
    import importlib.util
    import json
    from pathlib import Path

    from shapematters.report import artifacts as A
    from shapematters.report import checked as C

    script = Path(__file__).parents[2] / "benchmarks" / "paper_checked.py"
    spec = importlib.util.spec_from_file_location("paper_checked", script)
    paper_checked = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(paper_checked)
    record = paper_checked.main(planted_cube[0], tmp_path)
    assert record == json.loads((tmp_path / "paper_checked.json").read_text())
    for name in ("screen", "paper"):
        table = pd.read_csv(tmp_path / f"paper_checked_{name}.csv")
        assert record["tally"][name] == {v: int((table["verdict"] == v).sum())
                                         for v in record["tally"][name]}
        assert sum(record["tally"][name].values()) == len(table)
    A.use(planted_cube[0])
    counts = ", ".join(f"{n} {v}" for v, n in record["tally"]["screen"].items())
    assert f"Of {len(pd.read_csv(tmp_path / 'paper_checked_screen.csv'))} claims: {counts}." \
        in shown(C.summary_text())
