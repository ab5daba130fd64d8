"""The comfort gain of a comfort-weighted design against the raw-error design.

:func:`comfort_comparison` designs ``controller`` twice for a scenario by its benchmark rules,
once on the raw error and once with ``comfort_weighting`` (the kinds' option: a weighting
filter in the broadband FXLMS, weighted states in the LQG, per-tone weights in the narrow-band
FXLMS), runs both on the scenario's plant with the same seed, and compares the error sensor's
Wk-weighted r.m.s. and VDV over the record's steady window, and the command r.m.s. after
switch-on: comfort gain = 20 log10(Wk r.m.s. of the raw design / Wk r.m.s. of the weighted
one) (dB, positive = the weighted design is more comfortable).
"""

from __future__ import annotations

import numpy as np

from design.benchmark.harness import design_for, resolve_scenario, scenario_plant, simulate_run
from design.scenarios import Scenario, base_signal


def _summary(record: dict) -> dict:
    comfort = record["comfort"]
    return {"wk_rms_after_m_s2": comfort["wk_rms_after_m_s2"],
            "vdv_after_m_s1_75": comfort["vdv_after_m_s1_75"],
            "comfort_gain_db": comfort["gain_db"], "command_rms": record["command_rms"],
            "command_peak": record["command_peak"], "watchdog_events": record["watchdog_events"]}


def comfort_comparison(scenario: str | Scenario, controller: str, seed: int = 0,
                       weighting: str = "Wk") -> dict:
    """Raw-error against ``weighting``-weighted design of ``controller`` on ``scenario``."""
    scenario = resolve_scenario(scenario)
    plant = scenario_plant(scenario)
    base_rms = float(np.std(base_signal(scenario, seed, plant.fs_hz).base_m_s2))
    out = {"scenario": scenario.name, "controller": controller, "seed": int(seed),
           "weighting": weighting, "command_unit": plant.command_unit}
    for key, value in (("raw", None), ("weighted", weighting)):
        ctrl = design_for(scenario, controller, seed, base_rms, {"comfort_weighting": value})
        record = simulate_run(scenario, controller, seed, controller=ctrl).record
        out[key] = _summary(record)
        out["wk_rms_before_m_s2"] = record["comfort"]["wk_rms_before_m_s2"]
    raw, weighted = out["raw"], out["weighted"]
    out["comfort_gain_db"] = float(20 * np.log10(raw["wk_rms_after_m_s2"]
                                                 / weighted["wk_rms_after_m_s2"]))
    out["command_rms_ratio"] = weighted["command_rms"] / raw["command_rms"]
    return out
