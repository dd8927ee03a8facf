"""Run manifests and the machine line (quietsky.provenance)."""

import json
from dataclasses import dataclass

from quietsky import provenance


def test_manifest_names_versions_scenario_and_config(south_austin):
    @dataclass
    class Cfg:
        rho: float = 0.3
        layers: tuple = (1, 2)

    man = provenance.manifest(south_austin, {"run": Cfg(), "seed": 0})
    json.dumps(man)  # JSON-ready
    assert man["scenario"]["sha256"] == south_austin.content_hash()
    assert man["config"] == {"run": {"rho": 0.3, "layers": [1, 2]}, "seed": 0}
    for key in ("quietsky_version", "git_revision", "python", "numpy", "numba", "platform"):
        assert key in man
    assert man["numba"] == provenance.numba_version()


def test_machine_line_names_the_kernels_library():
    line = provenance.machine()
    assert "cores, Python" in line
    assert (
        ("numba " + provenance.numba_version()) in line
        if provenance.numba_version()
        else ("no numba" in line)
    )
