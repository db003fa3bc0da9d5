"""The engine's guard rails: the resolution warning at both edges of its threshold, and the
defaults the speed-accuracy study chose, held to the study's rules on its committed table."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import pytest

from shapematters.backends.protocol import BaseBackend, ResolutionWarning
from shapematters.backends.scenes import RESOLUTION_GUARD


class _Reached(Exception):
    """Raised by the probe engine once the checks before a run have passed."""


class _Probe(BaseBackend):
    name = "probe"

    def _run_static(self, specimen, scene, material, seed):
        raise _Reached

    _run_dynamic = _run_static


def _at(specimen, across):
    return dataclasses.replace(specimen, packing_info={**specimen.packing_info,
                                                       "particles_across": across})


@pytest.mark.parametrize("mode", ["static", "dynamic"])
def test_a_packing_just_below_the_guard_rail_warns_and_one_at_it_does_not(tiny, mode):
    limit = RESOLUTION_GUARD[mode]
    engine = _Probe()
    with pytest.warns(ResolutionWarning, match=f"below {limit:g}.*particles_across >= "), \
            pytest.raises(_Reached):
        engine.run(_at(tiny, limit * 0.999), mode)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ResolutionWarning)
        with pytest.raises(_Reached):
            engine.run(_at(tiny, limit), mode)


def test_an_imported_packing_reads_its_resolution_from_its_radii(tiny):
    bare = dataclasses.replace(tiny, packing_info={})
    assert bare.particles_across == pytest.approx(tiny.h0_mm / (2e3 * tiny.radii_m.mean()))


STUDY_TABLE = Path(__file__).resolve().parents[2] / "data" / "study" / "study_table.csv"


@pytest.fixture(scope="module")
def study_defaults():
    import pandas as pd

    from shapematters.analysis import convergence as C

    if not STUDY_TABLE.exists():  # pragma: no cover - the table is committed
        pytest.fail(f"{STUDY_TABLE} is missing: run benchmarks/study_results.py --collect")
    return C.summarise(pd.read_csv(STUDY_TABLE))["defaults"]


@pytest.mark.parametrize("mode", ["static", "dynamic"])
def test_the_guard_rail_is_the_study_rule_on_the_committed_table(study_defaults, mode):
    assert RESOLUTION_GUARD[mode] == study_defaults["resolution_warning"]["first_crack"][mode][
        "particles_across"]


def test_the_scene_time_steps_are_the_study_rule_on_the_committed_table(study_defaults):
    from shapematters.backends.scenes import DynamicScene, StaticScene

    assert StaticScene().dt_safety == study_defaults["dt_safety_static"]["dt_safety"]
    assert DynamicScene().dt_safety == study_defaults["dt_safety_dynamic"]["dt_safety"]


def test_no_density_scaling_and_the_platen_speed_are_the_study_rules(study_defaults):
    import math

    from shapematters.backends.scenes import StaticScene

    chosen = study_defaults["density_scaling"]["density_scaling"]
    # NaN: no scaling passed the rule, so the scene does not scale
    assert StaticScene().density_scaling == (1.0 if math.isnan(chosen) else chosen)
    assert StaticScene().platen_speed_m_s == study_defaults["platen_speed"]["platen_speed_m_s"]


def test_the_default_replicates_are_the_study_rule_at_the_default_resolution(study_defaults):
    from shapematters.data import DEFAULT_REPLICATES
    from shapematters.pipelines.campaign import CampaignConfig

    across = CampaignConfig.__dataclass_fields__["particles_across"].default
    rule = study_defaults["replicates"]["by_mode_and_resolution"]
    # both modes share the replicate dimension: the larger answer of the two
    needed = max(rule[f"{mode}@{across:g}"]["replicates"] for mode in ("static", "dynamic"))
    assert DEFAULT_REPLICATES == needed
    assert CampaignConfig(specimen_dir="x").replicates == DEFAULT_REPLICATES
