"""Comfort-weighted controllers: the weighted broadband FXLMS update, its C runtime, the
weighted LQG and the narrow-band per-tone weights."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import scipy.signal

from design.controllers import design_controller
from design.export import load_controller, write_controller
from design.runtime import Runtime
from seatbase.errors import InputError
from sysid import iso2631
from sysid.paths import PathModel

FS = 1000.0


def _secondary(n: int = 96) -> PathModel:
    b, a, _ = scipy.signal.cont2discrete(([1.2 * 157**2], [1, 2 * 0.2 * 157, 157**2]),
                                         1 / FS, "zoh")
    impulse = np.zeros(n)
    impulse[0] = 1.0
    taps = np.r_[0.0, scipy.signal.lfilter(np.ravel(b), a, impulse)][:n]
    return PathModel("fir", FS, "u", "e", taps)


def _signals(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    sos = scipy.signal.butter(4, [0.5, 25.0], btype="band", fs=FS, output="sos")
    reference = scipy.signal.sosfilt(sos, rng.standard_normal(n))
    error = 0.5 * reference + 0.05 * rng.standard_normal(n)
    return error, reference


def _broadband(weighting, secondary=None):
    return design_controller("fxlms-broadband", secondary or _secondary(), filter_taps=32,
                             reference_rms=0.3, mu_bar=0.05, comfort_weighting=weighting)


def test_weighted_update_is_the_raw_update_on_weighted_signals():
    """The Wk-weighted controller fed (e, x) equals a raw controller whose S_hat is the impulse
    response of W S_hat (exact over the run's length) fed (W e, x): the update descends the
    weighted error."""
    n = 3000
    error, reference = _signals(n)
    weighted = Runtime(_broadband("Wk")).run(error, reference)
    secondary = _secondary()
    impulse = np.zeros(n)
    impulse[: secondary.taps.size] = secondary.taps
    w_taps = iso2631.weight(impulse, FS, "Wk")
    raw = design_controller("fxlms-broadband", PathModel("fir", FS, "u", "e", w_taps),
                            filter_taps=32, reference_rms=0.3, mu_bar=0.05)
    document = json.loads(json.dumps(raw.config, default=_plain))
    document["coefficients"]["normalization_floor"] = _broadband("Wk").config["coefficients"][
        "normalization_floor"]
    raw = load_controller_from(document)
    replay = Runtime(raw).run(iso2631.weight(error, FS, "Wk"), reference)
    scale = float(np.max(np.abs(weighted)))
    assert scale > 1e-3
    np.testing.assert_allclose(weighted, replay, rtol=1e-9, atol=1e-9 * scale)
    plain = Runtime(_broadband(None)).run(error, reference)
    assert np.max(np.abs(plain - weighted)) > 0.05 * scale


def load_controller_from(document: dict):
    from design.export import controller_from_document

    return controller_from_document(json.loads(json.dumps(document, default=_plain)))


def _plain(value):
    return np.asarray(value).tolist()


def test_weighting_is_recorded_and_checked(tmp_path):
    ctrl = _broadband("Wk")
    path = tmp_path / "C.json"
    write_controller(path, ctrl)
    document = json.loads(path.read_text())
    block = document["coefficients"]["comfort_weighting"]
    assert block["name"] == "Wk" and len(block["sos"]) == 4
    assert document["design"]["options"]["comfort_weighting"] == "Wk"
    assert load_controller(path).params.size == ctrl.params.size
    assert _broadband(None).config["coefficients"]["comfort_weighting"] is None
    schema_names = json.loads((Path(__file__).resolve().parents[1] / "design" / "schema"
                               / "controller.schema.json").read_text())["$defs"][
        "comfort_weighting"]["oneOf"][1]["properties"]["name"]["enum"]
    assert schema_names == list(iso2631.WEIGHTINGS)
    unstable = json.loads(path.read_text())
    unstable["coefficients"]["comfort_weighting"]["sos"][0][5] = 1.5
    with pytest.raises(InputError, match=r"comfort_weighting.sos\[0\]: the section is unstable"):
        load_controller_from(unstable)
    with pytest.raises(InputError, match="unknown name 'Wq'"):
        _broadband("Wq")


@pytest.mark.parametrize("weighting", [None, "Wk"])
def test_c_runtime_equals_python_for_the_broadband_fxlms(c_replay, weighting):
    error, reference = _signals(6000, seed=2)
    error[2500] = np.nan        # a sensor drop-out and a reference drop-out: watchdog paths
    reference[4000] = np.inf
    python = Runtime(_broadband(weighting))
    py_commands = python.run(error, reference)
    c_commands, c_events = c_replay(python.controller, error, reference)
    scale = float(np.max(np.abs(py_commands)))
    assert scale > 1e-3
    np.testing.assert_allclose(c_commands, py_commands, rtol=1e-9, atol=1e-9 * scale)
    worst = np.max(np.abs(c_commands - py_commands)) / scale
    print(f"fxlms-broadband ({weighting}): max |C - Python| / max|u| = {worst:.2e}")
    assert worst <= 1e-12
    assert c_events == python.watchdog_events == 2


def test_weighted_lqg_model_carries_the_weighting_of_its_error():
    """The augmented model's cost output h x is the digital Wk of its modelled error C x; the
    filter gain does not correct the weighting's states; the closed loop is stable."""
    secondary = _secondary()
    raw = design_controller("lqg", secondary, frequencies_hz=[2.0, 6.0])
    ctrl = design_controller("lqg", secondary, frequencies_hz=[2.0, 6.0], comfort_weighting="Wk")
    c_raw, c = raw.config["coefficients"], ctrl.config["coefficients"]
    n, n_w = np.asarray(c_raw["A"]).shape[0], 2 * len(c["comfort_weighting"]["sos"])
    a, b, cc, m = (np.asarray(c[k], dtype=float) for k in ("A", "B", "C", "M"))
    assert a.shape == (n + n_w, n + n_w) and np.all(m[n:] == 0) and np.all(cc[n:] == 0)
    np.testing.assert_allclose(a[:n, :n], np.asarray(c_raw["A"]), rtol=0, atol=0)
    from design.controllers.weighting import state_space

    _, _, c_w, d_w = state_space(np.asarray(c["comfort_weighting"]["sos"]))
    h = np.concatenate([d_w * cc[:n], c_w])
    x = np.zeros(n + n_w)
    u = np.random.default_rng(3).standard_normal(2000)
    y, yw = np.zeros(u.size), np.zeros(u.size)
    for k in range(u.size):
        y[k], yw[k] = cc @ x, h @ x
        x = a @ x + b * u[k]
    np.testing.assert_allclose(yw, iso2631.weight(y, FS, "Wk"), rtol=1e-9,
                               atol=1e-9 * np.max(np.abs(yw)))
    assert c["weights"]["lqr_r"] < c_raw["weights"]["lqr_r"]   # r on |W S|^2, W(2 Hz) ~ 0.53


def _tone_amplitude(x, f):
    t = np.arange(x.size) / FS
    basis = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)])
    return float(np.hypot(*np.linalg.lstsq(basis, x, rcond=None)[0]))


def test_narrowband_tone_weights_change_the_rate_not_the_optimum():
    secondary = _secondary()
    n = 15000
    t = np.arange(n) / FS
    d = np.sin(2 * np.pi * 2.0 * t) + np.sin(2 * np.pi * 6.0 * t + 1.0)
    taps = secondary.taps
    result = {}
    for weighting in (None, "Wk"):
        ctrl = design_controller("fxlms", secondary, frequencies_hz=[2.0, 6.0],
                                 comfort_weighting=weighting)
        rt = Runtime(ctrl)
        u = np.zeros(n + taps.size)
        e = np.zeros(n)
        for k in range(n):
            e[k] = d[k] + float(np.dot(taps[1:], u[k + 1 : taps.size + k][::-1]))
            u[taps.size + k] = rt.step(e[k])
        result[weighting] = e
    coefficients = design_controller("fxlms", secondary, frequencies_hz=[2.0, 6.0],
                                     comfort_weighting="Wk").config["coefficients"]
    np.testing.assert_allclose(coefficients["tone_weights"],
                               iso2631.weighting_gain("Wk", [2.0, 6.0]))
    for e in result.values():       # both converge to the full cancellation of each tone
        assert _tone_amplitude(e[-2000:], 2.0) < 1e-3 and _tone_amplitude(e[-2000:], 6.0) < 1e-3
    early = slice(250, 750)          # |Wk(2 Hz)|^2 = 0.28: the 2 Hz tone converges slower
    assert _tone_amplitude(result["Wk"][early], 2.0) > 2 * _tone_amplitude(result[None][early],
                                                                           2.0)
    with pytest.raises(InputError, match="needs the design frequencies"):
        design_controller("fxlms", secondary, harmonics=[1, 2], comfort_weighting="Wk")


def test_design_cli_takes_the_comfort_weighting(tmp_path, capsys):
    from activeseat.cli import main
    from sysid.paths import save_path

    save_path(tmp_path / "S.json", _secondary())
    out = tmp_path / "C.json"
    assert main(["design", "--secondary", str(tmp_path / "S.json"), "--controller",
                 "fxlms-broadband", "--comfort-weighting", "We", "--out", str(out)]) == 0
    assert json.loads(out.read_text())["coefficients"]["comfort_weighting"]["name"] == "We"
    bad = tmp_path / "F.json"
    assert main(["design", "--secondary", str(tmp_path / "S.json"), "--controller", "ffpi",
                 "--frequencies", "6", "--comfort-weighting", "Wk", "--out", str(bad)]) == 2
    assert "no option 'comfort_weighting'" in capsys.readouterr().err and not bad.exists()


def test_comfort_weighted_multichannel_fxlms_on_rig_twin_pitch():
    # the per-tone weights of fxlms, on every error of the 2x2 FXLMS: steps x |Wk(f_k)|^2
    from design import benchmark
    from design.scenarios import base_signal

    scenario = benchmark.resolve_scenario("rig-bounce-pitch")
    fs = benchmark.scenario_plant(scenario).fs_hz
    base_rms = float(np.std(base_signal(scenario, 0, fs).base_m_s2))
    plain = benchmark.design_for(scenario, "fxlms-mc", 0, base_rms)
    weighted = benchmark.design_for(scenario, "fxlms-mc", 0, base_rms,
                                    {"comfort_weighting": "Wk"})
    gains = iso2631.weighting_gain("Wk", [6.0, 12.0])
    np.testing.assert_allclose(weighted.config["coefficients"]["step_sizes"],
                               np.asarray(plain.config["coefficients"]["step_sizes"]) * gains**2,
                               rtol=1e-12)
    np.testing.assert_allclose(weighted.config["design"]["tone_weights"], gains, rtol=1e-12)
    assert weighted.options.comfort_weighting == "Wk"
    record = benchmark.simulate_run(scenario, "fxlms-mc", 0, controller=weighted).record
    for sensor in scenario.error_sensors:
        assert min(record["attenuation_db"][sensor].values()) > 20.0
    assert record["comfort"]["gain_db"] > 10.0
