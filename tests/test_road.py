"""ISO 8608 road input (design.road) and the road scenario."""

import itertools

import numpy as np
import pytest
import scipy.signal

from design import road
from design.scenarios import base_signal, get_scenario, parse_scenario
from seatbase.errors import InputError


def test_profile_psd_matches_the_class_over_the_band():
    """Welch PSD of a 1.2 km profile (60 s at 20 m/s, sampled at 50 per m) in octave bands of
    0.02-2.5 cycles/m: within 10 % of Gd(n) of the class (measured: within 7 %)."""
    speed, fs = 20.0, 1000.0
    z = road.profile("C", speed, 60.0, fs, seed=3)
    n, psd = scipy.signal.welch(z, fs=fs / speed, nperseg=16384)
    edges = np.geomspace(0.02, 2.5, 8)
    for lo, hi in itertools.pairwise(edges):
        band = (n >= lo) & (n < hi)
        ratio = np.mean(psd[band]) / np.mean(road.displacement_psd("C", n[band]))
        assert ratio == pytest.approx(1.0, abs=0.10), (lo, hi)
    assert road.displacement_psd("C", 0.1) == pytest.approx(256e-6)


def test_classes_scale_by_two_in_amplitude_and_seed_repeats():
    a_b = road.floor_acceleration("B", 20.0, 10.0, 1000.0, seed=1)
    a_c = road.floor_acceleration("C", 20.0, 10.0, 1000.0, seed=1)
    np.testing.assert_allclose(a_c, 2.0 * a_b, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(a_b, road.floor_acceleration("B", 20.0, 10.0, 1000.0, seed=1))
    assert not np.allclose(a_b, road.floor_acceleration("B", 20.0, 10.0, 1000.0, seed=2))


def test_quarter_car_response_equals_its_equations_of_motion():
    """The closed-form a_s / z_r against the state-space form of the two-mass model."""
    v = road.HEAVY_TRUCK
    ms, mu = v.sprung_mass_kg, v.unsprung_mass_kg
    ks, cs, kt = v.suspension_stiffness_n_m, v.suspension_damping_n_s_m, v.tyre_stiffness_n_m
    # states: z_s, z_u, z_s', z_u'; input z_r; output z_s''
    a = np.array([[0, 0, 1, 0], [0, 0, 0, 1],
                  [-ks / ms, ks / ms, -cs / ms, cs / ms],
                  [ks / mu, -(ks + kt) / mu, cs / mu, -cs / mu]])
    b = np.array([[0], [0], [0], [kt / mu]])
    c = a[2:3]
    num, den = scipy.signal.ss2tf(a, b, c, np.zeros((1, 1)))
    f = np.array([0.5, 1.6, 4.0, 11.5, 30.0])
    _, h = scipy.signal.freqs(num[0], den, worN=2 * np.pi * f)
    np.testing.assert_allclose(v.floor_response(f), h, rtol=1e-9)
    grid = np.geomspace(0.5, 5.0, 400)
    transmissibility = np.abs(v.floor_response(grid)) / (2 * np.pi * grid) ** 2
    assert 1.4 < grid[np.argmax(transmissibility)] < 1.8   # body bounce near the stated 1.6 Hz


def test_road_scenario_is_a_random_base_of_the_stated_level():
    scenario = get_scenario("rig-road-iso8608")
    assert scenario.road == ("B", 10.0) and scenario.random_base
    base = base_signal(scenario, 0).base_m_s2
    assert base.size == round(scenario.duration_s * 1000.0)
    assert 0.5 < np.std(base) < 0.8
    assert get_scenario("rig-road").random_base
    assert not get_scenario("rig-single-6hz-sp1").random_base


@pytest.mark.parametrize(("raw", "message"), [
    ({"road": {"class": "Z", "speed_m_s": 20.0}, "targets_hz": [4.0]}, "road.class"),
    ({"road": {"class": "B"}, "targets_hz": [4.0]}, "'speed_m_s' is missing"),
    ({"road": {"class": "B", "speed_m_s": -1.0}, "targets_hz": [4.0]}, "road.speed_m_s"),
    ({"road": {"class": "B", "speed_m_s": 20.0}}, "targets_hz"),
    ({"road": {"class": "B", "speed_m_s": 20.0}, "broadband": {"band_hz": [1, 2],
                                                                "rms_m_s2": 1}}, "exactly one"),
])
def test_bad_road_input_is_one_line(tmp_path, raw, message):
    with pytest.raises(InputError, match=message) as info:
        parse_scenario({"description": "x", **raw}, "x", "x.toml", tmp_path)
    assert "\n" not in str(info.value)
