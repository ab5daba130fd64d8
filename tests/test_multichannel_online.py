"""On-line identification of a 2x2 secondary path (multi-input FBLMS on uncorrelated auxiliary
noises) and the ``fxlms-mc-online`` kind on the linear 2x2 FIR seat."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal
from mimo_fir_plant import (
    FS,
    TONES,
    run_on_base,
    seat_case,
    tone_amplitude,
)

from design.controllers import Controller, design_controller, mimo_rules, online_mc
from design.controllers.mimo_rules import response_matrix
from seatbase.errors import InputError
from sysid import adaptive_multi
from sysid.mimo import MimoPath

N = 6000
TAIL = slice(N - 1000, N)


def _mfblms_run(s, x, d, mu0, c=0.0):
    n_out, n_in, n_taps = s.shape
    params = adaptive_multi.mfblms_new_params(n_taps, n_in, n_out, mu0, 0.9, c)
    state = np.zeros(adaptive_multi.mfblms_state_length(n_taps, n_in, n_out))
    for k in range(x.shape[0]):
        adaptive_multi.mfblms_push_deferred(state, params, x[k], d[k])
    return state[4 : 4 + s.size].reshape(s.shape)


def test_multi_input_fblms_identifies_each_path_from_the_shared_model_error():
    rng = np.random.default_rng(0)
    s = rng.standard_normal((2, 2, 16)) * np.exp(-np.arange(16) / 4.0)
    x = rng.standard_normal((6000, 2))
    d = np.stack([sum(scipy.signal.lfilter(s[i, j], [1.0], x[:, j]) for j in range(2))
                  for i in range(2)], axis=1)
    w = _mfblms_run(s, x, d, mu0=0.1)
    assert np.linalg.norm(w - s) / np.linalg.norm(s) < 1e-4
    # correlated inputs (the same noise on both actuators) cannot separate the paths
    same = np.column_stack([x[:, 0], x[:, 0]])
    d_same = np.stack([sum(scipy.signal.lfilter(s[i, j], [1.0], same[:, j]) for j in range(2))
                       for i in range(2)], axis=1)
    w_same = _mfblms_run(s, same, d_same, mu0=0.1)
    assert np.linalg.norm(w_same - s) / np.linalg.norm(s) > 0.3
    result = adaptive_multi.mfblms_identify(x, d + 0.01 * rng.standard_normal(d.shape), 16)
    assert result.taps.shape == (2, 2, 16)
    assert np.linalg.norm(result.taps - s) / np.linalg.norm(s) < 0.02
    assert 0.005 < np.std(result.error) < 0.02  # the added output noise is what is left
    with pytest.raises(InputError, match="diverges"):
        adaptive_multi.mfblms_identify(x, d, 16, mu0=50.0)
    with pytest.raises(InputError, match="input 1 is all zero"):
        adaptive_multi.mfblms_identify(np.column_stack([x[:, 0], 0 * x[:, 0]]), d, 16)


@pytest.fixture(scope="module")
def seat():
    s, _, plant, base, uncontrolled = seat_case("fxlms-mc", N)
    return s, plant, base, uncontrolled


def test_online_mc_keeps_15_db_from_a_wrong_offline_model_and_improves_it(seat):
    s, plant, base, uncontrolled = seat
    wrong = 0.8 * s.taps * np.array([[1.0, 0.0], [0.0, 1.0]])[:, :, None]  # no cross paths
    controller = design_controller("fxlms-mc-online", MimoPath(FS, s.inputs, s.outputs, wrong),
                                   frequencies_hz=TONES, identification_step=0.05)
    controlled, commands = run_on_base(controller, plant, base)
    assert controller.watchdog_events == 0
    for f in TONES:
        for i in range(2):
            db = 20 * np.log10(tone_amplitude(uncontrolled[TAIL, i], f)
                               / tone_amplitude(controlled[TAIL, i], f))
            assert db >= 15.0, (f, i, db)
            print(f"on-line, {f:g} Hz, error {i}: {db:.1f} dB")
    shat = online_mc.shat_taps(controller)
    before = np.linalg.norm(wrong - s.taps) / np.linalg.norm(s.taps)
    after = np.linalg.norm(shat - s.taps) / np.linalg.norm(s.taps)
    # at the tones the loop's feedback biases the estimate (closed-loop identification)
    at = response_matrix(s.taps, FS, TONES)
    tones_before = np.abs(response_matrix(wrong, FS, TONES) - at).max()
    tones_after = np.abs(response_matrix(shat, FS, TONES) - at).max()
    print(f"on-line S_hat relative tap error {before:.3f} -> {after:.3f}; largest error at the "
          f"tones {tones_before:.3f} -> {tones_after:.3f} (max |S| {np.abs(at).max():.3f})")
    assert after < 0.85 * before
    # the auxiliary noises are in the commands and uncorrelated between the actuators
    noise = np.diff(commands[TAIL], axis=0)
    assert abs(np.corrcoef(noise.T)[0, 1]) < 0.1


def test_a_diverged_identification_falls_back_to_the_offline_model(seat):
    s = seat[0]
    controller = design_controller("fxlms-mc-online", s, frequencies_hz=TONES)
    controller.step_multichannel([0.0, 0.0])
    n_taps = s.taps.shape[2]
    lo = controller.state.size - adaptive_multi.mfblms_state_length(n_taps, 2, 2)
    controller.state[lo + 2] = 1.0  # the FBLMS flags divergence
    controller.step_multichannel([0.0, 0.0])
    assert controller.watchdog_events == 1
    np.testing.assert_array_equal(online_mc.shat_taps(controller), s.taps)


def test_online_block_is_checked(seat):
    s = seat[0]
    document = design_controller("fxlms-mc-online", s, frequencies_hz=TONES).config
    document["coefficients"]["online"]["fblms_block_length"] = 32
    with pytest.raises(InputError, match="fblms_block_length"):
        Controller(document)
    del document["coefficients"]["online"]
    with pytest.raises(InputError, match="online: is missing"):
        Controller(document)


def test_identified_off_line_then_designed_on_the_estimate(seat):
    """Two uncorrelated white command recordings -> S_hat (mfblms_identify) -> fxlms-mc on
    S_hat, checked against the true S (eigenvalues of S_hat^H S) and run on the seat."""
    s, plant, base, uncontrolled = seat
    rng = np.random.default_rng(11)
    commands = rng.standard_normal((4000, 2))
    state, y, errors = plant.new_state(1), np.zeros(2), np.zeros((4000, 2))
    for k in range(4000):
        errors[k] = y
        plant.kernel(state, plant.params, np.zeros(2), commands[k], y)
    shat = adaptive_multi.mfblms_identify(commands, errors, s.taps.shape[2]).taps
    relative = np.linalg.norm(shat - s.taps) / np.linalg.norm(s.taps)
    print(f"identified S_hat: relative tap error {relative:.4f} (4 s, mu0 = 0.1)")
    assert relative < 0.05
    report = mimo_rules.stability_report(shat, s.taps, FS, TONES, np.full(3, 0.008), "newton")
    assert report["stable"]
    controller = design_controller("fxlms-mc", MimoPath(FS, s.inputs, s.outputs, shat),
                                   frequencies_hz=TONES)
    controlled, _ = run_on_base(controller, plant, base)
    for f in TONES:
        for i in range(2):
            assert 20 * np.log10(tone_amplitude(uncontrolled[TAIL, i], f)
                                 / tone_amplitude(controlled[TAIL, i], f)) >= 20.0
