"""YADE adapter: the most used open-source DEM platform, driven as a subprocess.

>>> from shapematters import backends
>>> yade = backends.get("yade")          # EngineNotInstalled names the apt-get line
>>> result = yade.run_static(specimen)

The run: the adapter writes the packing and, for every bond, the
CohFrictPhys stiffnesses and adhesions that reproduce that ESyS bond
(:func:`shapematters.backends.mapping.yade_bond_physics`), copies the fixed
driver ``drivers/yade_driver.py`` and runs::

    yade -n -x -j 1 yade_driver.py DIR

(YADE 2023.02a from Debian 12, headless, one thread).  The law cannot be
the same as ESyS's (see :data:`~shapematters.backends.mapping.YADE_DIFFERENCES`,
recorded in every result): stiffness is matched, peak force is compared.

Ports: every ``yade`` session opens a Python console server (from port
9000 up) and an XML-RPC info server (from 21000 up) on every interface; YADE
takes the first port whose ``bind`` succeeds, and a port another session
listens on does not bind, so live sessions never share one (two runs that do
not overlap in time may both report 9000).  The ports a run used are parsed
from its banner into ``provenance["ports"]``.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

from shapematters.backends.bpm.bondlaw import wall_stiffness
from shapematters.backends.capabilities import Capabilities
from shapematters.backends.esys import debian_package_version
from shapematters.backends.external import ExternalBackend
from shapematters.backends.launch import STDERR_FILE, STDOUT_FILE, EngineProfile
from shapematters.backends.mapping import (
    YADE_DIFFERENCES,
    yade_bond_physics,
    yade_material,
    yade_wall_young,
)
from shapematters.backends.protocol import BaseBackend

INSTALL_HINT = "apt-get install -y yade"


class YadeBackend(ExternalBackend, BaseBackend):
    """YADE 2023.02a (Debian 12), CohFrictMat with moment law, bonds matched to ESyS's.

    Parameters
    ----------
    material : Material or name, optional
    seed : int
        Recorded only: the engine is deterministic for a given packing.
    workdir, keep_workdir, timeout_s
        As for :class:`~shapematters.backends.esys.EsysBackend`.
    alpha_kr : float, optional
        Bending stiffness choice (see :mod:`~shapematters.backends.mapping`): by
        default YADE's k_r equals ESyS's effective K_b / 2; ``alpha_kr=0.625``
        reproduces REFERENCE 4.2's choice (twice as stiff in bending).
    threads : int
        OpenMP threads of YADE (``-j``); 1 by default, like the other engines'
        reference runs.
    """

    name = "yade"
    driver = "yade_driver.py"
    #: not BrittleBeam (see mapping.YADE_DIFFERENCES); walls as ESyS's, frictionless
    capabilities = Capabilities(bond_law="cohfrict_moment", frictional_platens=False)
    differences = YADE_DIFFERENCES

    def __init__(self, material=None, seed: int = 0, workdir=None, keep_workdir: bool = False,
                 timeout_s: float | None = None, alpha_kr: float | None = None,
                 threads: int = 1) -> None:
        BaseBackend.__init__(self, material=material, seed=seed)
        self.alpha_kr = alpha_kr
        self.threads = int(threads)
        self._external_init(workdir=workdir, keep_workdir=keep_workdir, timeout_s=timeout_s)
        if self.threads < 1:
            from shapematters.errors import InputError

            raise InputError(f"threads must be >= 1, got {threads!r}")
        self._profile = dataclasses.replace(
            self._profile, argv=("yade", "-n", "-x", "-j", str(self.threads)),
            env=dict(self._profile.env, OMP_NUM_THREADS=str(self.threads)))
        self.version = debian_package_version("yade")

    @classmethod
    def profile(cls) -> EngineProfile:
        return EngineProfile(name="YADE", argv=("yade", "-n", "-x", "-j", "1"),
                             executables=("yade",), install_hint=INSTALL_HINT,
                             env={"OMP_NUM_THREADS": "1"}, timeout_s=3600.0)

    def numeric_options(self) -> dict:
        return {"alpha_kr": self.alpha_kr}

    def _engine_parameters(self, specimen, material, bonds_sorted):
        from shapematters.backends.mapping import bond_lengths

        d0 = bond_lengths(specimen.centres_m, bonds_sorted)
        physics = yade_bond_physics(d0, material, alpha_kr=self.alpha_kr)
        params = {"material": yade_material(material, alpha_kr=self.alpha_kr),
                  "wall_young": yade_wall_young(material),
                  "ball_stiffness_per_radius": float(wall_stiffness(material, 1.0)),
                  "alpha_kr": self.alpha_kr}
        arrays = {f"bond_{name}": value for name, value in physics.items()}
        return params, arrays

    def _ports(self, workdir: Path) -> dict:
        text = ""
        for name in (STDOUT_FILE, STDERR_FILE):
            try:
                text += (workdir / name).read_text(encoding="utf-8", errors="replace")
            except OSError:
                pass
        return parse_yade_ports(text)


def parse_yade_ports(text: str) -> dict[str, int]:
    """Ports a YADE session opened, from its start-up banner.

    YADE 2023.02a (``yade.remote.runServers``) opens a Python console server
    from port 9000 upwards and an XML-RPC info server from 21000 upwards, on
    every interface, taking the first port whose ``bind`` succeeds.  The bind
    itself is the test, so concurrent runs cannot collide (each gets the next
    free port) and no port needs to be chosen by us; there is no option or
    environment variable to move or disable them.  We record the ports in the
    provenance so that parallel runs can be audited.
    """
    ports = {}
    match = re.search(r"TCP python prompt on [^:\s]+:(\d+)", text)
    if match:
        ports["python_console"] = int(match.group(1))
    match = re.search(r"XMLRPC info provider on http://[^:\s]+:(\d+)", text)
    if match:
        ports["xmlrpc_info"] = int(match.group(1))
    return ports
