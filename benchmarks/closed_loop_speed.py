"""Closed-loop speed: rig-switching-sp1 with fxlms-online, 120 s at 1 kHz, compiled vs plain.

The compiled loop (design.closed_loop, numba) is timed after a warm-up; the baseline is the
same loop in plain Python on a 2 s slice, scaled to 120 s, with every numba function of the
kernels' modules swapped for its pure-Python version (``py_func``) for the time of the
baseline, so that no compiled helper is called from it. Both take the minimum over repeats
(10 compiled, 2 plain).
Last line: ``real_time_factor=... speedup_vs_numpy=...``.
"""

from __future__ import annotations

import contextlib
import importlib
import time

import numpy as np
from numba.core.registry import CPUDispatcher

from design import benchmark
from design.closed_loop import run_closed_loop, run_closed_loop_python
from design.scenarios import base_signal, get_scenario

# The machine is shared: the minimum over repeats is the estimate of the loop's own cost.
REPEATS = 10
KERNEL_MODULES = ("design.noise", "design.controllers.common", "design.controllers.fxlms",
                  "design.controllers.online", "design.controllers.broadband",
                  "design.controllers.lqg", "design.controllers.ffpi",
                  "design.controllers.controller_dispatch", "design.plants.rig_twin_kernel",
                  "design.plants.thesis_sim", "design.plants.identified", "sysid.adaptive")


@contextlib.contextmanager
def interpreted():
    """Every numba function of ``KERNEL_MODULES`` replaced by its ``py_func`` meanwhile."""
    swapped = []
    for name in KERNEL_MODULES:
        module = importlib.import_module(name)
        for attr, value in list(vars(module).items()):
            if isinstance(value, CPUDispatcher):
                swapped.append((module, attr, value))
                setattr(module, attr, value.py_func)
    try:
        yield
    finally:
        for module, attr, value in swapped:
            setattr(module, attr, value)


def main() -> None:
    scenario = get_scenario("rig-switching-sp1")
    plant = benchmark.scenario_plant(scenario)
    exc = base_signal(scenario, 0, plant.fs_hz)
    ctrl = benchmark.design_for(scenario, "fxlms-online", 0, float(np.std(exc.base_m_s2)))
    err = plant.sensor_index(scenario.error_sensor)
    ref = exc.base_m_s2.copy()
    args = (exc.base_m_s2, exc.fundamental_hz, ref, err, 0)
    ctrl.reset()
    run_closed_loop(ctrl, plant, plant.new_state(),
                    *(a[:1000] if isinstance(a, np.ndarray) else a for a in args))
    best = np.inf
    for _ in range(REPEATS):
        ctrl.reset()
        t0 = time.perf_counter()
        run_closed_loop(ctrl, plant, plant.new_state(), *args)
        best = min(best, time.perf_counter() - t0)
    duration = exc.base_m_s2.size / plant.fs_hz
    n_py = 2000
    py_best = np.inf
    with interpreted():
        for _ in range(2):
            ctrl.reset()
            t0 = time.perf_counter()
            run_closed_loop_python(ctrl, plant, plant.new_state(),
                                   *(a[:n_py] if isinstance(a, np.ndarray) else a for a in args))
            py_best = min(py_best, time.perf_counter() - t0)
    py_s = py_best * exc.base_m_s2.size / n_py
    print(f"compiled: {duration:.0f} s simulated in {best:.3f} s")
    print(f"plain python/numpy: {py_s:.1f} s (extrapolated from {n_py} samples)")
    print(f"real_time_factor={duration / best:.0f} speedup_vs_numpy={py_s / best:.0f}")


if __name__ == "__main__":
    main()
