"""The rig-twin-pitch plant: multichannel I/O, rigid-body kinematics, control authority."""

from __future__ import annotations

import numpy as np
import pytest

from design.plants import build_plant
from design.plants.bounce_pitch import heave_pitch
from design.plants.plant_dispatch import open_loop_multichannel
from design.plants.shaker_table import (
    CHANNEL_SEED_STRIDE,
    actual_base,
    actual_base_multichannel,
    table_motion,
)
from design.plants.simulation import simulate
from seatbase.errors import InputError

FS_HZ = 1000.0
N = 6000
STEADY = 2000          # the lock-in skips the first 2 s (transient)
T = np.arange(N) / FS_HZ


def _tone(y: np.ndarray, f_hz: float) -> np.ndarray:
    """Complex amplitude of each column of ``y`` at ``f_hz`` over the steady part (whole
    periods): y = Re(c e^{j w t})."""
    ph = np.exp(-2j * np.pi * f_hz * T[STEADY:])
    return 2.0 * np.mean(y[STEADY:] * ph[:, None], axis=0)


def _cos(c: complex, f_hz: float) -> np.ndarray:
    return np.real(c * np.exp(2j * np.pi * f_hz * T))


@pytest.fixture(scope="module")
def ideal_empty():
    return build_plant("rig-twin-pitch", realism="ideal", occupant=None,
                       measurement_noise=False)


@pytest.fixture(scope="module")
def ideal_model():
    return build_plant("rig-twin-pitch", realism="ideal", measurement_noise=False)


def test_plant_declares_its_channels_and_single_channel_plants_stay_single():
    plant = build_plant("rig-twin-pitch")
    assert plant.multichannel and plant.code == 0
    assert plant.command_names == ("command_front", "command_rear")
    assert plant.base_names == ("base_heave", "base_pitch")
    assert {"seat_pan_front", "seat_pan_rear", "seat_pan_heave", "seat_pan_pitch", "pelvis",
            "shoulder"} <= set(plant.sensor_names)
    assert plant.command_unit == "V" and plant.command_limit == 10.0
    rig = build_plant("rig-twin")
    assert not rig.multichannel
    assert rig.command_names == ("command",) and rig.base_names == ("base_accel",)


def test_compiled_loop_equals_the_kernel_called_sample_by_sample():
    plant = build_plant("rig-twin-pitch")   # validated: drive noise, D/A, friction, table
    rng = np.random.default_rng(4)
    base = rng.standard_normal((300, 2))
    cmd = 0.5 * rng.standard_normal((300, 2))
    compiled = open_loop_multichannel(plant, plant.new_state(3), base, cmd)
    state = plant.new_state(3)
    y = np.zeros(len(plant.sensor_names))
    own = []
    for b, u in zip(base, cmd, strict=True):
        own.append(y.copy())
        plant.kernel(state, plant.params, b, u, y)
    np.testing.assert_array_equal(compiled, np.asarray(own))
    np.testing.assert_array_equal(simulate(plant, base, cmd, seed=3), compiled)


def test_simulate_refuses_wrong_shapes_and_nan(ideal_empty):
    with pytest.raises(InputError, match=r"\(n, 2\)"):
        simulate(ideal_empty, np.zeros(10), np.zeros((10, 2)))
    with pytest.raises(InputError, match="samples"):
        simulate(ideal_empty, np.zeros((10, 2)), np.zeros((9, 2)))
    with pytest.raises(InputError, match="finite"):
        simulate(ideal_empty, np.full((10, 2), np.nan), np.zeros((10, 2)))


def test_heave_pitch_inverts_a_rigid_motion_and_the_derived_sensors_use_it():
    plant = build_plant("rig-twin-pitch")
    geo = plant.description["geometry"]
    from design.plants.bounce_pitch import PanGeometry

    geometry = PanGeometry(**geo)
    heave, pitch = 0.7, -2.3
    front = heave + geometry.sensor_front_x_m * pitch
    rear = heave + geometry.sensor_rear_x_m * pitch
    np.testing.assert_allclose(heave_pitch(front, rear, geometry), (heave, pitch), rtol=1e-12)
    rng = np.random.default_rng(0)
    y = simulate(plant, rng.standard_normal((500, 2)), 0.3 * rng.standard_normal((500, 2)))
    idx = [plant.sensor_index(s) for s in ("seat_pan_front", "seat_pan_rear", "seat_pan_heave",
                                           "seat_pan_pitch")]
    h, p = heave_pitch(y[:, idx[0]], y[:, idx[1]], geometry)
    np.testing.assert_allclose(y[:, idx[2]], h, atol=1e-12)
    np.testing.assert_allclose(y[:, idx[3]], p, atol=1e-12)


def test_equal_commands_heave_opposite_commands_pitch_on_the_symmetric_pan(ideal_empty):
    plant = ideal_empty
    ih, ip = plant.sensor_index("seat_pan_heave"), plant.sensor_index("seat_pan_pitch")
    u = 20.0 * np.sin(2 * np.pi * 6.0 * T)
    equal = _tone(simulate(plant, np.zeros((N, 2)), np.column_stack([u, u])), 6.0)
    opposite = _tone(simulate(plant, np.zeros((N, 2)), np.column_stack([u, -u])), 6.0)
    assert abs(equal[ih]) > 0.3      # m/s^2 for 40 N of total force
    assert abs(equal[ip]) < 1e-9 * abs(equal[ih])
    assert abs(opposite[ip]) > 5.0   # rad/s^2 for 20 N at +-0.15 m
    assert abs(opposite[ih]) < 1e-9 * abs(opposite[ip])


def _paths_at(plant, f_hz: float, base_columns: np.ndarray, level: float):
    """(d, G): the heave/pitch tone of the base motion alone and the 2x2 response per complex
    command amplitude (columns: front, rear), measured at ``level`` N."""
    idx = [plant.sensor_index("seat_pan_heave"), plant.sensor_index("seat_pan_pitch")]
    d = _tone(simulate(plant, base_columns, np.zeros((N, 2))), f_hz)[idx]
    g = np.zeros((2, 2), complex)
    for j in range(2):
        u = np.zeros((N, 2))
        u[:, j] = _cos(level, f_hz)
        g[:, j] = _tone(simulate(plant, np.zeros((N, 2)), u), f_hz)[idx] / level
    return d, g, idx


def test_base_pitch_needs_both_commands_to_be_cancelled(ideal_model):
    """Base heave and pitch at 6 Hz (0.05 m/s^2, 0.05 rad/s^2, where the suspension friction
    sticks and the twin is near linear): the 2x2 solve from the linear responses cancels both;
    the one command sent to both actuators that cancels the heave leaves the pitch."""
    plant = ideal_model
    f = 6.0
    base = np.column_stack([_cos(0.05, f), _cos(0.05j, f)])
    d, g, idx = _paths_at(plant, f, base, 1.0)
    c = np.linalg.solve(g, -d)
    r = _tone(simulate(plant, base, np.column_stack([_cos(c[0], f), _cos(c[1], f)])), f)[idx]
    reduction_db = 20 * np.log10(np.abs(r) / np.abs(d))
    assert np.all(reduction_db < -25.0), reduction_db
    ganged = -d[0] / g[0].sum()
    rg = _tone(simulate(plant, base, np.column_stack([_cos(ganged, f)] * 2)), f)[idx]
    assert abs(rg[0]) < 0.05 * abs(d[0])              # the heave goes
    assert abs(rg[1]) > 0.9 * abs(d[1])               # the pitch stays (within 1 dB)


def test_table_moves_each_base_channel_and_heave_as_the_single_channel_table():
    plant = build_plant("rig-twin-pitch")
    demand = np.column_stack([np.sin(2 * np.pi * 6 * T), 0.5 * np.sin(2 * np.pi * 6 * T)])
    moved = actual_base_multichannel(plant, demand, 5)
    heave_table = plant.table["channels"]["base_heave"]
    np.testing.assert_array_equal(moved[:, 0], table_motion(heave_table, demand[:, 0],
                                                            FS_HZ, 5))
    pitch_table = plant.table["channels"]["base_pitch"]
    np.testing.assert_array_equal(moved[:, 1], table_motion(pitch_table, demand[:, 1], FS_HZ,
                                                            5, 5 + CHANNEL_SEED_STRIDE))
    # common wander: with the floors removed, the two channels' errors are proportional
    no_floor = {k: dict(v, floor_rms_m_s2=0.0) for k, v in plant.table["channels"].items()}
    err = [table_motion(no_floor[k], demand[:, j], FS_HZ, 5) - demand[:, j]
           for j, k in enumerate(plant.base_names)]
    assert np.corrcoef(err[0], err[1])[0, 1] > 0.99
    arm = 0.5   # bounce_pitch.toml [table_pitch]
    assert pitch_table["h2_per_m_s2"] == pytest.approx(heave_table["h2_per_m_s2"] * arm)
    assert pitch_table["floor_rms_m_s2"] == pytest.approx(heave_table["floor_rms_m_s2"] / arm)
    assert pitch_table["delay_wander_rms_s"] == heave_table["delay_wander_rms_s"]
    with pytest.raises(InputError, match="multichannel"):
        actual_base(plant, demand[:, 0], 5)
    ideal = build_plant("rig-twin-pitch", realism="ideal")
    np.testing.assert_array_equal(actual_base_multichannel(ideal, demand, 5), demand)


def test_bad_geometry_is_refused():
    from design.plants.bounce_pitch import load_pitch_parameters

    cfg = load_pitch_parameters()
    cfg["geometry"] = dict(cfg["geometry"], actuator_front_x_m=-0.2)
    with pytest.raises(InputError, match="ahead of"):
        build_plant("rig-twin-pitch", pitch_config=cfg)
    cfg["geometry"] = dict(cfg["geometry"], actuator_front_x_m=0.4)
    with pytest.raises(InputError, match="on the pan"):
        build_plant("rig-twin-pitch", pitch_config=cfg)


def _lockin_iteration(plant, base, freqs, gains, update, iterations):
    """Iterate per-tone complex commands c <- c - update(G, residual) on ``plant`` under
    ``base``; return the [heave, pitch] tones (per frequency) uncontrolled and at the end."""
    idx = [plant.sensor_index("seat_pan_heave"), plant.sensor_index("seat_pan_pitch")]
    n = base.shape[0]

    def run(cs):
        u = np.zeros((n, 2))
        for f, c in zip(freqs, cs, strict=True):
            u += np.column_stack([_cos(c[0], f)[:n], _cos(c[1], f)[:n]])
        y = simulate(plant, base, u)
        return [_tone(y, f)[idx] for f in freqs]

    cs = [np.zeros(2, complex) for _ in freqs]
    d = run(cs)
    for _ in range(iterations):
        r = run(cs)
        cs = [c - update(g, rr) for c, g, rr in zip(cs, gains, r, strict=True)]
    return d, run(cs)


def test_scenario_pitch_stays_with_both_actuators_alike_and_goes_with_two():
    """rig-bounce-pitch on the validated twin (noise off, the table's demand): per tone, one
    command sent to both actuators alike, iterated on the heave, cancels the heave but leaves
    the pitch within 3 dB (the scenario's pitch phase); two commands cancel both."""
    from design.scenarios import base_signal_multichannel, get_scenario

    scenario = get_scenario("rig-bounce-pitch")
    plant = build_plant(scenario.plant, measurement_noise=False)
    base = base_signal_multichannel(scenario, 0, FS_HZ)[:N]
    freqs = scenario.segments[0].frequencies_hz
    idx = [plant.sensor_index("seat_pan_heave"), plant.sensor_index("seat_pan_pitch")]
    gains = []
    for f in freqs:
        g = np.zeros((2, 2), complex)
        for j in range(2):
            u = np.zeros((N, 2))
            u[:, j] = _cos(0.2, f)
            g[:, j] = _tone(simulate(plant, np.zeros((N, 2)), u), f)[idx] / 0.2
        gains.append(g)
    d, alike = _lockin_iteration(plant, base, freqs, gains,
                                 lambda g, r: np.full(2, 0.3 * r[0] / g[0].sum()), 20)
    two = _lockin_iteration(plant, base, freqs, gains,
                            lambda g, r: 0.3 * np.linalg.solve(g, r), 20)[1]
    for k in range(len(freqs)):
        alike_db = 20 * np.log10(np.abs(alike[k]) / np.abs(d[k]))
        two_db = 20 * np.log10(np.abs(two[k]) / np.abs(d[k]))
        assert alike_db[0] < -20.0 and abs(alike_db[1]) < 3.0, (freqs[k], alike_db)
        assert np.all(two_db < -20.0), (freqs[k], two_db)
