"""Compile every kernel once into the cache (``python -m heli_ft_control.sim.warm``).

Run after installing or changing the package (the cache folder is keyed by the kernels'
source, heli_sim/jit.py), so that neither a node nor a first ``simulate`` compiles.
Prints the time it took and the cache folder.
"""
from __future__ import annotations

import time

from heli_sim.jit import CACHE_DIR


def warm() -> float:
    """Compile (or load from the cache) every kernel of both loops; returns the wall time [s]."""
    t0 = time.perf_counter()
    from heli_ft_control.config import RunConfig
    from heli_ft_control.control.plugins import BUILTIN_CONTROLLERS
    from heli_ft_control.sim.closed_loop import run
    cfg = RunConfig(duration=0.02)
    for name in BUILTIN_CONTROLLERS:
        for record in (False, True):
            run(cfg, name, record=record)
        run(cfg, name, record=True, path="python")
    return time.perf_counter() - t0


if __name__ == "__main__":
    print(f"kernels ready in {warm():.2f} s (cache {CACHE_DIR})")
