"""Scenarios with base pitch (multichannel plants); single-channel scenarios unchanged."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from design.scenarios import (
    base_signal,
    base_signal_multichannel,
    get_scenario,
    parse_scenario,
    shipped_scenarios,
)
from seatbase.errors import InputError
from seatbase.shipped import datasets_dir

PITCH_FILE = datasets_dir() / "scenarios" / "rig-bounce-pitch.toml"


def _raw() -> dict:
    return tomllib.loads(PITCH_FILE.read_text(encoding="utf-8"))


def _parse(raw: dict):
    return parse_scenario(raw, "x", "x.toml", PITCH_FILE.parent)


def test_bounce_pitch_base_has_the_pitch_tones_at_their_phase():
    scenario = get_scenario("rig-bounce-pitch")
    assert scenario.plant == "rig-twin-pitch"
    assert scenario.error_sensors == ("seat_pan_front", "seat_pan_rear")
    fs = 1000.0
    base = base_signal_multichannel(scenario, 3, fs)
    assert base.shape == (round(scenario.duration_s * fs), 2)
    np.testing.assert_array_equal(base[:, 0], base_signal(scenario, 3, fs).base_m_s2)
    t = np.arange(base.shape[0]) / fs
    seg = scenario.segments[0]
    for f, a_h, a_p, lead in zip(seg.frequencies_hz, seg.amplitudes,
                                 seg.pitch_amplitudes_rad_s2, seg.pitch_phase_deg, strict=True):
        c = 2 * np.mean(base * np.exp(-2j * np.pi * f * t)[:, None], axis=0)
        assert abs(c[0]) == pytest.approx(a_h, rel=1e-9)
        assert abs(c[1]) == pytest.approx(a_p, rel=1e-9)
        assert np.degrees(np.angle(c[1] / c[0])) % 360.0 == pytest.approx(lead % 360.0, abs=1e-6)


def test_pitch_draws_nothing_from_the_seed():
    raw = _raw()
    without = dict(raw, segments=[{k: v for k, v in raw["segments"][0].items()
                                   if not k.startswith("pitch")}])
    plain = _parse(without)
    assert base_signal(plain, 7).base_pitch_rad_s2 is None
    np.testing.assert_array_equal(base_signal(plain, 7).base_m_s2,
                                  base_signal(_parse(raw), 7).base_m_s2)
    np.testing.assert_array_equal(base_signal_multichannel(plain, 7)[:, 1], 0.0)


def test_single_channel_scenarios_have_no_pitch():
    for name, scenario in shipped_scenarios().items():
        if scenario.plant == "rig-twin-pitch":   # rig-bounce-pitch, rig-road-bounce-pitch
            continue
        assert scenario.error_sensors == ()
        assert all(not s.pitch_amplitudes_rad_s2 for s in scenario.segments), name
        assert scenario.road_vehicle == "quarter-car", name


@pytest.mark.parametrize(("change", "message"), [
    ({"pitch_amplitudes_rad_s2": [1.0]}, "one value per tone"),
    ({"pitch_phase_deg": [0.0, 1.0, 2.0]}, "one value per tone"),
    ({"pitch_amplitudes_rad_s2": [1.0, -1.0]}, ">= 0"),
])
def test_bad_pitch_tones_are_refused(change, message):
    raw = _raw()
    raw["segments"] = [dict(raw["segments"][0], **change)]
    with pytest.raises(InputError, match=message):
        _parse(raw)


def test_pitch_phase_alone_harmonics_and_bad_error_sensors_are_refused():
    raw = _raw()
    seg = {k: v for k, v in raw["segments"][0].items() if k != "pitch_amplitudes_rad_s2"}
    with pytest.raises(InputError, match="needs pitch_amplitudes_rad_s2"):
        _parse(dict(raw, segments=[seg]))
    with pytest.raises(InputError, match="explicit frequencies_hz"):
        _parse(dict(raw, harmonics=[1.0, 2.0], fundamental_hz=6.0))
    with pytest.raises(InputError, match="error_sensors"):
        _parse(dict(raw, error_sensors="seat_pan_front"))
