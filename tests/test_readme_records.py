"""README's measured figures are the committed records', at README's printed precision.

Speed figures, the platen-speed study and the campaign-resolution engine comparison are too
expensive for the suite; their numbers come from benchmark scripts and comparison runs whose
results are committed (``benchmarks/results/``, ``data/crossval/``).  Each figure is formatted
here from its record and must appear in README as written, so a rerun benchmark whose README
sentence was not updated, or a README figure typed by hand, fails.  ``docs/claims.md`` names
this file for those rows.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
CROSSVAL = ROOT / "data" / "crossval"


@pytest.fixture(scope="module")
def readme():
    return " ".join((ROOT / "README.md").read_text(encoding="utf-8").split())


def sci(x: float, digits: int = 3) -> str:
    """README's throughput style: 5.72e6 (``digits`` significant figures)."""
    mantissa, exponent = f"{x:.{digits - 1}e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def pct(x: float, decimals: int) -> str:
    """A relative difference as README prints it: +0.09 %."""
    return f"{100 * x:+.{decimals}f} %"


def assert_quoted(readme: str, *figures: str) -> None:
    missing = [f for f in figures if f not in readme]
    assert not missing, f"README does not quote the record's {missing}"


def _runs(record):
    return {(r["backend"], r.get("threads"), r["specimen"]): r for r in record["runs"]}


def test_engine_throughput_table_is_bench_engine_json(readme):
    record = json.loads((RESULTS / "bench_engine.json").read_text())
    runs = _runs(record)
    disk, block = "disk_15000", "fcc_block"
    assert_quoted(readme,
                  f"{runs['numba', 1, disk]['n_particles']:,}".replace(",", " ") + " particles",
                  f"{runs['numba', 1, block]['n_particles']:,}".replace(",", " ") + " particles",
                  f"{runs['numba', 1, disk]['bonds_per_particle']:.2f} bonds each",
                  f"{runs['numba', 1, block]['bonds_per_particle']:.2f} bonds each")
    for specimen in (disk, block):
        one, two = runs["numba", 1, specimen], runs["numba", 2, specimen]
        assert_quoted(readme, f"{sci(one['particle_steps_per_s'])} particle-steps/s"
                      if specimen == disk else f"| {sci(one['particle_steps_per_s'])} (",
                      f"{sci(one['bond_steps_per_s'])} bond-steps/s",
                      f"{sci(two['particle_steps_per_s'])} ("
                      f"{record['speedup_2_threads'][specimen]:.2f}x)")
        for engine in ("esys", "yade"):
            ratio = record["ratio_numba_over_engine"][f"{engine}_{specimen}"]
            assert ratio == pytest.approx(one["particle_steps_per_s"]
                                          / runs[engine, None, specimen]["particle_steps_per_s"])
            digits = 2 if (engine, specimen) == ("yade", disk) else 3  # README: 7.3e5
            rate = runs[engine, None, specimen]["particle_steps_per_s"]
            assert_quoted(readme, f"{sci(rate, digits)} (Numba {ratio:.1f}x)")
    assert_quoted(readme, f"{record['ratio_numba_over_engine']['esys_fcc_block']:.3f}x over ESyS")
    startup = [runs[e, None, s]["startup_s"] for e in ("esys",) for s in (disk, block)]
    assert_quoted(readme, f"ESyS-Particle {min(startup):.0f}-{max(startup):.0f} s")


def test_per_core_ratios_are_bench_engine_ratios_json(readme):
    """README's per-core sentence is the ``nox -s bench`` record (``bench_engine.py --ratios``):
    each engine on one thread or one worker process, the same packings, one run."""
    record = json.loads((RESULTS / "bench_engine_ratios.json").read_text())
    runs, per_core = _runs(record), record["per_core"]
    machine = record["machine"]
    assert per_core["cores"] == machine["cores"] and record["complete_up_to"] == "all"
    load = per_core["load_average_1min"]
    assert_quoted(readme, f"({machine['cpu']}, {machine['cores']} cores, 1-min load average "
                          f"{load[0]:.2f}-{load[1]:.2f}")
    disk, block = "disk_15000", "fcc_block"
    numba = [runs["numba", 1, s]["particle_steps_per_s"] for s in (disk, block)]
    assert_quoted(readme, f"Numba {sci(numba[0])} (disk) and {sci(numba[1])} (block)")
    for engine, words in (("esys-plain", "ESyS-Particle by its plain script"),
                          ("esys", "through the adapter"), ("yade", "YADE")):
        rates = [runs[engine, None, s]["particle_steps_per_s"] for s in (disk, block)]
        ratios = [per_core["ratios"][f"{engine}_{s}"] for s in (disk, block)]
        assert ratios == pytest.approx([n / r for n, r in zip(numba, rates, strict=True)])
        assert_quoted(readme, f"{words} {sci(rates[0])} and {sci(rates[1])} (Numba "
                              f"{ratios[0]:.1f}x and {ratios[1]:.1f}x)")
    speedup = record["speedup_2_threads"]
    assert_quoted(readme, f"2 threads {speedup[disk]:.2f}x and {speedup[block]:.2f}x one")


def test_openmp_rerun_is_bench_engine_omp_json(readme):
    record = json.loads((RESULTS / "bench_engine_omp.json").read_text())
    runs = _runs(record)
    one = {s: runs["numba", 1, s]["particle_steps_per_s"] for s in ("disk_15000", "fcc_block")}
    assert_quoted(readme, f"Numba {sci(one['disk_15000'])} (disk) and {sci(one['fcc_block'])} "
                          "(block) particle-steps/s")
    for engine in ("esys", "yade"):
        other = {s: runs[engine, None, s]["particle_steps_per_s"] for s in one}
        ratios = [one[s] / other[s] for s in one]
        assert_quoted(readme, f"{sci(other['disk_15000'])} and {sci(other['fcc_block'])} "
                              f"(Numba {ratios[0]:.1f}x and {ratios[1]:.1f}x)"
                      if engine == "esys" else
                      f"{sci(other['disk_15000'])} and {sci(other['fcc_block'])} "
                      f"({ratios[0]:.1f}x and {ratios[1]:.1f}x)")
    speedup = record["speedup_2_threads"]
    assert_quoted(readme, f"{speedup['disk_15000']:.2f}x on the disk and "
                          f"{speedup['fcc_block']:.2f}x on the block")


def test_cost_per_particle_step_is_the_scaling_records(readme):
    scaling = json.loads((RESULTS / "bench_engine.json").read_text())["scaling"]
    large = json.loads((RESULTS / "bench_engine_scaling.json").read_text())["scaling"][0]
    ns = ", ".join(f"{r['ns_per_particle_step']:.0f}" for r in scaling[:-1])
    ns += f" and {scaling[-1]['ns_per_particle_step']:.0f}"
    assert_quoted(readme, f"{ns} ns per particle-step")
    bond = ", ".join(f"{r['ns_per_bond_step']:.0f}" for r in scaling)
    assert_quoted(readme, f"({bond} ns per bond-step)")
    sizes = [f"{r['n_particles']:,}".replace(",", " ") for r in scaling]
    assert_quoted(readme, f"at {sizes[0]}, {sizes[1]} and {sizes[2]} particles")
    memory = [r["memory_bytes_per_particle"] for r in scaling]
    assert_quoted(readme, f"{min(memory):.0f}-{max(memory):.0f} bytes per particle",
                  f"{large['ns_per_particle_step']:.0f} ns per particle-step "
                  f"({large['ns_per_bond_step']:.0f} ns per bond-step), "
                  f"{large['memory_bytes_per_particle']:.0f} bytes per particle")
    growth = large["ns_per_particle_step"] / scaling[0]["ns_per_particle_step"]
    assert_quoted(readme, f"grows {growth:.2f}x: linear in N")


def test_analysis_benchmark_is_bench_analysis_json(readme):
    record = json.loads((RESULTS / "bench_analysis.json").read_text())
    assert 12.7 <= record["full_analysis_s"] <= 13.2 + 0.05  # README's range of runs
    assert record["full_analysis_s"] < record["target_s"] == 30.0
    assert_quoted(readme, f"({sci(record['ratios']['full_analysis_per_ols_fit'], 2)} statsmodels")


def test_platen_speed_figures_are_platen_speed_csv(readme):
    table = pd.read_csv(RESULTS / "platen_speed.csv").set_index(["specimen", "platen_speed_m_s"])
    disk = table.loc["rock_019"]
    assert_quoted(readme,
                  "(" + ", ".join(f"{v:.2f}" for v in disk["max_force_kN"]) + " kN at 0.2, "
                  "0.1, 0.05, 0.025 m/s)",
                  "(" + ", ".join(f"{v:.4f}" for v in disk["peak_force_kN"]) + " kN)",
                  f"K_a converges on the disk ({disk['stiffness_kN'].mean():.1f} kN")
    changes = ", ".join(f"{100 * v:.1f}" for v in disk["change_when_halved"].dropna())
    assert_quoted(readme, changes.rsplit(", ", 1)[0] + " and " + changes.rsplit(", ", 1)[1]
                  + " % per halving")
    assert disk["stiffness_kN"].max() / disk["stiffness_kN"].min() - 1 < 1e-3
    for name in ("rock_004", "rock_011"):
        rock = table.loc[name]
        assert_quoted(readme, "(" + ", ".join(f"{v:.4f}" for v in rock["peak_force_kN"]) + " kN)")
    rock_004 = table.loc["rock_004"]
    changes = [f"{100 * v:.1f}" for v in rock_004["change_when_halved"].dropna()]
    assert_quoted(readme, f"by {changes[0]} and {changes[1]} %",
                  "(" + ", ".join(f"{v:.1f}" for v in rock_004["stiffness_kN"]) + " kN")
    # the rule: 0.1 m/s is the fastest speed whose halving changes every F_f by < 2 %
    converged = table.drop(index="rock_011", level=0)["change_when_halved"].dropna()
    assert (converged.xs(0.1, level=1) < 0.02).all() and (converged < 0.02).all()
    assert (table.loc["rock_011"]["change_when_halved"].dropna() > 0.02).all()


def test_the_friction_figures_are_the_records(readme):
    """The disk's first crack with and without platen friction (the same packing, seed 0, at
    0.1 m/s): the frictionless run of the engine comparison and the friction run of the
    platen-speed study."""
    frictionless = pd.read_csv(CROSSVAL / "crossval_static.csv").set_index(
        ["specimen", "backend"]).loc[("rock_019", "numba")]
    friction = pd.read_csv(RESULTS / "platen_speed.csv").set_index(
        ["specimen", "platen_speed_m_s"]).loc[("rock_019", 0.1)]
    assert frictionless["n_bonds"] == friction["n_bonds"]  # the same packing
    assert_quoted(readme, f"comes at {frictionless['peak_force_kN']:.3f} kN between frictionless",
                  f"at {friction['peak_force_kN']:.2f} kN with friction")
    assert friction["peak_force_kN"] > frictionless["peak_force_kN"]


def test_campaign_resolution_agreement_is_the_crossval_record(readme):
    static = pd.read_csv(CROSSVAL / "crossval_static.csv").set_index(["specimen", "backend"])
    order = ("rock_019", "rock_004", "rock_011")
    esys_f = " / ".join(pct(static.loc[(s, "esys"), "peak_force_rel_diff"], 2 if s != "rock_011"
                            else 1) for s in order)
    assert_quoted(readme, f"F_f {esys_f}")
    esys_k = [static.loc[(s, "esys"), "stiffness_rel_diff"] for s in order]
    assert_quoted(readme, f"K_a {pct(esys_k[0], 4)} / {pct(esys_k[1], 2)} / {pct(esys_k[2], 1)}")
    yade_k = [static.loc[(s, "yade"), "stiffness_rel_diff"] for s in order]
    assert_quoted(readme, f"K_a {pct(yade_k[0], 1)} (disk) and {pct(yade_k[1], 1)}",
                  f"{pct(yade_k[2], 0)} on rock_011")
    yade_f = [static.loc[(s, "yade"), "peak_force_rel_diff"] for s in order]
    assert_quoted(readme, f"F_f {pct(yade_f[0], 1)} on the disk",
                  f"at least {pct(yade_f[1], 0)} on", f"{pct(yade_f[2], 0)} on rock_011")
    dynamic = pd.concat([pd.read_csv(CROSSVAL / "crossval_differences.csv"),
                         pd.read_csv(CROSSVAL / "crossval_dynamic_rocks.csv")])
    # the rocks' impacts were rerun on their own (crossval_dynamic_rocks.csv): the later record
    dynamic = dynamic[dynamic["mode"] == "dynamic"].drop_duplicates(["specimen", "backend"],
                                                                    keep="last")
    dynamic = dynamic.set_index(["specimen", "backend"])
    force = dynamic["peak_force_kN"]
    rel = {(s, b): force[s, b] / force[s, "numba"] - 1 for s, b in force.index if b != "numba"}
    assert_quoted(readme, f"ESyS vs Numba F_f {pct(rel['rock_019', 'esys'], 2)} (disk), "
                          f"{pct(rel['rock_004', 'esys'], 1)} and "
                          f"{pct(rel['rock_011', 'esys'], 1)}")
    yade = [v for (s, b), v in rel.items() if b == "yade"]
    assert_quoted(readme, f"YADE {pct(min(yade), 0).replace(' %', '')} to {pct(max(yade), 0)}")


def test_the_calibration_figures_are_the_calibration_record(readme):
    """README's calibration sentence: design size, cost, the validation values with their
    seed SD and error, the surrogate's BTS noise and the calibrated parameters."""
    import math
    import tomllib

    folder = ROOT / "data" / "calibration" / "siltstone"
    table = tomllib.loads((folder / "siltstone.toml").read_text())["siltstone"]
    record = table["calibration"]
    a = record["achieved"]
    noise = record["surrogate_noise_std"]["log_bts_over_E"]
    assert_quoted(readme, f"ran {record['design_points']} design points",
                  f"in {record['cpu_time_s'] / 3600:.1f} CPU h",
                  f"E {a['youngs_modulus_GPa']['mean']:.1f} ± "
                  f"{a['youngs_modulus_GPa']['std']:.1f} GPa "
                  f"({pct(a['youngs_modulus_GPa']['relative_error'], 1)})",
                  f"UCS {a['ucs_MPa']['mean']:.0f} ± {a['ucs_MPa']['std']:.0f} MPa "
                  f"({pct(a['ucs_MPa']['relative_error'], 1)})",
                  f"BTS {a['bts_MPa']['mean']:.1f} ± {a['bts_MPa']['std']:.1f} MPa "
                  f"({pct(a['bts_MPa']['relative_error'], 0)})",
                  f"ln(BTS/E) is {noise:.2f}",
                  # a 3-seed mean's relative standard error, to first order in the log noise
                  f"uncertain by about {100 * noise / math.sqrt(a['bts_MPa']['runs']):.0f} %",
                  f"tan phi {table['bond_tan_friction_angle']:g}",
                  f"bond Poisson ratio {table['bond_poisson_ratio']:g}",
                  f"bond E {table['bond_youngs_modulus_Pa'] / 1e9:.1f} GPa",
                  f"cohesion {table['bond_cohesion_Pa'] / 1e6:.0f} MPa")
    assert not record["targets_met"]  # README says BTS is not met


def spaced(n: int) -> str:
    """README's thousands style: 1 473 401."""
    return f"{n:,}".replace(",", " ")


def test_the_quick_main_job_figures_are_bench_paper_quick_json(readme):
    """README's main-job paragraph: ``paper --quick`` from a fresh clone, stage by stage, and
    its campaign's engine cost, steps and endings, from the benchmark's record."""
    from shapematters.data import DEFAULT_REPLICATES

    record = json.loads((RESULTS / "bench_paper_quick.json").read_text())
    assert record["command"].endswith("--quick") and record["stages"]["runs"] == 38
    stages, campaign = record["stages"], record["campaign"]
    static, dynamic = campaign["modes"]["static"], campaign["modes"]["dynamic"]
    machine = record["machine"]
    assert_quoted(readme, f"in {record['job_s'] / 60:.0f} min on 2 Dask workers",
                  f"load average {machine['load_average_at_start'][0]:.1f} at its start and "
                  f"{machine['load_average_at_end'][0]:.1f} at its end",
                  f"({machine['cpu']}, {machine['cores']} cores)",
                  f"library {stages['library_s']:.0f} s",
                  f"descriptors {stages['descriptors_s']:.0f} s",
                  f"campaign and cube {stages['campaign_and_cube_s'] / 60:.0f} min",
                  f"report {stages['report_s']:.0f} s",
                  f"{campaign['engine_cpu_s'] / 3600:.1f} CPU h of engine time",
                  f"static runs {static['cpu_s'][0]:.0f}-{static['cpu_s'][1]:.0f} CPU s "
                  f"({spaced(static['steps'][0])}-{spaced(static['steps'][1])} steps)",
                  f"impacts {dynamic['cpu_s'][0]:.0f}-{dynamic['cpu_s'][1]:.0f} CPU s",
                  f"{static['stop_reasons'].get('force_drop', 0)} of {static['runs']} static "
                  f"runs ended by the failure rule",
                  f"{static['gate_ok']} passed the quasi-static gate",
                  f"about {DEFAULT_REPLICATES * campaign['engine_cpu_s'] / 3600:.1f} CPU h, "
                  f"some {DEFAULT_REPLICATES * campaign['engine_cpu_s'] / 3600 / 2:.0f} h on "
                  f"these 2 cores",
                  f"{spaced(min(static['particles'][0], dynamic['particles'][0]))}-"
                  f"{spaced(max(static['particles'][1], dynamic['particles'][1]))} particles")
    runs = pd.read_csv(RESULTS / "bench_paper_quick_runs.csv")
    assert len(runs) == 38 and runs.cpu_s.sum() == pytest.approx(campaign["engine_cpu_s"], abs=1)


def test_the_verdict_figures_are_paper_checked_json(readme):
    """README's verdict on the main job's cube: the tally for both descriptor sets and the
    conclusions' verdicts, from benchmarks/paper_checked.py's record."""
    record = json.loads((RESULTS / "paper_checked.json").read_text())
    for name in ("screen", "paper"):
        tally = record["tally"][name]
        assert_quoted(readme, f"of {sum(tally.values())} claims, " + ", ".join(
            f"{n} {verdict}" for verdict, n in tally.items()))
    conclusions = pd.read_csv(RESULTS / "paper_checked_conclusions_screen.csv")
    counts = conclusions["verdict"].value_counts()
    assert_quoted(readme, "five conclusions, " + ", ".join(
        f"{counts.get(v, 0)} {v}" for v in ("reproduced", "partly", "not reproduced")))
    claims = pd.read_csv(RESULTS / "paper_checked_screen.csv").set_index("claim")

    def ours(claim: str) -> str:
        return str(claims.loc[claim, "ours"])

    static_range = ours("F_f static range (kN)").split("–")
    paper_range = claims.loc["F_f static range (kN)", "paper"].replace("–", "-")
    ratio_low, ratio_high = claims.loc["F_f dynamic / static ≈ 3", "95 % interval"].split("–")
    assert_quoted(readme,
                  f"(R2 {ours('Figure 7: R2 of F_f dynamic on sa_v')} against the paper's "
                  f"{claims.loc['Figure 7: R2 of F_f dynamic on sa_v', 'paper']})",
                  f"static F_f spans {float(static_range[0]):.2f}-{float(static_range[1]):.2f} kN "
                  f"against the paper's {paper_range} kN",
                  f"is {float(ours('F_f dynamic / static ≈ 3')):.2f} (95 % interval "
                  f"{float(ratio_low):.2f}-{float(ratio_high):.2f}) against about 3",
                  f"R2 {ours('Figure 7: R2 of F_f static on sa_v')} against "
                  f"{claims.loc['Figure 7: R2 of F_f static on sa_v', 'paper']}")
    for claim in ("Figure 7: R2 of F_f dynamic on sa_v", "Figure 8: F_f dynamic on SA/V is power"):
        assert claims.loc[claim, "verdict"] == "reproduced"
    for claim in ("F_f dynamic / static ≈ 3", "Figure 7: dominant predictor of F_f static",
                  "Figure 7: dominant predictor of K_a static"):
        assert claims.loc[claim, "verdict"] == "not reproduced"
    assert record["material"] == "siltstone" and record["particles_across"] == 12
    assert record["replicates"] == 1 and record["engine"] == "numba"


def test_the_report_render_time_is_bench_report_json(readme):
    record = json.loads((RESULTS / "bench_report.json").read_text())
    assert record["within_target"] and record["render_wall_s"] < record["target_s"]
    assert_quoted(readme, f"{record['render_wall_s']:.1f} s wall, "
                  f"{record['render_cpu_s']:.1f} s CPU ({record['machine']['cpu']}, load average "
                  f"{record['machine']['load_average_1min']:.1f}) | < {record['target_s']:.0f} s")
