"""A toy backend for tests of the machinery around engines (campaigns, cubes, CLI).

Its force-strain curve is analytic: linear up to a peak proportional to the
number of bonds, then linear softening, so every output is known exactly.
It counts its runs and can be told to fail on a given call.
"""

import numpy as np
import pandas as pd

from shapematters.backends import BaseBackend
from shapematters.backends.result import Result

CALLS: list[tuple[str, str]] = []
FAIL_ON_CALL: dict[str, int | None] = {"n": None}


class ToyBackend(BaseBackend):
    name = "toy"
    version = "1.0"

    def _curve(self, specimen, mode):
        CALLS.append((specimen.name, mode))
        if FAIL_ON_CALL["n"] is not None and len(CALLS) == FAIL_ON_CALL["n"]:
            raise KeyboardInterrupt
        k = 100.0 * specimen.n_bonds * (3.0 if mode == "dynamic" else 1.0)  # kN per unit strain
        strain = np.linspace(0.0, 0.02, 81)
        force = np.where(strain <= 0.01, k * strain, k * (0.02 - strain))
        n = len(strain)
        history = pd.DataFrame({
            "time_s": strain, "displacement_mm": strain * specimen.h0_mm, "strain": strain,
            "force_kN": force, "force_top_kN": force, "force_bottom_kN": force,
            "kinetic_energy_J": np.zeros(n), "stored_energy_J": force * strain,
            "bonds_broken": np.zeros(n, dtype=np.int64)})
        return Result.from_history(specimen=specimen.name, mode=mode, backend=self.name,
                                   h0_mm=specimen.h0_mm, history=history,
                                   provenance={"backend": self.name, "steps": n, "dt_s": 1.0,
                                               "wall_time_s": 0.0,
                                               "n_particles": specimen.n_particles,
                                               "n_bonds": specimen.n_bonds})

    def _run_static(self, specimen, scene, material, seed):
        return self._curve(specimen, "static")

    def _run_dynamic(self, specimen, scene, material, seed):
        return self._curve(specimen, "dynamic")


def recording_backend(name: str, field: str) -> type:
    """A toy backend ``name`` that appends ``scene.<field>`` of each static run to ``.seen``."""

    class Recording(ToyBackend):
        seen: list = []

        def _run_static(self, specimen, scene, material, seed):
            type(self).seen.append(getattr(scene, field))
            return super()._run_static(specimen, scene, material, seed)

    Recording.name = name
    return Recording
