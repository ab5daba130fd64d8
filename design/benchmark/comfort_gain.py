"""The comfort gain of a comfort-weighted design against the raw-error design.

:func:`comfort_comparison` designs ``controller`` twice for a scenario by its benchmark rules,
once on the raw error and once with ``comfort_weighting`` (the kinds' option: a weighting
filter in the broadband FXLMS, weighted states in the LQG, per-tone weights in the narrow-band
FXLMS), runs both on the scenario's plant with the same seed, and compares the error sensor's
Wk-weighted r.m.s. and VDV over the record's steady window, and the command r.m.s. after
switch-on: comfort gain = 20 log10(Wk r.m.s. of the raw design / Wk r.m.s. of the weighted
one) (dB, positive = the weighted design is more comfortable).

The same effort weight does not give the two designs the same command power (the weighted
cost's error term is another quantity), so "lower weighted r.m.s. at no more command power"
is read on fronts: :func:`equal_power_comparison` runs both designs at every value of a grid
of the option that trades error for command (``effort_weight``, :data:`EFFORT_GRID`; for the
broadband FXLMS, which has none, its ``leakage``, :data:`LEAKAGE_GRID`, the leaky update being
the gradient step of E[e^2] + (gamma / mu) |w|^2), keeps each design's front (the points that
no other point of that design beats in both Wk r.m.s. and command mean square), and reads the
weighted front at the command mean square of every raw point: the least Wk r.m.s. it reaches
at no more command mean square (linear interpolation between the two front points around it;
above the front's most powerful point, that point's). The headline is the gain at the raw
design's default options; the least gain over the raw points the weighted front spans
says whether the weighted front lies below the raw one everywhere it reaches.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from design.benchmark.harness import design_for, resolve_scenario, scenario_plant, simulate_run
from design.controllers import controller_kind
from design.scenarios import Scenario, base_signal
from seatbase.errors import InputError

#: The effort-weight grid of :func:`equal_power_comparison` (rho, dimensionless): three per
#: decade over the weights where the LQG's command on the road changes (1e-3: unchanged from
#: the default to 0.1 %; 1: 22 % less command).
EFFORT_GRID = (1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0)
#: The leakage grid (per sample) for the broadband FXLMS: from its default (1e-6) to where the
#: command on the road is down to a third (3e-3).
LEAKAGE_GRID = (1e-6, 1e-5, 1e-4, 3e-4, 1e-3, 3e-3)


def _summary(record: dict) -> dict:
    comfort = record["comfort"]
    return {"wk_rms_after_m_s2": comfort["wk_rms_after_m_s2"],
            "vdv_after_m_s1_75": comfort["vdv_after_m_s1_75"],
            "comfort_gain_db": comfort["gain_db"], "command_rms": record["command_rms"],
            "command_peak": record["command_peak"], "watchdog_events": record["watchdog_events"],
            "electrical_power_mean_w": record.get("electrical_power_mean_w")}


def _run(scenario: Scenario, controller: str, seed: int, base_rms: float,
         overrides: dict) -> dict:
    ctrl = design_for(scenario, controller, seed, base_rms, overrides)
    return simulate_run(scenario, controller, seed, controller=ctrl).record


def comfort_comparison(scenario: str | Scenario, controller: str, seed: int = 0,
                       weighting: str = "Wk") -> dict:
    """Raw-error against ``weighting``-weighted design of ``controller`` on ``scenario``."""
    scenario = resolve_scenario(scenario)
    plant = scenario_plant(scenario)
    base_rms = float(np.std(base_signal(scenario, seed, plant.fs_hz).base_m_s2))
    out = {"scenario": scenario.name, "controller": controller, "seed": int(seed),
           "weighting": weighting, "command_unit": plant.command_unit}
    for key, value in (("raw", None), ("weighted", weighting)):
        record = _run(scenario, controller, seed, base_rms, {"comfort_weighting": value})
        out[key] = _summary(record)
        out["wk_rms_before_m_s2"] = record["comfort"]["wk_rms_before_m_s2"]
    raw, weighted = out["raw"], out["weighted"]
    out["comfort_gain_db"] = float(20 * np.log10(raw["wk_rms_after_m_s2"]
                                                 / weighted["wk_rms_after_m_s2"]))
    out["command_rms_ratio"] = weighted["command_rms"] / raw["command_rms"]
    return out


def front_mask(power, value) -> np.ndarray:
    """True for the points no other point beats: none has power <= and value <= (lower is
    better in both), one of them strictly."""
    p = np.asarray(power, dtype=float)
    v = np.asarray(value, dtype=float)
    no_worse = (p[None, :] <= p[:, None]) & (v[None, :] <= v[:, None])
    better = (p[None, :] < p[:, None]) | (v[None, :] < v[:, None])
    return ~np.any(no_worse & better, axis=1)


def front_value_at(power, value, target: float) -> float | None:
    """The least ``value`` the front of (``power``, ``value``) reaches at no more than
    ``target`` power: linear interpolation between front points inside its power range, its
    most powerful point's value above it, None below it (no point uses so little power)."""
    keep = front_mask(power, value)
    p = np.asarray(power, dtype=float)[keep]
    v = np.asarray(value, dtype=float)[keep]
    order = np.argsort(p)
    p, v = p[order], v[order]
    if target < p[0]:
        return None
    return float(np.interp(target, p, v))   # np.interp holds v[-1] beyond p[-1]


def equal_power_comparison(scenario: str | Scenario, controller: str, seed: int = 0,
                           weighting: str = "Wk", option: str = "effort_weight",
                           values=EFFORT_GRID) -> dict:
    """The weighted design's Wk r.m.s. at the raw design's command power (module docstring).

    Both designs run at each of ``values`` of design ``option`` (positive numbers, e.g.
    ``option="leakage", values=LEAKAGE_GRID`` for ``fxlms-broadband``). Returns the points of
    both designs (the option's value, Wk r.m.s. in m/s^2, command r.m.s. in
    the command unit, electrical power in W), the raw default design's point, the weighted
    comfort gain (dB) of the weighted front at no more than its command mean square (and at no
    more than its electrical power, None without a drive power model), and the least and the
    largest gain at equal command over the raw points (those the weighted front reaches down
    to).
    """
    scenario = resolve_scenario(scenario)
    options = controller_kind(controller).options
    if option not in {f.name for f in dataclasses.fields(options)}:
        raise InputError(f"equal_power_comparison: {controller!r} has no {option} option")
    grid = [float(v) for v in values]
    if len(grid) < 2 or not all(np.isfinite(v) and v > 0 for v in grid):
        raise InputError("equal_power_comparison: values must be two or more positive "
                         "numbers")
    plant = scenario_plant(scenario)
    base_rms = float(np.std(base_signal(scenario, seed, plant.fs_hz).base_m_s2))
    points = {}
    for key, value in (("raw", None), ("weighted", weighting)):
        rows = []
        for v in grid:
            summary = _summary(_run(scenario, controller, seed, base_rms,
                                    {"comfort_weighting": value, option: v}))
            rows.append({option: v, **summary})
        points[key] = rows
    default = _summary(_run(scenario, controller, seed, base_rms, {}))
    w_value = [r["wk_rms_after_m_s2"] for r in points["weighted"]]

    def gain_at(row: dict, power) -> float | None:
        at = front_value_at([power(r) for r in points["weighted"]], w_value, power(row))
        return None if at is None else float(20 * np.log10(row["wk_rms_after_m_s2"] / at))

    def command(row):
        return row["command_rms"] ** 2

    gains = [g for g in (gain_at(r, command) for r in points["raw"]) if g is not None]
    electrical = None
    if default["electrical_power_mean_w"] is not None:
        electrical = gain_at(default, lambda row: row["electrical_power_mean_w"])
    return {"scenario": scenario.name, "controller": controller, "seed": int(seed),
            "weighting": weighting, "option": option, "command_unit": plant.command_unit,
            "points": points,
            "raw_default": default,
            "comfort_gain_at_equal_command_db": gain_at(default, command),
            "comfort_gain_at_equal_electrical_power_db": electrical,
            "least_gain_on_raw_front_db": min(gains) if gains else None,
            "largest_gain_on_raw_front_db": max(gains) if gains else None,
            "raw_points_compared": len(gains)}
