"""Calibration of the validated rig twin on ONE thesis result, and the held-out prediction.

The fit (:func:`fit_calibration`): the one calibrated parameter of ``rig_twin.toml``
([calibration] ``table_delay_wander_rms_s``, the r.m.s. of the table's delay wander) is found by
bisection on its logarithm so that the twin reproduces thesis 8.2.1: 6 Hz, secondary path 1,
off-line S_hat (``fxlms``), about 30 dB at the seat pan, measured as the thesis measured it
(drop of the spectral peak, :func:`design.metrics.peak_attenuation_db`), scenario
``rig-single-6hz-sp1``, seed 0. The attenuation falls monotonically as the wander grows.

The validation (:func:`validation_rows`): with that value frozen, every other result of thesis
8.2-8.5 and chapter 6 is predicted and compared with the thesis's number and a band: a tone
figure within 6 dB of the thesis's, "more than" figures as printed, the 8.4 adaptation periods
(:func:`adaptation_period_s`) within 8 s and not below 3 s. Every run uses seed 0 (``SEED``), as
the calibration does. Nothing here is tuned to a held-out row.
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np

from design import metrics
from design.plants.rig_twin_setup import load_rig_parameters
from design.scenarios import Scenario, Segment, get_scenario
from seatbase.units import GRAVITY_M_S2 as G

CALIBRATED = "table_delay_wander_rms_s"
TARGET_DB = 30.0
FIT_RANGE_S = (1e-4, 0.05)
FIT_STEPS = 14
SEED = 0
INF = math.inf


def _on_twin(scenario: Scenario, cfg: dict | None) -> Scenario:
    """``scenario`` on the validated twin of configuration ``cfg`` (None: the shipped TOML)."""
    options = {**scenario.plant_options, "realism": "validated"}
    if cfg is not None:
        options["config"] = cfg
    return dataclasses.replace(scenario, plant_options=options)


def _run(scenario: Scenario, controller: str, cfg: dict | None, ctrl=None):
    from design.benchmark import simulate_run

    return simulate_run(_on_twin(scenario, cfg), controller, SEED, controller=ctrl)


def calibration_result(cfg: dict | None = None) -> float:
    """The twin's figure of the calibration result (dB): 6 Hz, path 1, off-line, seat pan.

    Parameters
    ----------
    cfg : dict or None, optional
        The parsed ``rig_twin.toml`` to run on; None: the shipped file.

    Returns
    -------
    float
        The drop of the 6 Hz spectral peak at the seat pan (dB) of ``fxlms`` on
        ``rig-single-6hz-sp1``, seed 0, validated twin.
    """
    record = _run(get_scenario("rig-single-6hz-sp1"), "fxlms", cfg).record
    return float(record["attenuation_peak_db"]["seat_pan"]["6"])


def fit_calibration(config: dict | None = None) -> dict[str, float]:
    """Bisect ``table_delay_wander_rms_s`` (s) on a log scale to the thesis's 30 dB.

    :data:`FIT_STEPS` bisections over :data:`FIT_RANGE_S`.

    Parameters
    ----------
    config : dict or None, optional
        The parsed ``rig_twin.toml`` to run on; None: the shipped file.

    Returns
    -------
    dict of str to float
        ``{"table_delay_wander_rms_s": value}`` in s, rounded to 3 significant digits (the
        shipped value's precision).
    """
    cfg = copy.deepcopy(config or load_rig_parameters())
    lo, hi = (math.log(v) for v in FIT_RANGE_S)
    for _ in range(FIT_STEPS):
        mid = 0.5 * (lo + hi)
        cfg["calibration"][CALIBRATED] = math.exp(mid)
        if calibration_result(cfg) > TARGET_DB:
            lo = mid
        else:
            hi = mid
    value = math.exp(0.5 * (lo + hi))
    return {CALIBRATED: float(f"{value:.3g}")}


def derive_online_time_constant_s(config: dict | None = None) -> float:
    """The on-line rule's time constant on the validated twin (s).

    3 significant digits, the shipped ``[validated] online_time_constant_s``: the rig's on-line
    steps converted on the twin's S_hat of path 1 (seat pan, ``rig-single-6hz-sp1``) and path 2
    (dummy shoulder, ``rig-single-6hz-sp2``), identified as the benchmark identifies them (seed
    0) (:func:`design.controllers.rules.rig_online_time_constant_s`).

    Parameters
    ----------
    config : dict or None, optional
        The parsed ``rig_twin.toml`` to run on; None: the shipped file.

    Returns
    -------
    float
        The time constant in s.
    """
    from design.benchmark import scenario_paths
    from design.controllers import rules

    taps = {}
    for path, name in ((1, "rig-single-6hz-sp1"), (2, "rig-single-6hz-sp2")):
        secondary, _, _ = scenario_paths(_on_twin(get_scenario(name), config), SEED)
        taps[path] = (np.asarray(secondary.taps, dtype=float), secondary.fs_hz)

    def gain2(path: int, frequency_hz: float) -> float:
        return float(rules.secondary_gain(*taps[path], [frequency_hz])[0] ** 2)

    return float(f"{rules.rig_online_time_constant_s(gain2):.3g}")


def adaptation_period_s(data, tolerance_db: float = 3.0, median_s: float = 2.0) -> list[float]:
    """The thesis 8.4 measure, per segment: the adaptation period read off the spectrogram.

    The error sensor's spectrogram (Figure 8.18: "the initial adaption period is around 8
    seconds, and stable cancellation for each frequency is seen after the controllers were
    fully adapted"). Named ``adaptation_period_s``: :func:`design.metrics.adaptation_time_s` of
    the drop of the target tone lines, uncontrolled vs controlled, in 1-s windows every 0.25 s
    (a spectrogram's frames), smoothed by a 2-s running median: the seconds from the segment's
    start (from switch-on for the first) until the drop first comes within ``tolerance_db`` of
    its final value (the median over the segment's last ``evaluate_s``); the segment length if
    it never gets there. (Not the settling time, "stays within 3 dB", which on the validated
    twin reads the table's wander of the controlled level, 30-40 s whatever the step size;
    see :func:`design.metrics.adaptation_time_s`.)

    Parameters
    ----------
    data : RunData
        A run's arrays (:class:`design.benchmark.harness.RunData`: scenario, rate, sensors,
        uncontrolled ``off`` and controlled ``on`` outputs).
    tolerance_db : float, optional
        Allowed shortfall below the final drop in dB.
    median_s : float, optional
        Length of the running median in s.

    Returns
    -------
    list of float
        The adaptation period of each segment in s.
    """
    sc = data.scenario
    fs = data.fs_hz
    err = data.sensor_names.index(sc.error_sensor)
    starts = [round(s.start_s * fs) for s in sc.segments] + [data.on.shape[0]]
    out = []
    for seg, lo, hi in zip(sc.segments, starts[:-1], starts[1:], strict=True):
        start = max(lo, round(sc.switch_on_s * fs))
        t, track = metrics.attenuation_track(data.off[start:hi, err], data.on[start:hi, err],
                                             fs, seg.frequencies_hz)
        final = float(np.median(track[t >= t[-1] - sc.evaluate_s]))
        out.append(metrics.adaptation_time_s(t, track, final, tolerance_db, median_s))
    return out


def _row(result: str, thesis, twin: float, band, held_out: bool = True,
         unit: str = "dB") -> dict:
    lo, hi = band
    return {"result": result, "thesis": thesis, "twin": round(float(twin), 2),
            "band": [None if lo == -INF else lo, None if hi == INF else hi],
            "held_out": held_out, "within": bool(lo <= twin <= hi), "unit": unit}


def _peak(record: dict, sensor: str, f: str) -> float:
    return float(record["attenuation_peak_db"][sensor][f])


def _single_tone_rows(cfg) -> list[dict]:
    """Thesis 8.2.1: 6 Hz, path 1, off-line (the calibration) and on-line, three sensors."""
    sc = get_scenario("rig-single-6hz-sp1")
    off = _run(sc, "fxlms", cfg).record
    on = _run(sc, "fxlms-online", cfg).record
    rows = [_row("8.2 off-line 6 Hz seat pan (calibration)", 30.0,
                 _peak(off, "seat_pan", "6"), (24.0, 36.0), held_out=False),
            _row("8.2 on-line 6 Hz seat pan", 20.0, _peak(on, "seat_pan", "6"), (14.0, 26.0))]
    for label, rec in (("off-line", off), ("on-line", on)):
        for sensor in ("pelvis", "shoulder"):
            rows.append(_row(f"8.2 {label} 6 Hz {sensor} (> 15 dB)", 15.0,
                             _peak(rec, sensor, "6"), (15.0, INF)))
    return rows


def _harmonic_rows(cfg) -> list[dict]:
    """Thesis 8.3: 4/6/8/12 Hz at the seat pan, off-line over 20 dB each, on-line ~20/5 dB."""
    sc = get_scenario("rig-harmonics-4-6-8-12")
    off = _run(sc, "fxlms", cfg).record
    on = _run(sc, "fxlms-online", cfg).record
    rows = [_row(f"8.3 off-line {f} Hz (> 20 dB)", 20.0, _peak(off, "seat_pan", f), (20.0, INF))
            for f in ("4", "6", "8", "12")]
    for f, thesis in (("4", 20.0), ("6", 20.0), ("8", 20.0), ("12", 5.0)):
        rows.append(_row(f"8.3 on-line {f} Hz", thesis, _peak(on, "seat_pan", f),
                         (thesis - 6.0, thesis + 6.0)))
    return rows


def _switching_rows(cfg) -> list[dict]:
    """Thesis 8.4, on-line, paths 1 and 2, :func:`adaptation_period_s`. The thesis gives one
    figure, the initial adaptation period on path 1 (about 8 s); the switches it calls "rapid"
    (path 2's start "a short initial adaptive period"): those rows carry the issue's reading
    (within 8 s, not below 3 s) and say so."""
    rows = []
    for name, path in (("rig-switching-sp1", 1), ("rig-switching-sp2", 2)):
        data = _run(get_scenario(name), "fxlms-online", cfg)
        for k, (seg, t) in enumerate(zip(data.scenario.segments, adaptation_period_s(data),
                                         strict=True)):
            tones = "/".join(f"{f:g}" for f in seg.frequencies_hz)
            what = "initial adaptation" if k == 0 else "re-adaptation"
            words = "" if (k, path) == (0, 1) else " (thesis: 'rapid', no figure)"
            rows.append(_row(f"8.4 path {path} {what} {tones} Hz{words}", 8.0, t, (3.0, 8.0),
                             unit="s"))
    return rows


def _lowfreq_rows(cfg) -> list[dict]:
    """Thesis 8.5: on-line FXLMS holds the 6 Hz reduction under 0.5/1 Hz, no saturation."""
    rows = []
    for name, label in (("rig-lowfreq-0.5hz", "0.5 Hz"), ("rig-lowfreq-1hz", "1 Hz")):
        rec = _run(get_scenario(name), "fxlms-online", cfg).record
        rows.append(_row(f"8.5 on-line 6 Hz under the {label} disturbance", 20.0,
                         _peak(rec, "seat_pan", "6"), (14.0, 26.0)))
        rows.append(_row(f"8.5 on-line saturated fraction, {label} disturbance", 0.0,
                         rec["saturated_fraction"], (0.0, 0.0), unit="1"))
    return rows


# Chapter 6 tests: 30 s, controller on at 10 s; spectra of 4-10 s (uncontrolled) and 15-30 s
# (controlled) of the same run; single-tone peaks 0.02/0.05/0.08/0.13 g at 2/4/6/8 Hz (6.3.1).
CH6_SINGLE = ((2.0, 0.02), (4.0, 0.05), (6.0, 0.08), (8.0, 0.13))
CH6_HARMONICS = (2.0, 4.0, 6.0, 8.0, 10.0)


def _ch6_scenario(name: str, tones, peak_g: float, disturbances=()) -> Scenario:
    return Scenario(name, "thesis chapter 6 test", "rig-twin",
                    segments=(Segment(0.0, tuple(tones), (1.0,) * len(tones)),),
                    error_sensor="seat_pan", switch_on_s=10.0, duration_s=30.0,
                    peak_m_s2=peak_g * G, disturbances=tuple(disturbances), evaluate_s=15.0)


def _ffpi_run(sc: Scenario, settings: str, cfg):
    """FF+PI with the thesis's own settings: V of the accelerometer channel in, the xPC signal
    (N per actuator) out, so the gains are scaled by the channel's V/(m/s^2) over the drive's
    N per V (``xpc_per_command_unit``) for the twin's m/s^2 in and V out."""
    from design.benchmark import scenario_paths, scenario_plant
    from design.controllers import design_controller
    from design.controllers.ffpi import FfpiOptions

    twin = _on_twin(sc, cfg)
    plant = scenario_plant(twin)
    secondary, primary, _ = scenario_paths(twin, SEED)
    options = FfpiOptions(command_limit=plant.command_limit,
                          frequencies_hz=(sc.segments[0].frequencies_hz[0],), settings=settings,
                          input_v_per_unit=plant.description["sensor_v_per_m_s2"]
                          / plant.description["xpc_per_command_unit"])
    ctrl = design_controller("ffpi", secondary, primary, options)
    return _run(sc, "ffpi", cfg, ctrl=ctrl)


def _ch6_drop(data, f: float) -> float:
    """Thesis chapter 6 measure: peak drop, 4-10 s uncontrolled vs 15-30 s controlled."""
    fs = data.fs_hz
    y = data.on[:, data.sensor_names.index("seat_pan")]
    return metrics.peak_attenuation_db(y[int(4 * fs):int(10 * fs)], y[int(15 * fs):], fs, f)


def _ffpi_rows(cfg) -> list[dict]:
    """Chapter 6 with the thesis's settings: up to ~70 % on single tones, no substantial
    reduction of five harmonics, saturation under the 1 Hz disturbance."""
    best = 0.0
    for f, peak in CH6_SINGLE:
        data = _ffpi_run(_ch6_scenario(f"ch6-{f:g}hz", (f,), peak), "table-6.2", cfg)
        best = max(best, 100.0 * (1.0 - 10 ** (-_ch6_drop(data, f) / 20.0)))
    harm = _ffpi_run(_ch6_scenario("ch6-harmonics", CH6_HARMONICS, 0.1), "section-6.3.2", cfg)
    median = float(np.median([_ch6_drop(harm, f) for f in CH6_HARMONICS]))
    dist = _ffpi_run(_ch6_scenario("ch6-1hz", (6.0,), 0.1, ((1.0, 0.09 * G),)), "table-6.2",
                     cfg)
    return [_row("6.3.1 FF+PI best single-tone reduction (up to ~70 %)", 70.0, best,
                 (40.4, 85.0), unit="%"),
            _row("6.3.2 FF+PI five harmonics, median reduction (no substantial)", 0.0, median,
                 (-INF, 6.0)),
            _row("6.3.3 FF+PI saturated fraction under the 1 Hz disturbance (saturates)", 1.0,
                 dist.record["saturated_fraction"], (1e-3, 1.0), unit="1")]


def validation_rows(config: dict | None = None) -> dict:
    """The validation table (see module).

    Parameters
    ----------
    config : dict or None, optional
        The parsed ``rig_twin.toml`` to run on; None: the shipped file.

    Returns
    -------
    dict
        ``calibrated`` ({name: value} of the calibrated parameter) and ``rows``: per result
        ``result``, ``thesis``, ``twin``, ``band`` ([lo, hi], None for an open end),
        ``held_out``, ``within`` and ``unit``.
    """
    cfg = config or load_rig_parameters()
    rows = (_single_tone_rows(cfg) + _harmonic_rows(cfg) + _switching_rows(cfg)
            + _lowfreq_rows(cfg) + _ffpi_rows(cfg))
    return {"calibrated": {CALIBRATED: float(cfg["calibration"][CALIBRATED])}, "rows": rows}


def format_validation(table: dict) -> str:
    """The validation table as text: result, thesis, twin, band, held out, in or out.

    Parameters
    ----------
    table : dict
        The result of :func:`validation_rows`.

    Returns
    -------
    str
        A header, one line per row and the count of held-out results within their band.
    """
    cal = ", ".join(f"{k} = {v:g}" for k, v in table["calibrated"].items())
    lines = [f"validated rig twin, calibrated: {cal}",
             f"{'result':72s} {'thesis':>7} {'twin':>8} {'band':>15}  held-out  within"]
    for r in table["rows"]:
        lo, hi = r["band"]
        band = f"[{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}]"
        lines.append(f"{r['result']:72s} {r['thesis']:>7g} {r['twin']:>8.2f} {band:>15}  "
                     f"{'yes' if r['held_out'] else 'no':>8}  {'in' if r['within'] else 'OUT'}"
                     f" {r['unit']}")
    n_in = sum(r["within"] for r in table["rows"] if r["held_out"])
    n_held = sum(r["held_out"] for r in table["rows"])
    lines.append(f"held-out results within their band: {n_in} of {n_held}")
    return "\n".join(lines)
