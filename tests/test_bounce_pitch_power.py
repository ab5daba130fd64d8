"""The drive power model on rig-twin-pitch: each actuator's force and stroke velocity (the pan
relative to the base at that actuator), the probed multichannel loop, and the symmetry of the
power of the front and rear drive on the symmetric (ideal) pan."""

from __future__ import annotations

import numpy as np
import pytest
from mimo_fir_plant import two_by_two

from design.closed_loop import (
    run_closed_loop,
    run_closed_loop_probed,
)
from design.controllers import design_controller
from design.plants import build_plant
from design.plants.bounce_pitch_kernel import XS_TH, XS_VTH, XS_VZ, XS_Z
from design.plants.rig_twin_setup import load_rig_parameters
from design.power import actuator_probe, actuator_signals, drive_power, electrical_power_w
from seatbase.errors import InputError

N = 3000
STEADY = slice(1000, N)       # whole periods of 6 and 12 Hz after the transient


@pytest.fixture(scope="module")
def ideal():
    return build_plant("rig-twin-pitch", realism="ideal", measurement_noise=False)


def _stepped(plant, base, commands):
    """Step the kernel sample by sample; return the state before each sample (n, states)."""
    state = plant.new_state(0)
    y = np.zeros(len(plant.sensor_names))
    states = []
    for b, u in zip(base, commands, strict=True):
        states.append(state.copy())
        plant.kernel(state, plant.params, np.ascontiguousarray(b), np.ascontiguousarray(u), y)
    return np.asarray(states)


def _per_actuator_power(plant, commands):
    """Electrical power (n, 2) of the front and rear drive for ``commands`` on a still base."""
    states = _stepped(plant, np.zeros_like(commands), commands)
    force, velocity = actuator_signals(plant.actuator_states,
                                       states[:, actuator_probe(plant.actuator_states)])
    return np.column_stack([electrical_power_w(force[:, k], velocity[:, k], plant.drive_power)
                            for k in range(2)]), force, velocity


def _tones(amplitude_n):
    t = np.arange(N) / 1000.0
    return amplitude_n * (np.sin(2 * np.pi * 6.0 * t) + 0.5 * np.sin(2 * np.pi * 12.0 * t + 1.0))


def test_drives_are_the_rig_twins_and_each_actuator_its_own_force_and_stroke(ideal):
    assert ideal.drive_power == drive_power(load_rig_parameters()["power"])
    assert [share for _, _, share in ideal.actuator_states] == [1.0, 1.0]
    rng = np.random.default_rng(2)
    commands = 40.0 * rng.standard_normal((N, 2))
    base = np.column_stack([np.sin(2 * np.pi * 6.0 * np.arange(N) / 1e3), np.zeros(N)])
    states = _stepped(ideal, base, commands)
    geometry = ideal.description["geometry"]
    for k, x_key in enumerate(("actuator_front_x_m", "actuator_rear_x_m")):
        force_i, velocity_i, _ = ideal.actuator_states[k]
        x_a = geometry[x_key]
        velocity = states[:, velocity_i]
        np.testing.assert_allclose(velocity, states[:, XS_VZ] + x_a * states[:, XS_VTH],
                                   rtol=0, atol=1e-15)
        # the velocity integrates to the pan's stroke z + x_a theta at that actuator
        stroke = states[:, XS_Z] + x_a * states[:, XS_TH]
        integral = np.concatenate([[0.0], np.cumsum(0.5 * (velocity[1:] + velocity[:-1]))]) / 1e3
        assert np.max(np.abs(integral - stroke)) < 2e-3 * np.max(np.abs(stroke))
        # the force follows this actuator's own command, not the other's
        lagged = np.r_[0.0, 0.0, commands[:-2, k]]
        other = np.r_[0.0, 0.0, commands[:-2, 1 - k]]
        force = states[:, force_i]
        assert np.corrcoef(force, lagged)[0, 1] > 0.8
        assert abs(np.corrcoef(force, other)[0, 1]) < 0.1


def test_equal_commands_cost_each_drive_alike_opposite_ones_too(ideal):
    tones = _tones(60.0)
    heave, f_h, v_h = _per_actuator_power(ideal, np.column_stack([tones, tones]))
    pitch, f_p, v_p = _per_actuator_power(ideal, np.column_stack([tones, -tones]))
    # equal commands: pure heave of the symmetric pan, both drives see the same force and stroke
    np.testing.assert_allclose(f_h[:, 0], f_h[:, 1], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(v_h[:, 0], v_h[:, 1], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(heave[:, 0], heave[:, 1], rtol=1e-9)
    # opposite commands: pure pitch, forces and strokes opposite, the same power in each drive
    np.testing.assert_allclose(f_p[:, 0], -f_p[:, 1], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(v_p[:, 0], -v_p[:, 1], rtol=1e-9, atol=1e-12)
    mean = pitch[STEADY].mean(axis=0)
    assert mean[0] == pytest.approx(mean[1], rel=1e-9)
    # the strokes are real (pitch moves the actuators' ends) and the two modes differ
    assert np.max(np.abs(v_p[STEADY])) > 1e-4 and np.max(np.abs(v_h[STEADY])) > 1e-4
    assert np.max(np.abs(v_p[STEADY, 0] - v_h[STEADY, 0])) > 1e-4
    assert np.all(heave > ideal.drive_power.drive_quiescent_w - 1e-12)


def test_probed_loop_is_the_loop_and_stores_the_state_before_each_sample(ideal):
    s, _ = two_by_two()
    controller = design_controller("fxlms-mc", s, frequencies_hz=(6.0, 12.0))
    t = np.arange(N) / 1000.0
    base = np.column_stack([np.sin(2 * np.pi * 6.0 * t), 0.5 * np.cos(2 * np.pi * 12.0 * t)])
    args = (base, np.full(N, np.nan), np.zeros((N, 0)), [0, 1], 200)
    controller.reset()
    on, commands, _ = run_closed_loop(controller, ideal, ideal.new_state(0), *args)
    controller.reset()
    probe = actuator_probe(ideal.actuator_states)
    on2, commands2, _, probed = run_closed_loop_probed(
        controller, ideal, ideal.new_state(0), *args, probe)
    np.testing.assert_array_equal(on, on2)
    np.testing.assert_array_equal(commands, commands2)
    assert np.max(np.abs(commands[STEADY])) > 1.0
    np.testing.assert_array_equal(probed, _stepped(ideal, base, commands)[:, probe])
    with pytest.raises(InputError, match="probed state indices"):
        run_closed_loop_probed(controller, ideal, ideal.new_state(0), *args,
                               [ideal.initial_state.size])
