"""The benchmark harness: (scenario, controller, seed) -> a plain result record.

For each run: build the scenario's plant; identify the secondary path S off-line on it (white
noise force on the command, base at rest, FIR by ``sysid.fir.identify_fir``) and the primary
path P (white base acceleration, no command); design the controller with
``design.controllers.design_controller`` by its default rules; then run the compiled closed
loop (:mod:`design.closed_loop`) and, with the same seed (same sensor noise), the uncontrolled
plant. "before" values are the uncontrolled run, "after" the controlled one, both over the
steady window at the end of each segment (the last ``evaluate_s`` seconds), so time-varying
scenarios (switching, mass change) compare like with like. Everything is a pure function of
(scenario, controller, seed).
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass

import numpy as np

from design import metrics
from design.closed_loop import run_closed_loop
from design.plants import Plant, build_plant, plant_counters
from design.scenarios import SCENARIOS, Scenario, base_signal, get_scenario
from fitting.errors import InputError

CONTROLLERS = ("ffpi", "fxlms", "fxlms-broadband", "fxlms-online", "lqg")
IDENT_DURATION_S = 20.0
IDENT_FORCE_RMS = {"rig-twin": 100.0, "thesis-sim": 1.0}      # command noise (N or 1)
IDENT_BASE_RMS = {"rig-twin": 1.0, "thesis-sim": 1.0}         # base noise for P (m/s^2)
COMMAND_LIMIT = {"thesis-sim": 100.0}                          # rig-twin: the actuators' peak
MAX_TRACE = 64


def check_controller(name: str) -> str:
    """Validate a controller name (one-line InputError listing the known ones)."""
    if name not in CONTROLLERS:
        raise InputError(f"unknown controller {name!r} (known: {', '.join(CONTROLLERS)}, all)")
    return name


def scenario_plant(scenario: Scenario) -> Plant:
    """The plant of a scenario, with its options."""
    return build_plant(scenario.plant, **dict(scenario.plant_options))


def _initial_plant(scenario: Scenario) -> Plant:
    """The plant as it is at switch-on (before any mass change), used for identification."""
    options = dict(scenario.plant_options)
    options.pop("mass_change", None)
    options.pop("damper_drift_per_s", None)
    return build_plant(scenario.plant, **options)


@functools.lru_cache(maxsize=32)
def identify_paths(scenario_name: str, seed: int):
    """Off-line S and P of a scenario's plant (``sysid.paths.PathModel``), cached per seed."""
    from sysid.fir import fit_percent, identify_fir
    from sysid.paths import PathModel

    scenario = get_scenario(scenario_name)
    plant = _initial_plant(scenario)
    rng = np.random.default_rng(int(seed) + 7919)
    n = int(IDENT_DURATION_S * plant.fs_hz)
    idx = plant.sensor_index(scenario.error_sensor)
    taps = scenario.secondary_taps
    u = IDENT_FORCE_RMS[plant.name] * rng.standard_normal(n)
    y = plant.simulate(np.zeros(n), u, seed=int(seed) + 1)[:, idx]
    s_taps = identify_fir(u, y, taps)
    b = IDENT_BASE_RMS[plant.name] * rng.standard_normal(n)
    yp = plant.simulate(b, np.zeros(n), seed=int(seed) + 2)[:, idx]
    p_taps = identify_fir(b, yp, taps)

    def fir_out(x, h):
        return np.convolve(x, h)[: x.size]

    unit = plant.command_unit
    secondary = PathModel(kind="fir", fs_hz=plant.fs_hz, input="command",
                          output=scenario.error_sensor,
                          taps=s_taps, fit_percent=fit_percent(y, fir_out(u, s_taps)),
                          method=f"benchmark white-noise FIR ({unit})")
    primary = PathModel(kind="fir", fs_hz=plant.fs_hz, input="base_accel",
                        output=scenario.error_sensor, taps=p_taps,
                        fit_percent=fit_percent(yp, fir_out(b, p_taps)),
                        method="benchmark white-noise FIR")
    return secondary, primary


@functools.lru_cache(maxsize=16)
def _uncontrolled(scenario_name: str, seed: int) -> np.ndarray:
    """The plant's outputs without control (same base and sensor noise as the controlled run),
    shared by every controller of a (scenario, seed); read-only."""
    scenario = get_scenario(scenario_name)
    plant = scenario_plant(scenario)
    base = base_signal(scenario, seed, plant.fs_hz).base_m_s2
    off = plant.simulate(base, np.zeros(base.size), seed=seed)
    off.setflags(write=False)
    return off


def design_for(scenario: Scenario, controller: str, seed: int, base_rms: float):
    """Design ``controller`` for ``scenario`` by its default rules on the identified paths."""
    from design.controllers import design_controller

    secondary, primary = identify_paths(scenario.name, int(seed))
    limit = COMMAND_LIMIT.get(scenario.plant)
    if limit is None:
        limit = scenario_plant(scenario).description["force_limit_n"]
    first = scenario.segments[0].frequencies_hz
    kwargs: dict = {"force_limit_n": float(limit)}
    if controller in ("fxlms", "fxlms-online"):
        if scenario.harmonics is not None:
            kwargs.update(harmonics=list(scenario.harmonics),
                          fundamental_hz=first[0] / scenario.harmonics[0])
        else:
            kwargs.update(frequencies_hz=list(first))
    elif controller in ("lqg", "ffpi"):
        kwargs.update(frequencies_hz=list(first))
    else:
        kwargs.update(reference_rms=float(base_rms))
    return design_controller(controller, secondary, primary, **kwargs)


@dataclass(frozen=True)
class RunData:
    """Arrays of one run (for plots); ``record`` is the plain result."""

    scenario: Scenario
    fs_hz: float
    sensor_names: tuple[str, ...]
    off: np.ndarray
    on: np.ndarray
    commands: np.ndarray
    trace: np.ndarray
    trace_every: int
    record: dict


def simulate_run(scenario_name: str, controller_name: str, seed: int = 0,
                 controller=None) -> RunData:
    """Run one (scenario, controller, seed) and compute its record; keep the arrays.

    ``controller`` runs a given controller object (e.g. ``Runtime.load(...).controller`` of an
    exported CONTROLLER.json) instead of the one designed by the default rules; it must be of
    kind ``controller_name``.
    """
    t0 = time.perf_counter()
    scenario = get_scenario(scenario_name)
    check_controller(controller_name)
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"seed must be a non-negative integer, got {seed!r}")
    seed = int(seed)
    plant = scenario_plant(scenario)
    fs = plant.fs_hz
    exc = base_signal(scenario, seed, fs)
    n = exc.base_m_s2.size
    rng = np.random.default_rng(seed + 104729)
    noise = plant.params[13] if plant.name == "rig-twin" else 0.0
    reference = exc.base_m_s2 + noise * rng.standard_normal(n)
    if controller is None:
        ctrl = design_for(scenario, controller_name, seed, float(np.std(exc.base_m_s2)))
    elif controller.config["controller"] != controller_name:
        raise InputError(f"controller: a {controller.config['controller']!r} controller given "
                         f"for a {controller_name!r} run")
    else:
        ctrl = controller
    ctrl.reset()
    err_idx = plant.sensor_index(scenario.error_sensor)
    switch_on = round(scenario.switch_on_s * fs)
    lo, hi = ctrl.weights_range
    hi = min(hi, lo + MAX_TRACE)
    every = 10
    pstate = plant.new_state(seed)
    on, commands, trace = run_closed_loop(
        ctrl.kernel, ctrl.state, ctrl.params, plant.kernel, pstate, plant.params,
        exc.base_m_s2, exc.fundamental_hz, reference, err_idx, switch_on,
        n_sensors=len(plant.sensor_names), record=(lo, hi), record_every=every)
    counters = plant_counters(plant, pstate)
    off = _uncontrolled(scenario.name, seed)
    record = _record(scenario, controller_name, seed, plant, exc, off, on, commands, counters,
                     ctrl, switch_on)
    record["wall_s"] = time.perf_counter() - t0
    return RunData(scenario, fs, plant.sensor_names, off, on, commands, trace, every, record)


def run(scenario, controller, seed: int = 0) -> dict:
    """Pure function (scenario name or Scenario, controller name, seed) -> plain record."""
    name = scenario.name if isinstance(scenario, Scenario) else scenario
    return simulate_run(name, controller, seed).record


def _fkey(f: float) -> str:
    return f"{f:g}"


def _record(scenario, controller, seed, plant, exc, off, on, commands, counters, ctrl,
            switch_on) -> dict:
    fs = plant.fs_hz
    n = commands.size
    broadband = scenario.broadband_band_hz is not None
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
                attenuation[sensor][_fkey(f)] = value
                if c == err:
                    seg_att[_fkey(f)] = value
        start = max(lo, switch_on)
        settle = float("nan")
        if not broadband and hi - start >= int(2 * fs):
            t, track = metrics.attenuation_track(off[start:hi, err], on[start:hi, err], fs,
                                                 seg.frequencies_hz)
            # the final value by the same estimator as the track (the median of its steady
            # window), so that a bias between estimators does not count as not settled
            final = float(np.median(track[t >= (w0 - start) / fs]))
            settle = metrics.settling_time(t, track, final)
        segments.append({"start_s": lo / fs, "frequencies_hz": list(seg.frequencies_hz),
                         "attenuation_db": seg_att, "settling_s": settle})
    last_lo = max(exc.segment_bounds[-1][1] - nwin, switch_on)
    wk_before, wk_after, vdv_before, vdv_after = {}, {}, {}, {}
    for c, sensor in enumerate(plant.sensor_names):
        w_off = metrics.wk_filter(off[:, c], fs)[last_lo:]
        w_on = metrics.wk_filter(on[:, c], fs)[last_lo:]
        wk_before[sensor] = metrics.rms(w_off)
        wk_after[sensor] = metrics.rms(w_on)
        vdv_before[sensor] = metrics.vdv(w_off, fs)
        vdv_after[sensor] = metrics.vdv(w_on, fs)
    after = commands[switch_on:]
    limit = float(ctrl.config["limits"]["command_limit"])
    n_on = max(after.size, 1)
    clipped = int(np.count_nonzero(np.abs(after) >= 0.999 * limit))
    settles = [s["settling_s"] for s in segments if np.isfinite(s["settling_s"])]
    return {
        "scenario": scenario.name,
        "controller": controller,
        "seed": seed,
        "attenuation_db": attenuation,
        "wk_rms_before": wk_before,
        "wk_rms_after": wk_after,
        "vdv_before": vdv_before,
        "vdv_after": vdv_after,
        "settling_s": max(settles) if settles else None,
        "force_peak_n": float(np.max(np.abs(after))) if after.size else 0.0,
        "force_rms_n": metrics.rms(after) if after.size else 0.0,
        "saturated_fraction": min(1.0, (clipped + counters["saturated_samples"]) / n_on),
        "end_stop_fraction": counters["end_stop_samples"] / max(n, 1),
        "watchdog_events": int(ctrl.watchdog_events),
        "error_sensor": scenario.error_sensor,
        "segments": [{**s, "settling_s": s["settling_s"] if np.isfinite(s["settling_s"])
                      else None} for s in segments],
        "command_unit": plant.command_unit,
    }


def run_suite(scenarios, controllers, seed: int = 0, progress=None) -> list[dict]:
    """Run every (scenario, controller) pair; ``progress`` is called after each run."""
    out = []
    for s in scenarios:
        for c in controllers:
            out.append(run(s, c, seed))
            if progress is not None:
                progress(s, c)
    return out


def suite_names() -> tuple[str, ...]:
    """Scenario names of the suite, in order."""
    return tuple(SCENARIOS)


def format_table(records: list[dict]) -> str:
    """Terminal table: attenuation at the error sensor per tone, settling, force, saturation."""
    import pandas as pd

    rows = []
    for r in records:
        att = r["attenuation_db"][r["error_sensor"]]
        rows.append({
            "scenario": r["scenario"], "controller": r["controller"],
            "error": r["error_sensor"],
            "attenuation_db": " ".join(f"{f}:{v:.1f}" for f, v in att.items()),
            "settling_s": "-" if r["settling_s"] is None else f"{r['settling_s']:.1f}",
            "force_peak_n": f"{r['force_peak_n']:.1f}",
            "saturated": f"{r['saturated_fraction']:.3f}",
            "watchdog": r["watchdog_events"],
            "wall_s": f"{r['wall_s']:.2f}",
        })
    return pd.DataFrame(rows).to_string(index=False)


def write_plots(data: RunData, folder) -> list:
    """Chapter 8 plots of one run: spectra before/after per sensor, a spectrogram of the error
    sensor for multi-segment runs, tap-weight trajectories. Returns the written paths."""
    import io
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import scipy.signal

    from fitting.files import atomic_write_bytes

    out_dir = Path(folder)
    stem = f"{data.scenario.name}_{data.record['controller']}"
    written = []

    def save(fig, name):
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=90)
        plt.close(fig)
        written.append(atomic_write_bytes(out_dir / f"{stem}_{name}.png", buf.getvalue()))

    fs = data.fs_hz
    nwin = int(data.scenario.evaluate_s * fs)
    fig, axes = plt.subplots(len(data.sensor_names), 1, figsize=(7, 2.2 * len(data.sensor_names)),
                             squeeze=False)
    for c, sensor in enumerate(data.sensor_names):
        f, p_off = scipy.signal.welch(data.off[-nwin:, c], fs=fs, nperseg=min(nwin, 8192))
        _, p_on = scipy.signal.welch(data.on[-nwin:, c], fs=fs, nperseg=min(nwin, 8192))
        ax = axes[c, 0]
        ax.semilogy(f, p_off, label="before (uncontrolled)")
        ax.semilogy(f, p_on, label="after")
        ax.set_xlim(0, 30)
        ax.set_ylabel(f"{sensor}\nPSD")
        ax.legend(fontsize=7)
    axes[-1, 0].set_xlabel("frequency (Hz)")
    save(fig, "spectra")
    if len(data.scenario.segments) > 1:
        err = data.sensor_names.index(data.scenario.error_sensor)
        fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
        for ax, x, title in ((axes[0], data.off, "original"), (axes[1], data.on, "controlled")):
            f, t, sxx = scipy.signal.spectrogram(x[:, err], fs=fs, nperseg=2048, noverlap=1024)
            ax.pcolormesh(t, f, 10 * np.log10(sxx + 1e-12), shading="auto")
            ax.set_ylim(0, 30)
            ax.set_title(f"{data.scenario.error_sensor}: {title}")
            ax.set_ylabel("Hz")
        axes[-1].set_xlabel("time (s)")
        save(fig, "spectrogram")
    if data.trace.size:
        fig, ax = plt.subplots(figsize=(7, 3))
        t = np.arange(data.trace.shape[0]) * data.trace_every / fs
        ax.plot(t, data.trace, lw=0.7)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("weights")
        save(fig, "weights")
    return written
