"""The toy backend, slowed down: each run sleeps, so that a signal or a second process can
arrive while it runs.  ``SHAPEMATTERS_SLOW_TOY_S`` sets the sleep (default 1 s);
``SHAPEMATTERS_SLOW_TOY_HOLD=1`` holds every run until its process is stopped, so that a
test's signal or second process meets a run in progress however slowly the machine goes.
Every run prints ``MARK stepping <specimen> <mode>`` to stderr as it starts."""

import os
import sys
import time

from toy_backend import ToyBackend


class SlowToyBackend(ToyBackend):
    name = "slowtoy"
    version = "1.0"

    def _curve(self, specimen, mode):
        print(f"MARK stepping {specimen.name} {mode}", file=sys.stderr, flush=True)
        if os.environ.get("SHAPEMATTERS_SLOW_TOY_HOLD") == "1":
            while True:  # until a signal stops the process (short sleeps: any thread)
                time.sleep(0.1)
        time.sleep(float(os.environ.get("SHAPEMATTERS_SLOW_TOY_S", "1")))
        return super()._curve(specimen, mode)


class JitterToyBackend(ToyBackend):
    """The toy backend with a wall time and a thread count that change from run to run."""

    name = "jittertoy"
    version = "1.0"

    def _curve(self, specimen, mode):
        import random

        result = super()._curve(specimen, mode)
        result.provenance.update(wall_time_s=random.uniform(0.1, 10.0),
                                 threads=random.choice([1, 2]))
        return result
