"""Multichannel narrow-band FXLMS on a linear 2x2 FIR seat (front/rear actuators and sensors,
base heave and pitch): both errors cancelled at each tone, where the ganged single-channel
FXLMS leaves the pitch combination; the step rule, the stability check, the least-squares
optimum and the one-line refusals."""

from __future__ import annotations

import numpy as np
import pytest
from mimo_fir_plant import (
    FS,
    TONES,
    mimo_fir_plant,
    random_base,
    run_on_base,
    seat_case,
    tone_amplitude,
)

from design.closed_loop import ganged_secondary, run_closed_loop
from design.controllers import design_controller, mimo_rules
from seatbase.errors import InputError
from sysid.mimo import MimoPath
from sysid.paths import PathModel

N = 4000
TAIL = slice(N - 1000, N)


@pytest.fixture(scope="module")
def seat():
    return seat_case("fxlms-mc", N)


def _reduction_db(uncontrolled, controlled, f, combine=None):
    pick = combine or (lambda y: y)
    return 20 * np.log10(tone_amplitude(pick(uncontrolled[TAIL]), f)
                         / tone_amplitude(pick(controlled[TAIL]), f))


def test_mc_fxlms_cancels_both_errors_where_the_ganged_fxlms_leaves_pitch(seat):
    s, _, plant, base, uncontrolled = seat
    controller = design_controller("fxlms-mc", s, frequencies_hz=TONES)
    controlled, commands = run_on_base(controller, plant, base)
    assert controller.config["channels"] == {"errors": ["front", "rear"],
                                             "commands": ["actuator_front", "actuator_rear"]}
    for f in TONES:
        for i in range(2):
            assert _reduction_db(uncontrolled[:, i], controlled[:, i], f) >= 20.0, (f, i)
    assert np.ptp(commands[TAIL, 0] - commands[TAIL, 1]) > 0.1  # the actuators differ
    ganged = design_controller("fxlms", PathModel("fir", FS, "u", "e", ganged_secondary(s.taps)),
                               frequencies_hz=TONES)
    alike, alike_commands = run_on_base(ganged, plant, base)
    np.testing.assert_array_equal(alike_commands[:, 0], alike_commands[:, 1])
    for f in TONES:
        pitch = _reduction_db(uncontrolled, alike, f, lambda y: y[:, 0] - y[:, 1])
        heave = _reduction_db(uncontrolled, alike, f, lambda y: y[:, 0] + y[:, 1])
        assert abs(pitch) < 3.0, f
        assert heave >= 20.0, f
        print(f"{f:g} Hz: MC front/rear "
              f"{_reduction_db(uncontrolled[:, 0], controlled[:, 0], f):.1f}/"
              f"{_reduction_db(uncontrolled[:, 1], controlled[:, 1], f):.1f} dB; ganged heave "
              f"{heave:.1f} dB, pitch {pitch:.1f} dB")


def test_the_least_squares_optimum_predicts_an_overdetermined_loop(seat):
    s, p, _, base, _ = seat
    # a third error sensor (the pan's middle) that the two actuators cannot also zero
    s3 = np.concatenate([s.taps, 0.5 * (s.taps[:1] + s.taps[1:]) * 1.3], axis=0)
    p3 = np.concatenate([p.taps, np.array([[p.taps[0, 0], 0.0 * p.taps[0, 1]]])], axis=0)
    plant = mimo_fir_plant(s3, p3)
    controller = design_controller("fxlms-mc", MimoPath(FS, s.inputs, ("f", "r", "m"), s3),
                                   frequencies_hz=TONES, time_constant_s=0.1)
    controlled, _ = run_on_base(controller, plant, base, errors=(0, 1, 2))
    amplitudes = {6.0: (1.0, 0.8 * np.exp(1j * 1.0)), 12.0: (0.5 * np.exp(0.3j),
                  0.4 * np.exp(-0.5j)), 18.0: (0.3, 0.2 * np.exp(2j))}
    # sin(wt + phi) is the real part of -j e^{j phi} e^{jwt}
    phasors = np.array([[-1j * a for a in amplitudes[f]] for f in TONES])
    predicted = mimo_rules.predicted_residual(s3, p3, FS, TONES, phasors)
    for k, f in enumerate(TONES):
        measured = [tone_amplitude(controlled[TAIL, i], f) for i in range(3)]
        np.testing.assert_allclose(measured, predicted["residual"][k], rtol=0.05)
        assert np.min(predicted["attenuation_db"][k]) < 20.0  # not everything cancels
    square = mimo_rules.predicted_residual(s.taps, p.taps, FS, TONES, phasors)
    assert np.all(square["residual"] < 1e-9 * square["primary"])


def test_step_rules_time_constants_and_stability_check(seat):
    s = seat[0]
    newton = design_controller("fxlms-mc", s, frequencies_hz=TONES, time_constant_s=0.2)
    normalised = design_controller("fxlms-mc", s, frequencies_hz=TONES, time_constant_s=0.2,
                                   step_rule="normalised")
    for tau_newton, tau_norm, cond in zip(newton.config["design"]["mode_time_constants_s"],
                                          normalised.config["design"]["mode_time_constants_s"],
                                          newton.config["design"]["condition_numbers"],
                                          strict=True):
        assert max(tau_newton) < 0.2 * 1.1  # every mode at the time constant (delta = 1 %)
        assert max(tau_norm) > 0.2 * 0.9 * cond**2  # the weak mode: cond^2 times slower
    report = mimo_rules.stability_report(s.taps, -s.taps, FS, TONES, np.full(3, 0.01),
                                           "newton")
    assert not report["stable"]  # an S_hat of the wrong sign: eigenvalues with Re < 0
    with pytest.raises(InputError, match="real part"):
        mimo_rules.check_stability(s.taps, -s.taps, FS, TONES, np.full(3, 0.01), "newton",
                                     0.01, 0.0)
    bound = mimo_rules.stability_report(s.taps, s.taps, FS, TONES, np.ones(3),
                                          "absolute")["step_bound"]
    with pytest.raises(InputError, match="stability bound"):
        design_controller("fxlms-mc", s, frequencies_hz=TONES, step_size=1.5 * max(bound))


def test_singular_or_short_secondary_paths_are_refused_in_one_line(seat):
    s = seat[0]
    alike = np.stack([s.taps[:, 0], s.taps[:, 0]], axis=1)
    for taps, match in ((alike, "singular at 6 Hz"), (s.taps[:1], "1 errors for 2 commands")):
        with pytest.raises(InputError, match=match) as caught:
            design_controller("fxlms-mc", MimoPath(FS, (), (), taps), frequencies_hz=TONES)
        assert "\n" not in str(caught.value)
    with pytest.raises(InputError, match=r"expected an \(n_err, n_cmd, L\) array"):
        design_controller("fxlms-mc", PathModel("fir", FS, "u", "e", s.taps[0, 0]),
                          frequencies_hz=TONES)


def test_watchdog_and_per_channel_limits(seat):
    s, _, plant, base, _ = seat
    controller = design_controller("fxlms-mc", s, frequencies_hz=TONES, command_limit=0.5)
    _, commands = run_on_base(controller, plant, base)
    assert np.max(np.abs(commands)) <= 0.5
    assert np.all(np.isfinite(commands))
    controller.reset()
    out = controller.step_multichannel([0.1, np.nan])
    assert controller.watchdog_events == 1 and np.all(out == 0.0)
    with pytest.raises(InputError, match="2 error channels"):
        controller.step_multichannel([0.1])
    with pytest.raises(InputError, match="step_multichannel"):
        controller.step(0.1)


def test_broadband_mc_cancels_random_heave_and_pitch_where_the_ganged_one_leaves_pitch(seat):
    s, p, plant, _, _ = seat
    n = 8000
    base = random_base(n)
    track, tail = np.full(n, np.nan), slice(n - 2000, n)

    def run(controller, on=0):
        return run_closed_loop(controller, plant, plant.new_state(0), base, track, base,
                               [0, 1], on)[0][tail]

    controller = design_controller("fxlms-broadband-mc", s, p, filter_taps=32)
    assert controller.reference_count == 2
    uncontrolled, controlled = run(controller, on=n + 1), run(controller)
    mc_db = 20 * np.log10(uncontrolled.std(axis=0) / controlled.std(axis=0))
    ganged = design_controller("fxlms-broadband",
                               PathModel("fir", FS, "u", "e", ganged_secondary(s.taps)),
                               filter_taps=32, mu_bar=0.05)
    alike = run(ganged)
    pitch_db = 20 * np.log10(np.std(uncontrolled[:, 0] - uncontrolled[:, 1])
                             / np.std(alike[:, 0] - alike[:, 1]))
    heave_db = 20 * np.log10(np.std(uncontrolled[:, 0] + uncontrolled[:, 1])
                             / np.std(alike[:, 0] + alike[:, 1]))
    print(f"broadband MC: {mc_db[0]:.1f}/{mc_db[1]:.1f} dB r.m.s.; ganged heave {heave_db:.1f} "
          f"dB, pitch {pitch_db:.1f} dB")
    assert np.all(mc_db >= 15.0)
    assert heave_db >= 15.0 and abs(pitch_db) < 3.0
    assert controller.watchdog_events == 0


def test_the_newton_rule_converges_the_pitch_mode_at_the_time_constant(seat):
    """Pitch combination (front - rear) after 1.0-1.5 s: the newton rule at tau, the normalised
    rule at its slow mode's time constant (the design notes' prediction, within 3 dB)."""
    s, _, plant, base, uncontrolled = seat
    window = slice(1000, 1500)
    centre_s = 1.25

    def pitch_db(y, f):
        return 20 * np.log10(tone_amplitude(uncontrolled[window, 0] - uncontrolled[window, 1], f)
                             / tone_amplitude(y[window, 0] - y[window, 1], f))

    for rule in ("newton", "normalised"):
        controller = design_controller("fxlms-mc", s, frequencies_hz=TONES, step_rule=rule)
        controlled, _ = run_on_base(controller, plant, base)
        for f, taus in zip(TONES, controller.config["design"]["mode_time_constants_s"],
                           strict=True):
            predicted = 20 * np.log10(np.e) * centre_s / max(taus)
            measured = pitch_db(controlled, f)
            print(f"{rule} {f:g} Hz: pitch -{measured:.1f} dB at 1.25 s (slow mode tau "
                  f"{max(taus):.2f} s: -{predicted:.1f} dB)")
            assert measured >= predicted - 3.0
            if rule == "newton":
                assert measured >= 30.0
            else:
                assert measured <= predicted + 3.0 and measured < 15.0
