"""Road input in heave and pitch: the half-car of design.road, the rig-road-bounce-pitch
scenario on rig-twin-pitch, and what the multichannel and the ganged designs do on it."""

import dataclasses

import numpy as np
import pytest
import scipy.signal

from design import road
from design.benchmark import controllers_for, design_for, simulate_run
from design.benchmark.harness import scenario_plant
from design.plants.plant_dispatch import open_loop_multichannel
from design.plants.shaker_table import actual_base_multichannel
from design.scenarios import base_signal, base_signal_multichannel, get_scenario, parse_scenario
from seatbase.errors import InputError


def test_half_car_on_equal_inputs_is_the_quarter_car():
    """Both wheels on the same input: the centre of gravity heaves as the quarter-car's sprung
    mass and the (symmetric) body does not pitch; the modes sit where the docstring says."""
    at_cg = dataclasses.replace(road.HEAVY_TRUCK_HALF, seat_x_m=0.0)
    f = np.array([0.5, 1.6, 2.0, 4.0, 11.5, 30.0])
    response = at_cg.floor_response(f)
    quarter = road.HEAVY_TRUCK.floor_response(f)
    np.testing.assert_allclose(response[:, 0, 0] + response[:, 0, 1], quarter, rtol=1e-6)
    assert np.all(np.abs(response[:, 1, 0] + response[:, 1, 1]) < 1e-6 * np.abs(quarter))
    poles_hz = np.abs(np.linalg.eigvals(at_cg.state_space().A).imag) / (2 * np.pi)
    assert np.any((poles_hz > 1.8) & (poles_hz < 2.3))    # body pitch near 2 Hz


def test_floor_motion_equals_a_time_simulation_with_the_rear_delayed():
    """floor_motion against scipy.signal.lsim of the state space, driven by the profile under
    the front tyre and the same profile wheelbase / speed (0.4 s, 400 samples) later under the
    rear one; the periodic profile repeated, the last period compared (transient gone)."""
    fs, speed, duration = 1000.0, 10.0, 8.0
    vehicle = road.HEAVY_TRUCK_HALF
    front = road.profile("B", speed, duration, fs, seed=4)
    delay = round(vehicle.wheelbase_m / speed * fs)
    rear = np.roll(front, delay)
    u = np.tile(np.column_stack([front, rear]), (3, 1))
    t = np.arange(u.shape[0]) / fs
    _, y, _ = scipy.signal.lsim(vehicle.state_space(), u, t)
    expected = road.floor_motion("B", speed, duration, fs, seed=4)
    last = y[-front.size:]
    for column in range(2):
        scale = np.std(expected[:, column])
        np.testing.assert_allclose(last[:, column], expected[:, column], atol=0.01 * scale)
    assert 0.5 < np.std(expected[:, 0]) < 0.8 and 0.2 < np.std(expected[:, 1]) < 0.4


def test_the_scenario_gives_the_half_car_floor_and_single_channel_roads_keep_theirs():
    scenario = get_scenario("rig-road-bounce-pitch")
    assert scenario.road == ("B", 10.0) and scenario.road_vehicle == "half-car"
    base = base_signal_multichannel(scenario, 0)
    assert base.shape == (40000, 2)
    np.testing.assert_array_equal(base[:, 0], base_signal(scenario, 0).base_m_s2)
    assert 0.2 < np.std(base[:, 1]) < 0.4
    quarter = get_scenario("rig-road-iso8608")
    assert quarter.road_vehicle == "quarter-car"
    assert base_signal(quarter, 0).base_pitch_rad_s2 is None


def test_unknown_vehicle_is_one_line(tmp_path):
    raw = {"description": "x", "targets_hz": [4.0],
           "road": {"class": "B", "speed_m_s": 10.0, "vehicle": "bicycle"}}
    with pytest.raises(InputError, match=r"road\.vehicle") as info:
        parse_scenario(raw, "x", "x.toml", tmp_path)
    assert "\n" not in str(info.value)


def _end_stop_samples(scenario) -> float:
    plant = scenario_plant(scenario)
    base = actual_base_multichannel(plant, base_signal_multichannel(scenario, 0, plant.fs_hz), 0)
    state = plant.new_state(0)
    open_loop_multichannel(plant, state, base, np.zeros((base.shape[0], 2)))
    return plant.counters(state)["end_stop_samples"]


def test_uncontrolled_pan_stays_off_its_end_stops():
    """The shipped level (class B, 10 m/s) never reaches the +-30 mm end stops uncontrolled on
    the validated twin; class D at 20 m/s does (the counter is live)."""
    scenario = get_scenario("rig-road-bounce-pitch")
    assert _end_stop_samples(scenario) == 0
    rough = dataclasses.replace(scenario, road=("D", 20.0), duration_s=10.0)
    assert _end_stop_samples(rough) > 0


def test_multichannel_designs_reduce_pitch_where_the_ganged_ones_hardly_do():
    """A 20-s variant of rig-road-bounce-pitch (validated twin, seed 0). Measured (dB of
    weighted r.m.s., Wk heave / We pitch; mean electrical power): fxlms-broadband-mc 0.75 /
    1.67 at 11.2 W, ganged fxlms-broadband 0.66 / 0.31 at 11.2 W; lqg-mc (broadband model)
    11.47 / 6.65 at 25.5 W, ganged lqg with the broadband model 11.62 / 1.09 at 22.8 W (the
    benchmark's ganged lqg, tones at the report targets: 4.19 / 2.07)."""
    short = dataclasses.replace(get_scenario("rig-road-bounce-pitch"), name="short",
                                duration_s=20.0, switch_on_s=8.0, evaluate_s=8.0)
    assert controllers_for(short) == ("fxlms-broadband-mc", "lqg-mc", "fxlms-broadband", "lqg")
    records = {name: simulate_run(short, name, seed=0).record for name in controllers_for(short)}
    base_rms = float(np.std(base_signal(short, 0).base_m_s2))
    assert design_for(short, "lqg-mc", 0, base_rms).config["coefficients"][
        "disturbance_model"] == "broadband"
    ganged_lqg = design_for(short, "lqg", 0, base_rms, {"frequencies_hz": None})
    records["lqg broadband"] = simulate_run(short, "lqg", seed=0, controller=ganged_lqg).record
    gains = {name: r["comfort_gain_db"] for name, r in records.items()}
    power = {name: r["electrical_power_mean_w"] for name, r in records.items()}
    for name, record in records.items():
        assert record["comfort_weighting"]["seat_pan_pitch"] == "We"
        assert record["ganged"] == (not name.endswith("-mc")), name
        assert gains[name]["seat_pan_heave"] > 0.3, name
    for multi, ganged in (("fxlms-broadband-mc", "fxlms-broadband"),
                          ("lqg-mc", "lqg broadband")):
        assert gains[multi]["seat_pan_pitch"] > 1.0, multi
        assert gains[multi]["seat_pan_pitch"] > gains[ganged]["seat_pan_pitch"] + 0.5, multi
        assert power[multi] < 1.25 * power[ganged], multi
    assert gains["lqg-mc"]["seat_pan_heave"] > 10.0
    assert gains["lqg-mc"]["seat_pan_pitch"] > gains["lqg broadband"]["seat_pan_pitch"] + 3.0
