"""The drive power model (design/power.py) and its parameters in rig_twin.toml."""

import numpy as np
import pytest

from design.plants.rig_twin_setup import load_rig_parameters
from design.power import DrivePower, drive_power, electrical_power_w, idle_power_w
from seatbase.errors import InputError

PARAMS = DrivePower(force_constant_n_per_a=80.0, winding_resistance_ohm=10.0,
                    drive_quiescent_w=5.0, drive_loss_v=2.0)


def test_rig_twin_power_table_has_the_thesis_force_constant():
    params = drive_power(load_rig_parameters()["power"])
    assert params.force_constant_n_per_a == 78.9        # thesis Table 5.1
    assert params.regeneration is False
    # the assumed resistance makes the continuous stall force cost about 60 W of copper loss
    copper = params.winding_resistance_ohm * (168.2 / params.force_constant_n_per_a) ** 2
    assert 50.0 < copper < 70.0


def test_power_terms_by_hand():
    # 160 N -> 2 A: copper 40 W, drive 5 + 4 W; mechanical 160 N x 0.1 m/s = 16 W
    p = electrical_power_w(np.array([160.0, 0.0, -160.0]), np.array([0.1, 0.3, 0.1]), PARAMS)
    np.testing.assert_allclose(p, [16.0 + 40.0 + 9.0, 5.0, -16.0 + 40.0 + 9.0])
    # the motor returns more than its copper loss: nothing without regeneration
    p = electrical_power_w(np.array([-160.0]), np.array([1.0]), PARAMS)
    np.testing.assert_allclose(p, [9.0])
    regen = DrivePower(80.0, 10.0, 5.0, 2.0, regeneration=True)
    np.testing.assert_allclose(electrical_power_w(np.array([-160.0]), np.array([1.0]), regen),
                               [-160.0 + 40.0 + 9.0])


def test_channels_sum_and_match_single_actuator():
    rng = np.random.default_rng(0)
    force = rng.normal(0.0, 100.0, (50, 2))
    velocity = rng.normal(0.0, 0.05, (50, 2))
    both = electrical_power_w(force, velocity, PARAMS)
    each = sum(electrical_power_w(force[:, k], velocity[:, k], PARAMS) for k in range(2))
    np.testing.assert_allclose(both, each)
    assert both.shape == (50,)
    assert idle_power_w(2, PARAMS) == 10.0


@pytest.mark.parametrize("force, velocity, message", [
    (np.zeros(3), np.zeros(4), "must be equal"),
    (np.array([np.nan]), np.zeros(1), "finite"),
    (np.zeros((2, 2, 2)), np.zeros((2, 2, 2)), "must be equal"),
])
def test_bad_arrays_are_refused(force, velocity, message):
    with pytest.raises(InputError, match=message):
        electrical_power_w(force, velocity, PARAMS)


@pytest.mark.parametrize("table, message", [
    ({"force_constant_n_per_a": 78.9}, "missing"),
    ({"force_constant_n_per_a": 0.0, "winding_resistance_ohm": 1.0, "drive_quiescent_w": 0.0,
      "drive_loss_v": 0.0, "regeneration": False}, "force_constant_n_per_a must be > 0"),
    ({"force_constant_n_per_a": 1.0, "winding_resistance_ohm": -1.0, "drive_quiescent_w": 0.0,
      "drive_loss_v": 0.0, "regeneration": False}, "winding_resistance_ohm"),
    ({"force_constant_n_per_a": 1.0, "winding_resistance_ohm": 1.0, "drive_quiescent_w": 0.0,
      "drive_loss_v": 0.0, "regeneration": "no"}, "regeneration"),
])
def test_bad_tables_are_refused(table, message):
    with pytest.raises(InputError, match=message):
        drive_power(table)


def _short(name, **changes):
    import dataclasses

    from design.benchmark import with_realism
    from design.scenarios import get_scenario

    return dataclasses.replace(with_realism(get_scenario(name), "ideal"), **changes)


def test_probed_loop_is_the_loop_and_probes_force_and_stroke_velocity():
    import scipy.signal

    from design import benchmark
    from design.closed_loop import run_closed_loop, run_closed_loop_probed
    from design.plants.rig_twin import rig_twin

    sc = _short("rig-single-6hz-sp1", duration_s=4.0, switch_on_s=0.5, evaluate_s=1.0)
    plant = rig_twin(realism="ideal")
    ctrl = benchmark.design_for(sc, "fxlms", 0, 1.0)
    n = 4000
    t = np.arange(n) / plant.fs_hz
    base = np.sin(2 * np.pi * 6.0 * t)
    args = (base, np.full(n, np.nan), base, plant.sensor_index("seat_pan"), 500)
    ctrl.reset()
    on, cmd, _ = run_closed_loop(ctrl, plant, plant.new_state(0), *args)
    ctrl.reset()
    force_i, vel_i, _ = plant.actuator_states[0]
    on2, cmd2, _, probed = run_closed_loop_probed(ctrl, plant, plant.new_state(0), *args,
                                                  [force_i, vel_i, 0])
    np.testing.assert_array_equal(on, on2)
    np.testing.assert_array_equal(cmd, cmd2)
    # the velocity integrates to the pan's stroke (trapezoid: states are sampled at k)
    stroke = np.concatenate([[0.0], np.cumsum(0.5 * (probed[1:, 1] + probed[:-1, 1]))]) / 1e3
    assert np.max(np.abs(stroke - probed[:, 2])) < 1e-3 * np.max(np.abs(probed[:, 2]))
    # the force is the demand through the converter delay and the 150 Hz current-loop lag
    pole = np.exp(-2 * np.pi * 150.0 / plant.fs_hz)
    lagged = scipy.signal.lfilter([0.0, 0.0, 1.0 - pole], [1.0, -pole], cmd)
    assert np.max(np.abs(lagged - probed[:, 0])) < 0.02 * np.max(np.abs(cmd))
    assert [s for _, _, s in plant.actuator_states] == [0.5, 0.5]


def test_records_carry_power_or_say_there_is_no_model():
    from design import benchmark
    from design.benchmark.record import NO_POWER_MODEL

    rig = benchmark.run(_short("rig-single-6hz-sp1", duration_s=6.0, switch_on_s=1.0,
                               evaluate_s=2.0), "fxlms", 0)
    assert rig["electrical_power_idle_w"] == 10.0
    assert rig["electrical_power_mean_w"] > rig["electrical_power_idle_w"]
    assert rig["electrical_power_peak_w"] > rig["electrical_power_mean_w"]
    assert 0.5 * rig["electrical_power_idle_w"] * 5.0 < rig["electrical_energy_j"]
    sim = benchmark.run("sim-single-6hz", "fxlms", 0)
    assert sim["power_model"] == NO_POWER_MODEL
    assert sim["electrical_power_mean_w"] is None and sim["electrical_energy_j"] is None
