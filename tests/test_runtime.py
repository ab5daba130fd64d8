"""Runtime loop: a design from files run on an unseen plant, and C99 runtime == Python runtime."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from activeseat.cli import main
from design.controllers import design_controller
from design.runtime import Runtime
from sysid.adaptive import fblms_identify
from sysid.paths import PathModel, save_path
from sysid.timeseries import read_recording, write_recording

FS = 1000.0


class UnseenPlant:
    """Two-mode secondary path with a 4 ms transport delay plus a one-sample converter delay,
    a single-mode primary path from the base, sensor noise: not one of the workbench's plants."""

    def __init__(self, seed: int):
        modes = [(9.0, 0.15, 0.03), (37.0, 0.08, -0.012)]
        num, den = np.zeros(1), np.ones(1)
        for f, z, g in modes:
            w = 2 * math.pi * f
            n_k, d_k = np.array([g * w * w]), np.array([1.0, 2 * z * w, w * w])
            num = np.polyadd(np.polymul(num, d_k), np.polymul(n_k, den))
            den = np.polymul(den, d_k)
        a, b, c, _, _ = scipy.signal.cont2discrete(scipy.signal.tf2ss(num, den), 1 / FS, "zoh")
        self.a, self.b, self.c = a, np.ravel(b), np.ravel(c)
        self.x = np.zeros(a.shape[0])
        self.delay = [0.0] * 5
        self.rng = np.random.default_rng(seed)
        w = 2 * math.pi * 4.5
        bp, ap, _ = scipy.signal.cont2discrete(([w * w], [1, 2 * 0.3 * w, w * w]), 1 / FS, "zoh")
        self.primary = (np.ravel(bp), ap)

    def disturbance(self, base: np.ndarray) -> np.ndarray:
        return scipy.signal.lfilter(*self.primary, base)

    def step(self, d: float, u: float) -> float:
        """Return the error sensor this sample, then apply command u (held until the next)."""
        y = d + float(self.c @ self.x) + 1e-3 * self.rng.standard_normal()
        self.delay.append(u)
        self.x = self.a @ self.x + self.b * self.delay.pop(0)
        return y


def test_unseen_plant_identified_designed_loaded_and_run_cancels_6hz(tmp_path):
    plant = UnseenPlant(seed=7)
    rng = np.random.default_rng(11)
    n_id = 20000
    u_id = 20.0 * rng.standard_normal(n_id)
    base_id = 0.2 * rng.standard_normal(n_id)
    d_id = plant.disturbance(base_id)
    y_id = np.array([plant.step(d_id[k], u_id[k]) for k in range(n_id)])
    recording = tmp_path / "rig.csv"
    write_recording(recording, FS, {"u": u_id, "seat_pan": y_id}, {"u": "N", "seat_pan": "m/s^2"})
    rec = read_recording(recording)
    ident = fblms_identify(rec.channels["u"], rec.channels["seat_pan"], taps=128, mu0=0.1)
    s_json = tmp_path / "S.json"
    save_path(s_json, PathModel("fir", FS, "u", "seat_pan", ident.taps, method="fblms"),
              data_path=recording)
    c_json = tmp_path / "CONTROLLER.json"
    assert main(["design", "--secondary", str(s_json), "--controller", "fxlms",
                 "--frequencies", "6", "--out", str(c_json)]) == 0
    rt = Runtime.load(c_json)
    assert rt.config["output"]["unit"] == "N" and rt.config["inputs"]["error"]["unit"] == "m/s^2"

    n = 30000
    t = np.arange(n) / FS
    base = 1.0 * np.sin(2 * math.pi * 6.0 * t) + 0.05 * rng.standard_normal(n)
    d = plant.disturbance(base)
    e = np.zeros(n)
    u = 0.0
    for k in range(n):
        e[k] = plant.step(d[k], u)
        u = rt.step(e[k]) if k >= 5000 else 0.0
    before = _tone_amplitude(e[:5000], 6.0)
    after = _tone_amplitude(e[-10000:], 6.0)
    attenuation = 20 * math.log10(before / after)
    print(f"unseen plant: 6 Hz attenuation {attenuation:.1f} dB (target >= 25)")
    assert attenuation >= 25.0
    assert rt.watchdog_events == 0


def _tone_amplitude(x: np.ndarray, f: float) -> float:
    t = np.arange(x.size) / FS
    return 2 * abs(np.mean(x * np.exp(-2j * math.pi * f * t)))


# ------------------------------------------------------------------------ C runtime
def _s_taps(n=128):
    b, a, _ = scipy.signal.cont2discrete(([1.2 * 157**2], [1, 2 * 0.2 * 157, 157**2]), 1 / FS,
                                         "zoh")
    impulse = np.zeros(n)
    impulse[0] = 1.0
    return np.r_[0.0, scipy.signal.lfilter(np.ravel(b), a, impulse)][:n]


def _recorded_run(rt: Runtime, s_taps, frequency):
    """A closed loop through the Python runtime against an FIR plant: errors and commands."""
    n = frequency.size
    t = np.arange(n) / FS
    phase = np.cumsum(np.where(np.isnan(frequency), 5.0, frequency)) / FS
    d = np.sin(2 * math.pi * phase) + 0.4 * np.sin(4 * math.pi * phase + 0.5) + 0.02 * np.sin(
        2 * math.pi * 37 * t)
    u = np.zeros(n + s_taps.size)
    e = np.zeros(n)
    size = s_taps.size
    for k in range(n):
        e[k] = d[k] + float(np.dot(s_taps[1:], u[k + 1 : size + k][::-1]))
        u[size + k] = rt.step(e[k], None, frequency[k])
    return e, u[size:]


@pytest.mark.parametrize("kind", ["fxlms", "fxlms-online"])
def test_c_runtime_equals_python_runtime_on_a_recorded_run(c_replay, tmp_path, kind):
    s_taps = _s_taps()
    secondary = PathModel("fir", FS, "u", "e", s_taps)
    if kind == "fxlms":
        ctrl = design_controller(kind, secondary, harmonics=[1, 2], fundamental_hz=5.0)
        frequency = np.where(np.arange(8000) < 4000, 5.0, 5.5) + 0.01 * np.sin(
            np.arange(8000) / 300.0)
    else:
        ctrl = design_controller(kind, secondary, frequencies_hz=[5.0, 10.0],
                                 aux_noise_error_rms=0.05)
        frequency = np.full(8000, np.nan)
    path = tmp_path / "C.json"
    from design.export import write_controller

    write_controller(path, ctrl)
    e, recorded = _recorded_run(Runtime.load(path), s_taps, frequency)
    replay = Runtime.load(path).run(e, None, frequency)
    np.testing.assert_array_equal(replay, recorded)
    assert np.all(np.isfinite(e))
    assert _tone_amplitude(e[-2000:], frequency[-1] if kind == "fxlms" else 5.0) < 0.05
    e[3000] = np.nan  # a sensor drop-out: the watchdog path must agree too
    python = Runtime.load(path)
    py_commands = python.run(e, None, frequency)
    c_commands, c_events = c_replay(python.controller, e, frequencies_hz=frequency)
    scale = float(np.max(np.abs(py_commands)))
    assert scale > 0.1
    np.testing.assert_allclose(c_commands, py_commands, rtol=1e-9, atol=1e-9 * scale)
    assert c_events == python.watchdog_events == 1
    worst = np.max(np.abs(c_commands - py_commands)) / scale
    print(f"{kind}: max |C - Python| / max|u| = {worst:.2e}")
    assert worst <= 1e-12


@pytest.mark.parametrize("kind", ["lqg", "ffpi"])
def test_c_runtime_equals_python_for_lqg_and_ffpi(c_replay, kind):
    # the one C source runs every kind: the feedback LQG and the reference-driven FF+PI
    s_taps = _s_taps()
    secondary = PathModel("fir", FS, "u", "e", s_taps)
    primary = PathModel("fir", FS, "x", "e", 0.5 * s_taps)
    ctrl = design_controller(kind, secondary, primary,
                             frequencies_hz=[5.0, 10.0] if kind == "lqg" else [5.0])
    n = 8000
    t = np.arange(n) / FS
    x = np.sin(2 * math.pi * 5.0 * t) + 0.3 * np.sin(2 * math.pi * 10.0 * t + 0.2)
    d = np.convolve(x, 0.5 * s_taps)[:n]
    rt = Runtime(ctrl)
    u = np.zeros(n + s_taps.size)
    e = np.zeros(n)
    size = s_taps.size
    for k in range(n):
        e[k] = d[k] + float(np.dot(s_taps[1:], u[k + 1 : size + k][::-1]))
        u[size + k] = rt.step(e[k], x[k])
    assert np.std(e[-2000:]) < 0.5 * np.std(d[-2000:])
    e[3000] = np.nan  # a sensor drop-out: the watchdog path must agree too
    python = Runtime(ctrl)
    python.reset()
    py_commands = python.run(e, x)
    c_commands, c_events = c_replay(python.controller, e, x)
    scale = float(np.max(np.abs(py_commands)))
    assert scale > 0.1
    worst = np.max(np.abs(c_commands - py_commands)) / scale
    print(f"{kind}: max |C - Python| / max|u| = {worst:.2e}")
    assert worst <= 1e-12
    assert c_events == python.watchdog_events >= 1
