"""Registered synthetic datasets: the real adapter over a simulated copy, generated on first use.

``kard-sim`` is the KARD adapter reading KARD-format files the simulator wrote (10 subjects x 3 repetitions,
like the real set), ``dlsam-sim`` the D-LSAM adapter on release-format pickles, and so on (see
:data:`bench.sim.synth.SIM_DATASETS`). The copy lives under ``$BENCH_CACHE`` (default
``~/.cache/hri-bench``) keyed by its parameters; ``--data-root`` points the adapter elsewhere, e.g. at a folder
written by ``bench data synth``. Every leaderboard row on these says "synthetic".
"""

from __future__ import annotations

import importlib

from dataclasses import replace

from bench.sim.simulate import dataset_camera
from bench.sim.synth import SIM_DATASETS, cached_synth

__all__ = ["sim_class"]

_ADAPTERS = {"kard": "bench.datasets.kard:KARD", "cad60": "bench.datasets.cad60:CAD60Dataset",
             "gestures": "bench.datasets.gestures:Gestures",
             "gesture-streams": "bench.datasets.gestures:Gestures", "dance": "bench.datasets.dance:Dance",
             "dlsam": "bench.datasets.dlsam:DLSAM", "aistpp": "bench.datasets.aistpp:AISTPP",
             "service": "bench.datasets.service:ServiceRobot"}


def sim_class(sim_name: str) -> type:
    source, params = SIM_DATASETS[sim_name]
    module, _, attr = _ADAPTERS[source].partition(":")
    base = getattr(importlib.import_module(module), attr)

    camera = dataset_camera(source)

    def __init__(self, root=None, **kwargs):
        base.__init__(self, root if root is not None else cached_synth(sim_name), **kwargs)

    def _load(self):
        # the format's files may not record the camera; the simulator rendered and recorded with this one
        eps = base._load(self)
        return eps if camera is None else [ep if ep.camera is not None else replace(ep, camera=camera) for ep in eps]

    return type(f"{attr}Sim", (base,), {
        "name": sim_name, "synthetic": True, "__init__": __init__, "_load": _load, "__module__": __name__,
        "description": f"simulated {source} in its real format ({params['subjects']} subjects x {params['reps']})",
        "__doc__": f"The {source} adapter over a simulated copy (bench.sim)."})


KARDSim = sim_class("kard-sim")
CAD60Sim = sim_class("cad60-sim")
GesturesSim = sim_class("gestures-sim")
GestureStreamsSim = sim_class("gestures-stream-sim")
DanceSim = sim_class("dance-sim")
DLSAMSim = sim_class("dlsam-sim")
AISTPPSim = sim_class("aistpp-sim")
ServiceSim = sim_class("service-sim")
