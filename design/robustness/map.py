"""Robustness to model error: a controller on a plant whose true secondary path is perturbed.

For each point (gain error g dB, phase error p deg) of a grid, the given controller (reset)
runs on the scenario's plant with the command path of :func:`design.closed_loop.command_path`
between it and the plant: the true secondary path is 10^(g/20) e^{jp} times the plant's own at
the scenario's first target (the first frequency of the first segment), exactly there, realised
by a gain and two first-order all-pass sections (causal, unit gain at every frequency). Each
point is one :func:`design.benchmark.simulate_run` with the same seed (same base motion and
sensor noise), so the uncontrolled run and the bound are shared.

Textbook condition (Morgan 1980; Boucher, Elliott and Nelson 1991): for slow adaptation the
narrow-band FXLMS converges when the phase error between S_hat and S at the tone is below
90 degrees, cos(phase error) > 0; its time constant grows as tau / cos(phase error), and a gain
error only rescales the step. Two things move the edge of a real loop:

- **the step is not infinitely small.** A sub-controller is an integrator of loop gain
  a = (alpha / 2) g per sample (rad/sample, alpha = mu |S_hat(f)|^2, the normalised step)
  closed through the true path, which delays the weight dynamics by its group delay at the
  target, tau (samples). The weight error then obeys e(n+1) = e(n) - a e^{jp} e(n - tau), whose
  edge is |p| = 90 deg - a tau (rad): the first-order edge. tau is the plant's own group delay
  plus the perturbation's: any causal phase shift has group delay, and the two all-pass
  sections that give 80 degrees at 6 Hz delay the envelope by about 34 samples at 1 kHz. With
  the default step (alpha = 0.008, tau_c = 0.25 s) that moves the edge a few degrees inside
  90; a target on a lightly damped mode (tau ~ 1 / (zeta omega_n), hundreds of samples), or
  an FIR cut before its ringing has died (whose phase ripples), moves it much further. The
  header gives this estimate per side (``textbook.predicted_edge_deg``).
- **S_hat is not S.** The grid's phase error is added to the plant's own; the loop sees the
  total phase error, nominal + angle(S_true / S_hat) at the target. An identified plant knows
  its true path (``Plant.true_secondary_taps``), so the header gives the model's phase error
  and the edge in total phase error. The nonlinear rig twin has no single true path
  (friction and backlash make its response depend on the amplitude, so the S_hat identified
  with white noise need not be the tone's operating point): ``model_phase_error_deg`` is null
  there and its edge is stated in nominal phase error only.

Divergence (``diverged``, with its ``reasons``) is any of, after switch-on:

- ``watchdog``: at least one watchdog event (an error beyond ``limits.error_limit``, or a
  weight beyond ``limits.weight_limit`` or non-finite);
- ``weights``: the largest |adaptive weight| (``Controller.weights``: the benchmark's trace
  of every 10th sample, and the final weights) at or above ``WEIGHT_FRACTION`` x the weight
  limit;
- ``saturation``: more than ``SATURATION_FRACTION`` of the samples at the command limit or
  saturated in the plant (the record's ``saturated_fraction``);
- ``amplification``: over the evaluation window, the error sensor's r.m.s. more than
  ``AMPLIFICATION_DB`` above the uncontrolled one, or its tone at a target more than
  ``AMPLIFICATION_DB`` above (a negative ``attenuation_db``).

The tone attenuation alone is not a divergence test: a weight error that rotates (a loop at
90 degrees) moves the residual off the target frequency, where the lock-in fit at the exact
target no longer sees it; the broadband ``rms_attenuation_db`` does.

Run length: near 90 degrees a converging run is slow (tau / cos p) and a diverging one grows
slowly, so the default duration is switch-on + ``SETTLE_TIME_CONSTANTS`` (40) controller time
constants + the evaluation window (never shorter than the scenario's own): at 85 degrees that
is 3.5 time constants of the slowed loop (-30 dB of the initial error), while a point at
95 degrees has grown by e^3.5 (x 33) and reaches the limits. Exactly at 90 degrees the loop is
neutral to first order and the outcome depends on the run length and the leakage.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from design import metrics
from design.benchmark.harness import resolve_scenario, scenario_plant, simulate_run
from design.closed_loop import command_path
from design.controllers import Controller
from design.controllers.common import response_at
from design.export import load_controller
from design.robustness.grid import _check_grid
from design.scenarios import Scenario
from seatbase.errors import InputError
from seatbase.files import atomic_write_json, sha256_of_file

FORMAT = "activeseat-robustness"
FORMAT_VERSION = 1
DEFAULT_GAINS = "-6:6:3"
DEFAULT_PHASES = "-150:150:10"
SETTLE_TIME_CONSTANTS = 40.0
WEIGHT_FRACTION = 0.9
SATURATION_FRACTION = 0.01
AMPLIFICATION_DB = 1.0
REFERENCES = ("Morgan, D. R. (1980) An analysis of multiple correlation cancellation loops "
              "with a filter in the auxiliary path, IEEE Trans. ASSP 28(4), 454-467",
              "Boucher, C. C., Elliott, S. J. and Nelson, P. A. (1991) Effect of errors in the "
              "plant model on the performance of algorithms for adaptive feedforward control, "
              "IEE Proc. F 138(4), 313-319")


@dataclass(frozen=True)
class RobustnessPoint:
    """One grid point.

    Attributes
    ----------
    gain_error_db, phase_error_deg : the perturbation of the true secondary path at the target
        (dB, deg; the grid's nominal values).
    total_phase_error_deg : phase error the loop sees at the target, nominal + angle(S_true /
        S_hat) (deg, wrapped to (-180, 180]); None where the plant's true path is unknown.
    attenuation_db : {sensor: {target: dB}} tone attenuation over the evaluation window, as in
        BENCH.json (None where not available).
    rms_attenuation_db : error sensor r.m.s., uncontrolled over controlled, evaluation window
        (dB; negative: amplified).
    diverged : whether any divergence criterion holds (module docstring); ``reasons`` names
        them ("watchdog", "weights", "saturation", "amplification").
    force_peak : largest |command| after switch-on, in ``RobustnessMap.force_unit`` (N where
        the plant states its drive gain, else the command unit).
    watchdog_events : watchdog events of the run.
    saturated_fraction : fraction of the samples after switch-on at the command limit or
        saturated in the plant.
    weight_peak_fraction : largest |adaptive weight| over the weight limit.
    """

    gain_error_db: float
    phase_error_deg: float
    total_phase_error_deg: float | None
    attenuation_db: dict
    rms_attenuation_db: float
    diverged: bool
    reasons: tuple[str, ...]
    force_peak: float
    watchdog_events: int
    saturated_fraction: float
    weight_peak_fraction: float


@dataclass(frozen=True)
class RobustnessMap:
    """A robustness map (see the module docstring); :func:`map_document` is its JSON form.

    Attributes
    ----------
    controller : {file, sha256, kind}; file and sha256 None for a controller given as an object.
    plant : {name, source, command_unit, fs_hz, description}.
    scenario : {name, error_sensor, switch_on_s, duration_s (as run), evaluate_s,
        scenario_duration_s (the file's)}.
    seed : seed of the base motion and sensor noise.
    target_hz : the frequency where the phase error is exact (the first target).
    duration_rule : how ``scenario.duration_s`` was chosen.
    time_constant_s : the controller's convergence time constant at the target (s; None if not
        known for its kind).
    gains_db, phases_deg : the grid (sorted).
    points : one :class:`RobustnessPoint` per grid point, gain-major.
    stability_edge : at 0 dB gain error, per side ("negative", "positive"): the smallest
        |phase error| that diverged (``diverged_deg``) and the largest one below it that did
        not (``stable_deg``), in nominal and (where known) total phase error; None when 0 dB
        is not in the grid.
    model_phase_error_deg : angle(S_true / S_hat) at the target (deg), None if S_true unknown.
    textbook : the condition, its references and the first-order edge of this loop.
    divergence_rule : the thresholds of the divergence criteria.
    force_unit : unit of ``force_peak``.
    wall_s : run time (s).
    """

    controller: dict
    plant: dict
    scenario: dict
    seed: int
    target_hz: float
    duration_rule: str
    time_constant_s: float | None
    gains_db: tuple[float, ...]
    phases_deg: tuple[float, ...]
    points: tuple[RobustnessPoint, ...]
    stability_edge: dict | None
    model_phase_error_deg: float | None
    textbook: dict
    divergence_rule: dict
    force_unit: str
    wall_s: float


# ------------------------------------------------------------------------------ helpers
def _wrap_deg(x: float) -> float:
    """Wrap an angle to (-180, 180] degrees."""
    return float(180.0 - (180.0 - x) % 360.0)


def _narrowband_alpha(controller: Controller, target_hz: float) -> float | None:
    """Normalised step alpha = mu |S_hat(f)|^2 of the narrow-band sub-controller of the
    target (fixed mode: the nearest frequency; harmonics: the first), None for other kinds."""
    c = controller.config["coefficients"]
    if not {"step_sizes", "step_normalized", "secondary_taps"} <= set(c):
        return None
    steps = np.asarray(c["step_sizes"], dtype=float)
    index = 0
    if c.get("mode") == "fixed":
        index = int(np.argmin(np.abs(np.asarray(c["frequencies_hz"], dtype=float) - target_hz)))
    if c["step_normalized"]:
        return float(steps[index])
    gain2 = float(np.abs(response_at(c["secondary_taps"], controller.fs_hz, target_hz)[0]) ** 2)
    return float(steps[index]) * gain2


def time_constant_s(controller: Controller, target_hz: float) -> float | None:
    """The controller's convergence time constant at the target (s), with S_hat = S.

    Narrow-band kinds: 2 / (alpha fs) (the rule of :mod:`design.controllers.rules`); other
    kinds: their ``time_constant_s`` design option if they have one; else None.
    """
    alpha = _narrowband_alpha(controller, target_hz)
    if alpha is not None:
        return 2.0 / (alpha * controller.fs_hz)
    tau = getattr(controller.options, "time_constant_s", None)
    return float(tau) if isinstance(tau, int | float) and tau > 0 else None


def _group_delay_samples(taps: np.ndarray, fs_hz: float, f_hz: float) -> float:
    """-d angle / d omega of an FIR at ``f_hz`` (samples), by a central difference."""
    df = 1e-3 * f_hz
    h = response_at(taps, fs_hz, [f_hz - df, f_hz + df])
    dphi = float(np.angle(h[1] / h[0]))
    return -dphi / (2.0 * math.pi * 2.0 * df / fs_hz)


def _path_group_delay_samples(phase_deg: float, f_hz: float, fs_hz: float) -> float:
    """Group delay (samples) at ``f_hz`` of the two all-pass sections of
    :func:`design.closed_loop.command_path` for a phase error ``phase_deg``."""
    c = command_path(0.0, phase_deg, f_hz, fs_hz)[2]
    if c == 1.0:    # no lag: the sections are the identity
        return 0.0
    w = 2.0 * math.pi * f_hz / fs_hz
    # one section (c + z^-1) / (1 + c z^-1): tau = (1 - c^2) / (1 + 2 c cos w + c^2)
    return 2.0 * (1.0 - c * c) / (1.0 + 2.0 * c * math.cos(w) + c * c)


def predicted_edge_deg(alpha: float, delay_samples: float, model_deg: float, f_hz: float,
                       fs_hz: float) -> dict:
    """First-order stability edge of a narrow-band FXLMS sub-controller at 0 dB gain error.

    Parameters
    ----------
    alpha : normalised step mu |S_hat(f)|^2 (the loop gain per sample is alpha / 2).
    delay_samples : group delay of the true path at the target (samples).
    model_deg : phase of S_true / S_hat at the target (deg), added to the nominal error.
    f_hz, fs_hz : target and sampling rate (Hz).

    Returns
    -------
    {"negative": deg, "positive": deg}: per side, the smallest nominal |phase error| (0.1 deg
    resolution, searched up to 180 deg; None if not reached) at which
    |nominal + model| >= 90 - (alpha / 2) (delay + all-pass delay) in degrees.
    """
    out = {}
    for name, sign in (("negative", -1.0), ("positive", 1.0)):
        out[name] = None
        for p in np.arange(0.0, 180.05, 0.1) * sign:
            tau = delay_samples + _path_group_delay_samples(float(p), f_hz, fs_hz)
            if abs(_wrap_deg(p + model_deg)) >= 90.0 - math.degrees(0.5 * alpha * tau):
                out[name] = round(float(p), 1)
                break
    return out


def _duration(scenario: Scenario, tau: float | None, duration_s: float | None):
    """(scenario with its run length, rule text)."""
    if duration_s is not None:
        if not (math.isfinite(duration_s) and duration_s > scenario.switch_on_s):
            raise InputError(f"--duration-s: must exceed the switch-on time "
                             f"{scenario.switch_on_s:g} s, got {duration_s:g}")
        rule = "given"
    elif tau is None:
        duration_s = scenario.duration_s
        rule = "the scenario's (no time constant known for this controller kind)"
    else:
        needed = scenario.switch_on_s + SETTLE_TIME_CONSTANTS * tau + scenario.evaluate_s
        duration_s = max(scenario.duration_s, needed)
        rule = (f"max(scenario's {scenario.duration_s:g} s, switch-on + "
                f"{SETTLE_TIME_CONSTANTS:g} tau + evaluation window), tau = {tau:.4g} s")
    if scenario.segments[-1].start_s >= duration_s:
        raise InputError(f"--duration-s: {duration_s:g} s ends before the scenario's last "
                         f"segment starts ({scenario.segments[-1].start_s:g} s)")
    evaluate = min(scenario.evaluate_s, duration_s - max(scenario.switch_on_s,
                                                          scenario.segments[-1].start_s))
    return dataclasses.replace(scenario, duration_s=float(duration_s),
                               evaluate_s=float(evaluate)), rule


def _edge_side(rows: list[RobustnessPoint], sign: int, model_deg: float | None) -> dict:
    """Smallest |phase| that diverged on one side of 0 and the largest stable one below it."""
    side = sorted((p for p in rows if p.phase_error_deg * sign > 0 or p.phase_error_deg == 0),
                  key=lambda p: abs(p.phase_error_deg))
    diverged = next((p for p in side if p.diverged), None)
    edge = None if diverged is None else diverged.phase_error_deg
    stable = [p.phase_error_deg for p in side if not p.diverged
              and (edge is None or abs(p.phase_error_deg) < abs(edge))]
    out = {"diverged_deg": edge, "stable_deg": stable[-1] if stable else None}
    if model_deg is not None:
        for key in ("diverged_deg", "stable_deg"):
            value = out[key]
            out[key.replace("_deg", "_total_deg")] = (None if value is None
                                                      else _wrap_deg(value + model_deg))
    return out


def _force_scale(plant) -> tuple[float, str]:
    """(factor, unit) from the command to the actuator force (N) where the plant states it."""
    gain = plant.description.get("drive_gain_n_per_v")
    if isinstance(gain, int | float) and plant.command_unit == "V":
        return float(gain), "N"
    return 1.0, plant.command_unit


def _rms_db(off: np.ndarray, on: np.ndarray) -> float:
    r_on, r_off = metrics.rms(on), metrics.rms(off)
    if r_on == 0.0 or r_off == 0.0:
        return math.inf if r_on == 0.0 and r_off > 0.0 else 0.0
    return 20.0 * math.log10(r_off / r_on)


def _point(data, ctrl: Controller, gain: float, phase: float, model_deg: float | None,
           force_scale: float) -> RobustnessPoint:
    record = data.record
    scenario = data.scenario
    err = data.sensor_names.index(scenario.error_sensor)
    n_eval = int(scenario.evaluate_s * data.fs_hz)
    rms_db = _rms_db(data.off[-n_eval:, err], data.on[-n_eval:, err])
    weight_limit = float(ctrl.config["limits"]["weight_limit"])
    final = ctrl.weights
    peak_w = max(float(np.max(np.abs(final))) if final.size else 0.0,
                 float(np.max(np.abs(data.trace))) if data.trace.size else 0.0)
    tones = [v for v in record["attenuation_db"][scenario.error_sensor].values()
             if v is not None]
    reasons = []
    if record["watchdog_events"] > 0:
        reasons.append("watchdog")
    if peak_w >= WEIGHT_FRACTION * weight_limit:
        reasons.append("weights")
    if record["saturated_fraction"] > SATURATION_FRACTION:
        reasons.append("saturation")
    if rms_db < -AMPLIFICATION_DB or any(v < -AMPLIFICATION_DB for v in tones):
        reasons.append("amplification")
    return RobustnessPoint(
        gain_error_db=float(gain), phase_error_deg=float(phase),
        total_phase_error_deg=None if model_deg is None else _wrap_deg(phase + model_deg),
        attenuation_db=record["attenuation_db"], rms_attenuation_db=rms_db,
        diverged=bool(reasons), reasons=tuple(reasons),
        force_peak=float(record["command_peak"]) * force_scale,
        watchdog_events=int(record["watchdog_events"]),
        saturated_fraction=float(record["saturated_fraction"]),
        weight_peak_fraction=peak_w / weight_limit)


# ------------------------------------------------------------------------------ the map
def robustness_map(controller: Controller | str | os.PathLike, plant: str | None,
                   scenario: str | Scenario, gains_db, phases_deg, seed: int = 0,
                   duration_s: float | None = None, progress=None) -> RobustnessMap:
    """Map attenuation and divergence of ``controller`` over gain and phase errors of S.

    Parameters
    ----------
    controller : a CONTROLLER.json (loaded with :func:`design.export.load_controller`, its
        sha256 recorded) or a :class:`Controller`; it is reset before each run.
    plant : a registered plant name or a PLANT.toml; None: the scenario's own plant.
    scenario : a shipped scenario name, a SCENARIO.toml or a :class:`Scenario`.
    gains_db, phases_deg : the grid of gain (dB) and phase (deg) errors of the true secondary
        path at the scenario's first target (e.g. from :func:`parse_grid`).
    seed : seed of the base motion and sensor noise (the same for every point).
    duration_s : run length (s) replacing the scenario's; None: the default rule (module
        docstring).
    progress : called with (gain_db, phase_deg) after each point.

    Returns
    -------
    RobustnessMap. Raises InputError (one line) on bad input, before any point is run.
    """
    t0 = time.perf_counter()
    if isinstance(controller, Controller):
        ctrl, source = controller, {"file": None, "sha256": None}
    else:
        ctrl = load_controller(controller)
        source = {"file": str(Path(controller).resolve()), "sha256": sha256_of_file(controller)}
    gains = _check_grid(gains_db, "--gain-error-db")
    phases = _check_grid(phases_deg, "--phase-error-deg")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"--seed: must be a non-negative integer, got {seed!r}")
    scn = resolve_scenario(scenario, plant)
    the_plant = scenario_plant(scn)
    if the_plant.fs_hz != ctrl.fs_hz:
        raise InputError(f"--controller-file: designed at {ctrl.fs_hz:g} Hz, plant "
                         f"{the_plant.name} runs at {the_plant.fs_hz:g} Hz")
    target = float(scn.segments[0].frequencies_hz[0])
    if not 0.0 < target < 0.5 * the_plant.fs_hz:
        raise InputError(f"--scenario: the target {target:g} Hz is not below Nyquist "
                         f"({0.5 * the_plant.fs_hz:g} Hz)")
    tau = time_constant_s(ctrl, target)
    scenario_duration = scn.duration_s
    scn, rule = _duration(scn, tau, duration_s)
    s_hat = ctrl.config["coefficients"].get("secondary_taps")
    if np.ndim(s_hat) != 1:   # a multichannel S_hat (n_err, n_cmd, L): no single phase error
        s_hat = None
    s_true = the_plant.true_secondary_taps
    model_deg = None
    if s_hat is not None and s_true is not None:
        ratio = (response_at(s_true, the_plant.fs_hz, target)[0]
                 / response_at(s_hat, the_plant.fs_hz, target)[0])
        model_deg = float(np.degrees(np.angle(ratio)))
    force_scale, force_unit = _force_scale(the_plant)
    points = []
    for g in gains:
        for p in phases:
            data = simulate_run(scn, ctrl.name, int(seed), controller=ctrl,
                                secondary_error=(g, p))
            points.append(_point(data, ctrl, g, p, model_deg, force_scale))
            if progress is not None:
                progress(g, p)
    edge = None
    if 0.0 in gains:
        row = [p for p in points if p.gain_error_db == 0.0]
        edge = {"gain_error_db": 0.0, "negative": _edge_side(row, -1, model_deg),
                "positive": _edge_side(row, 1, model_deg)}
    textbook = {
        "condition": "cos(phase error at the tone) > 0 for slow adaptation: converges for "
                     "|phase error| < 90 deg, diverges beyond",
        "edge_deg": 90.0,
        "references": list(REFERENCES),
        "prediction": "first order at 0 dB gain error, per side: the smallest nominal |phase "
                      "error| p with |p + model error| >= 90 deg - (alpha / 2) tau, tau the group "
                      "delay at the target of the true path (S where known, else S_hat) and the "
                      "perturbation's all-pass sections",
        "alpha": None, "group_delay_samples": None, "predicted_edge_deg": None,
    }
    alpha = _narrowband_alpha(ctrl, target)
    path = s_true if s_true is not None else s_hat
    if alpha is not None and path is not None:
        delay = _group_delay_samples(np.asarray(path, dtype=float), the_plant.fs_hz, target)
        textbook.update(alpha=alpha, group_delay_samples=delay,
                        predicted_edge_deg=predicted_edge_deg(alpha, delay, model_deg or 0.0,
                                                              target, the_plant.fs_hz))
    return RobustnessMap(
        controller={**source, "kind": ctrl.name},
        plant={"name": the_plant.name, "source": plant if plant is not None else scn.plant,
               "command_unit": the_plant.command_unit, "fs_hz": the_plant.fs_hz,
               "description": the_plant.description},
        scenario={"name": scn.name, "error_sensor": scn.error_sensor,
                  "switch_on_s": scn.switch_on_s, "duration_s": scn.duration_s,
                  "evaluate_s": scn.evaluate_s,
                  "scenario_duration_s": scenario_duration},
        seed=int(seed), target_hz=target, duration_rule=rule, time_constant_s=tau,
        gains_db=gains, phases_deg=phases, points=tuple(points), stability_edge=edge,
        model_phase_error_deg=model_deg, textbook=textbook,
        divergence_rule={"watchdog_events_above": 0, "weight_fraction_at_least": WEIGHT_FRACTION,
                         "saturated_fraction_above": SATURATION_FRACTION,
                         "amplification_db_above": AMPLIFICATION_DB},
        force_unit=force_unit, wall_s=time.perf_counter() - t0)


# ------------------------------------------------------------------------------ outputs
def map_document(result: RobustnessMap) -> dict:
    """The JSON-able ROBUST.json document of a map (``format``, the header, ``points``)."""
    doc = {"format": FORMAT, "format_version": FORMAT_VERSION}
    for f in dataclasses.fields(result):
        value = getattr(result, f.name)
        if f.name == "points":
            value = [dataclasses.asdict(p) for p in value]
            for p in value:
                p["reasons"] = list(p["reasons"])
        elif isinstance(value, tuple):
            value = list(value)
        doc[f.name] = value
    return doc


def write_map_json(path: str | os.PathLike, result: RobustnessMap) -> Path:
    """Write ROBUST.json atomically."""
    return atomic_write_json(path, map_document(result))
