"""The plain record of one benchmark run: attenuation per sensor and target, settling, comfort
metrics, command effort and saturation, watchdog events, electrical power.

"before" values are the uncontrolled run, "after" the controlled one, both over the steady
window at the end of each segment (the last ``evaluate_s`` seconds), so that time-varying
scenarios (switching, mass change) compare like with like.

Electrical power (:func:`power_results`, the drive model of :mod:`design.power` on the
actuator forces and stroke velocities the closed loop stored): ``electrical_power_mean_w`` and
``electrical_power_peak_w`` over the same steady windows (every segment's), and
``electrical_energy_j`` from switch-on to the end of the run, all of the controlled run and
summed over the actuators; ``electrical_power_idle_w`` is the drives' power at zero force.
``power_model`` says what they come from; on a plant without a drive power model (an
identified plant, ``thesis-sim``) they are None and ``power_model`` says so.
"""

from __future__ import annotations

import numpy as np

from design import metrics
from design.power import actuator_signals, electrical_power_w, idle_power_w, power_summary
from sysid import iso2631

NO_POWER_MODEL = "none: the plant has no drive power model"


def frequency_key(frequency_hz: float) -> str:
    """The key of a target frequency in a record (``6``, ``12.5``)."""
    return f"{frequency_hz:g}"


def _segment_results(scenario, plant, exc, off, on, switch_on) -> tuple[dict, list[dict]]:
    """Attenuation per sensor and target, and per segment at the error sensor with its
    settling time (the 2-s running median of the 1-s track against its own final value: when it
    stays within 3 dB) and adaptation time (when it first gets within 3 dB,
    :func:`design.metrics.adaptation_time_s`)."""
    fs = plant.fs_hz
    broadband = scenario.random_base
    nwin = int(scenario.evaluate_s * fs)
    err = plant.sensor_index(scenario.error_sensor)
    attenuation = {s: {} for s in plant.sensor_names}
    segments = []
    for seg, (lo, hi) in zip(scenario.segments, exc.segment_bounds, strict=True):
        w0 = max(hi - nwin, lo, switch_on)
        seg_att = {}
        for c, sensor in enumerate(plant.sensor_names):
            for f in seg.frequencies_hz:
                value = metrics.attenuation_db(off[w0:hi, c], on[w0:hi, c], fs, f, broadband)
                attenuation[sensor][frequency_key(f)] = value
                if c == err:
                    seg_att[frequency_key(f)] = value
        start = max(lo, switch_on)
        settle = adapt = float("nan")
        if not broadband and hi - start >= int(2 * fs):
            t, track = metrics.attenuation_track(off[start:hi, err], on[start:hi, err], fs,
                                                 seg.frequencies_hz)
            # the final value by the same estimator as the track (the median of its steady
            # window), so that a bias between estimators does not count as not settled
            final = float(np.median(track[t >= (w0 - start) / fs]))
            settle = metrics.settling_time(t, track, final)
            adapt = metrics.adaptation_time_s(t, track, final)
        segments.append({"start_s": lo / fs, "frequencies_hz": list(seg.frequencies_hz),
                         "attenuation_db": seg_att,
                         "settling_s": settle if np.isfinite(settle) else None,
                         "adaptation_s": adapt if np.isfinite(adapt) else None})
    return attenuation, segments


def _peak_results(scenario, plant, exc, off, on, switch_on) -> dict | None:
    """The thesis's measure beside the lock-in one: drop of the spectral peak at each target
    (:func:`design.metrics.peak_attenuation_db`) over the same steady windows; None for a
    broadband scenario (no target peak)."""
    if scenario.random_base:
        return None
    nwin = int(scenario.evaluate_s * plant.fs_hz)
    out = {s: {} for s in plant.sensor_names}
    for seg, (lo, hi) in zip(scenario.segments, exc.segment_bounds, strict=True):
        w0 = max(hi - nwin, lo, switch_on)
        for c, sensor in enumerate(plant.sensor_names):
            for f in seg.frequencies_hz:
                out[sensor][frequency_key(f)] = metrics.peak_attenuation_db(
                    off[w0:hi, c], on[w0:hi, c], plant.fs_hz, f)
    return out


def _comfort(scenario, plant, exc, off, on, switch_on) -> dict:
    """Comfort-weighted r.m.s. and VDV per sensor over the last steady window, before and after,
    and the comfort gain 20 log10(before / after) of the weighted r.m.s. (dB). Each sensor is
    weighted by its axis (:func:`sysid.iso2631.sensor_weighting`: Wk, m/s^2 and m/s^1.75, for
    the vertical ones; We, rad/s^2 and rad/s^1.75, for ``*_pitch``), named in
    ``comfort_weighting``; the ``wk_`` keys hold that weighting's values."""
    fs = plant.fs_hz
    last_lo = max(exc.segment_bounds[-1][1] - int(scenario.evaluate_s * fs), switch_on)
    out = {"comfort_weighting": {}, "wk_rms_before": {}, "wk_rms_after": {}, "vdv_before": {},
           "vdv_after": {}}
    for c, sensor in enumerate(plant.sensor_names):
        name = iso2631.sensor_weighting(sensor)
        w_off = metrics.comfort_filter(off[:, c], fs, name)[last_lo:]
        w_on = metrics.comfort_filter(on[:, c], fs, name)[last_lo:]
        out["comfort_weighting"][sensor] = name
        out["wk_rms_before"][sensor] = metrics.rms(w_off)
        out["wk_rms_after"][sensor] = metrics.rms(w_on)
        out["vdv_before"][sensor] = metrics.vdv(w_off, fs)
        out["vdv_after"][sensor] = metrics.vdv(w_on, fs)
    out["comfort_gain_db"] = {s: _gain_db(out["wk_rms_before"][s], out["wk_rms_after"][s])
                              for s in plant.sensor_names}
    e = scenario.error_sensor
    out["comfort"] = {"weighting": out["comfort_weighting"][e], "error_sensor": e,
                      "wk_rms_before_m_s2": out["wk_rms_before"][e],
                      "wk_rms_after_m_s2": out["wk_rms_after"][e],
                      "vdv_before_m_s1_75": out["vdv_before"][e],
                      "vdv_after_m_s1_75": out["vdv_after"][e],
                      "gain_db": out["comfort_gain_db"][e],
                      "vdv_gain_db": _gain_db(out["vdv_before"][e], out["vdv_after"][e])}
    return out


def _gain_db(before: float, after: float) -> float:
    """20 log10(before / after) (dB, positive = reduced)."""
    return float(20.0 * np.log10(before / max(after, 1e-300)))


def build_record(scenario, controller_name: str, seed: int, plant, exc, off, on, commands,
                 counters: dict, ctrl, switch_on: int) -> dict:
    """The plain (JSON-able) record of one run; see the module docstring."""
    attenuation, segments = _segment_results(scenario, plant, exc, off, on, switch_on)
    after = commands[switch_on:]
    limit = float(ctrl.config["limits"]["command_limit"])
    n_on = max(after.size, 1)
    clipped = int(np.count_nonzero(np.abs(after) >= 0.999 * limit))
    settles = [s["settling_s"] for s in segments if s["settling_s"] is not None]
    adapts = [s["adaptation_s"] for s in segments if s["adaptation_s"] is not None]
    return {
        "scenario": scenario.name,
        "controller": controller_name,
        "seed": seed,
        "attenuation_db": attenuation,
        "attenuation_peak_db": _peak_results(scenario, plant, exc, off, on, switch_on),
        **_comfort(scenario, plant, exc, off, on, switch_on),
        "settling_s": max(settles) if settles else None,
        "adaptation_s": max(adapts) if adapts else None,
        "command_peak": float(np.max(np.abs(after))) if after.size else 0.0,
        "command_rms": metrics.rms(after) if after.size else 0.0,
        "saturated_fraction": min(1.0, (clipped + counters["saturated_samples"]) / n_on),
        "end_stop_fraction": counters["end_stop_samples"] / max(commands.size, 1),
        "watchdog_events": int(ctrl.watchdog_events),
        "error_sensor": scenario.error_sensor,
        "segments": segments,
        "command_unit": plant.command_unit,
    }


def _steady_windows(scenario, plant, exc, switch_on) -> np.ndarray:
    """Sample indices of every segment's steady window (as the attenuation's)."""
    nwin = int(scenario.evaluate_s * plant.fs_hz)
    parts = [np.arange(max(hi - nwin, lo, switch_on), hi) for lo, hi in exc.segment_bounds]
    return np.concatenate(parts) if parts else np.zeros(0, dtype=int)


def power_results(scenario, plant, exc, probed, switch_on: int) -> dict:
    """The electrical power entries of a record (see the module docstring) from the closed
    loop's ``probed`` actuator states (:func:`design.power.actuator_probe` columns)."""
    if plant.drive_power is None or not plant.actuator_states:
        return {"electrical_power_mean_w": None, "electrical_power_peak_w": None,
                "electrical_energy_j": None, "electrical_power_idle_w": None,
                "power_model": NO_POWER_MODEL}
    force, velocity = actuator_signals(plant.actuator_states, probed)
    power = electrical_power_w(force, velocity, plant.drive_power)
    out = power_summary(power, plant.fs_hz, _steady_windows(scenario, plant, exc, switch_on),
                        slice(switch_on, power.size))
    out["electrical_power_idle_w"] = idle_power_w(force.shape[1], plant.drive_power)
    regen = "with" if plant.drive_power.regeneration else "without"
    out["power_model"] = (f"{plant.name} drives: {force.shape[1]} actuators, "
                          f"K_f {plant.drive_power.force_constant_n_per_a:g} N/A, "
                          f"R {plant.drive_power.winding_resistance_ohm:g} ohm, "
                          f"{regen} regeneration (design/power.py)")
    return out
