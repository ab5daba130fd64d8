"""Multichannel LQG (``lqg-mc``) on the linear 2x2 FIR seat (front/rear actuators and sensors,
base heave and pitch): both errors cancelled at each tone where the ganged single-channel LQG
leaves the pitch combination; the effort weight's predicted residual; the broadband model; the
MIMO ERA realisation; the one-line refusals at design and at load."""

from __future__ import annotations

import json

import numpy as np
import pytest
from mimo_fir_plant import (
    FS,
    TONES,
    random_base,
    refused_file,
    run_on_base,
    seat_case,
    tone_amplitude,
)

from design.closed_loop import ganged_secondary, run_closed_loop
from design.controllers import design_controller, lqg_mc_model, mimo_rules
from design.export import load_controller
from design.plants.simulation import simulate
from seatbase.errors import InputError
from sysid.mimo import MimoPath
from sysid.paths import PathModel

N = 4000
TAIL = slice(N - 1000, N)


@pytest.fixture(scope="module")
def seat():
    return seat_case("lqg-mc", N)


def _db(before, after, f):
    return 20 * np.log10(tone_amplitude(before[TAIL], f) / tone_amplitude(after[TAIL], f))


def test_lqg_mc_cancels_both_errors_where_the_ganged_lqg_leaves_pitch(seat):
    s, _, plant, base, uncontrolled = seat
    controller = design_controller("lqg-mc", s, frequencies_hz=TONES)
    assert controller.config["channels"] == {"errors": ["front", "rear"],
                                             "commands": ["actuator_front", "actuator_rear"]}
    controlled, commands = run_on_base(controller, plant, base)
    assert np.ptp(commands[TAIL, 0] - commands[TAIL, 1]) > 0.1  # the actuators differ
    ganged = design_controller("lqg", PathModel("fir", FS, "u", "e", ganged_secondary(s.taps)),
                               frequencies_hz=TONES)
    alike, alike_commands = run_on_base(ganged, plant, base)
    np.testing.assert_array_equal(alike_commands[:, 0], alike_commands[:, 1])
    pitch, heave = (lambda y: y[:, 0] - y[:, 1]), (lambda y: y[:, 0] + y[:, 1])
    for f in TONES:
        mc = [_db(uncontrolled[:, i], controlled[:, i], f) for i in range(2)]
        single = [_db(uncontrolled[:, i], alike[:, i], f) for i in range(2)]
        pitch_db = _db(pitch(uncontrolled), pitch(alike), f)
        heave_db = _db(heave(uncontrolled), heave(alike), f)
        print(f"{f:g} Hz: lqg-mc front/rear {mc[0]:.1f}/{mc[1]:.1f} dB; ganged lqg front/rear "
              f"{single[0]:.1f}/{single[1]:.1f} dB, heave {heave_db:.1f} dB, pitch "
              f"{pitch_db:.1f} dB")
        assert min(mc) >= 40.0, f
        assert abs(pitch_db) < 3.0, f
        assert heave_db >= 20.0, f
        assert max(single) < 20.0, f  # the pitch part of each error is left


def _phasors(y, f):
    """Complex amplitudes (per column) of the component at f over the tail (e^{j w t})."""
    t = np.arange(N)[TAIL] / FS
    basis = np.column_stack([np.cos(2 * np.pi * f * t), -np.sin(2 * np.pi * f * t)])
    coef, *_ = np.linalg.lstsq(basis, y[TAIL], rcond=None)
    return coef[0] + 1j * coef[1]


@pytest.mark.parametrize("rho", [0.3, 3.0])
def test_the_effort_weight_leaves_the_predicted_residual(seat, rho):
    """R = r I, r = rho sigma_min^2: the steady state of the cost e^2 + r u^2 at each tone is
    e = (I - S (S^H S + r I)^-1 S^H) d, i.e. rho / (1 + rho) of the weakest mode."""
    s, _, plant, base, uncontrolled = seat
    controller = design_controller("lqg-mc", s, frequencies_hz=TONES, effort_weight=rho)
    controlled, _ = run_on_base(controller, plant, base)
    r = controller.config["coefficients"]["weights"]["lqr_r"]
    sigma = [np.linalg.svd(m, compute_uv=False)
             for m in mimo_rules.response_matrix(s.taps, FS, TONES)]
    assert r == pytest.approx(rho * min(x[-1] for x in sigma) ** 2)
    for f, s_f in zip(TONES, mimo_rules.response_matrix(s.taps, FS, TONES), strict=True):
        d = _phasors(uncontrolled, f)
        predicted = d - s_f @ np.linalg.solve(s_f.conj().T @ s_f + r * np.eye(2),
                                              s_f.conj().T @ d)
        measured = _phasors(controlled, f)
        print(f"rho {rho:g}, {f:g} Hz: |e| {np.abs(measured)} predicted {np.abs(predicted)}")
        np.testing.assert_allclose(np.abs(measured), np.abs(predicted), rtol=0.05)


def test_broadband_lqg_mc_reduces_random_heave_and_pitch(seat):
    s, p, plant, _, _ = seat
    n = 8000
    base = random_base(n)
    controller = design_controller("lqg-mc", s, p, reference_rms=1.0)
    assert controller.config["coefficients"]["disturbance_model"] == "broadband"
    tail = slice(n - 2000, n)
    uncontrolled = run_on_base(controller, plant, base, on=n + 1)[0][tail]
    controlled = run_on_base(controller, plant, base)[0][tail]
    reduction_db = 20 * np.log10(uncontrolled.std(axis=0) / controlled.std(axis=0))
    pitch_db = 20 * np.log10(np.std(uncontrolled[:, 0] - uncontrolled[:, 1])
                             / np.std(controlled[:, 0] - controlled[:, 1]))
    print(f"broadband lqg-mc: front/rear {reduction_db[0]:.1f}/{reduction_db[1]:.1f} dB r.m.s., "
          f"pitch {pitch_db:.1f} dB")
    assert np.all(reduction_db >= 15.0) and pitch_db >= 15.0


def test_the_mimo_era_realisation_reproduces_s_hat(seat):
    s = seat[0]
    a, b, c = lqg_mc_model.era_mimo(s.taps)
    fit = lqg_mc_model.impulse_of(a, b, c, s.taps.shape[2])
    error = np.linalg.norm(fit - s.taps) / np.linalg.norm(s.taps)
    assert error < 0.02 and a.shape[0] <= 2 * lqg_mc_model.ERA_MAX_ORDER_PER_COMMAND
    model = lqg_mc_model.model_response(a, b, c, FS, TONES)
    fir = mimo_rules.response_matrix(s.taps, FS, TONES)
    assert np.max(np.abs(model - fir) / np.abs(fir)) < 0.05  # 1 to 3 % at the tones
    notes = design_controller("lqg-mc", s, frequencies_hz=TONES).config["design"]
    assert notes["era_relative_error"] == pytest.approx(error)
    assert notes["closed_loop_radius"] < 1.0 and notes["closed_loop_radius_fir"] < 1.0


def test_comfort_weighted_lqg_mc_still_cancels_the_tones(seat):
    s, _, plant, base, uncontrolled = seat
    controller = design_controller("lqg-mc", s, frequencies_hz=TONES, comfort_weighting="Wk")
    assert controller.config["coefficients"]["comfort_weighting"]["name"] == "Wk"
    controlled, _ = run_on_base(controller, plant, base)
    for f in TONES:
        assert min(_db(uncontrolled[:, i], controlled[:, i], f) for i in range(2)) >= 30.0


def test_bad_designs_are_refused_in_one_line(seat):
    s, p = seat[0], seat[1]
    alike = np.stack([s.taps[:, 0], s.taps[:, 0]], axis=1)
    three = MimoPath(FS, p.inputs, ("f", "r", "m"), np.concatenate([p.taps, p.taps[:1]]))
    cases = ((MimoPath(FS, (), (), alike), None, TONES, "S_hat is singular at 6 Hz"),
             (MimoPath(FS, (), (), s.taps[:1]), None, TONES, "1 errors for 2 commands"),
             (s, three, None, "primary: has 3 errors, the secondary path has 2"),
             (s, None, None, "needs the primary path"),
             (PathModel("fir", FS, "u", "e", s.taps[0, 0]), None, TONES,
              r"expected an \(n_err, n_cmd, L\) array"))
    for secondary, primary, tones, match in cases:
        with pytest.raises(InputError, match=match) as caught:
            design_controller("lqg-mc", secondary, primary, frequencies_hz=tones)
        assert "\n" not in str(caught.value)


def test_bad_lqg_mc_files_are_refused_in_one_line(seat, tmp_path):
    good = design_controller("lqg-mc", seat[0], frequencies_hz=TONES).config
    path = tmp_path / "GOOD.json"
    path.write_text(json.dumps(good))
    assert load_controller(path).channel_counts == (2, 2)

    def edited(change):
        document = json.loads(json.dumps(good))
        change(document)
        return document

    coefficients = good["coefficients"]
    b = np.asarray(coefficients["B"])
    cases = (
        (lambda d: d["channels"]["errors"].append("middle"),
         r"channels.errors: names 3 channels, the coefficients have 2"),
        (lambda d: d["coefficients"].update(error_count=3),
         r"C: shape \(2, \d+\) disagrees with error_count, command_count = \(3, 2\)"),
        (lambda d: d["coefficients"].update(K=np.asarray(coefficients["K"])[:1].tolist()),
         r"K: shape \(1, \d+\) disagrees"),
        # the rear actuator a copy of the front one: the model's S_hat is singular
        (lambda d: d["coefficients"].update(B=np.column_stack([b[:, 0], 2 * b[:, 0]]).tolist()),
         r"S_hat is singular at 6 Hz"),
        (lambda d: d["coefficients"].update(K=(-50 * np.asarray(coefficients["K"])).tolist()),
         r"closed loop is unstable"),
        (lambda d: d["coefficients"].update(L=np.asarray(coefficients["M"]).tolist()),
         r"L: is not A M"),
    )
    for change, match in cases:
        print(refused_file(tmp_path, edited(change), match))


def test_lqg_mc_on_the_validated_bounce_pitch_twin():
    """rig-bounce-pitch on the validated rig-twin-pitch (S and P identified at the pan's front
    and rear sensors): lqg-mc reduces heave and pitch at 6 and 12 Hz, the ganged lqg only heave."""
    from design.benchmark import make_case
    from design.benchmark.identification import identify_multichannel_paths
    from design.plants.shaker_table import actual_base_multichannel
    from design.scenarios import base_signal_multichannel, get_scenario

    scenario = get_scenario("rig-bounce-pitch")
    case = make_case(scenario, 0)
    plant = case.plant
    assert plant.description["realism"] == "validated"
    fs = plant.fs_hz
    s_taps, _ = identify_multichannel_paths(case.initial_plant, scenario.error_sensors,
                                            scenario.secondary_taps, 0)
    tones = tuple(scenario.segments[0].frequencies_hz)
    base = actual_base_multichannel(plant, base_signal_multichannel(scenario, 0, fs), 0)
    n = base.shape[0]
    window = slice(n - round(scenario.evaluate_s * fs), n)
    off = simulate(plant, base, np.zeros((n, 2)), seed=0)
    limit = float(plant.command_limit)
    path = MimoPath(fs, plant.command_names, tuple(scenario.error_sensors), s_taps)
    multi = design_controller("lqg-mc", path,
                              frequencies_hz=tones, command_limit=limit)
    ganged = design_controller("lqg", PathModel("fir", fs, "u", "e", ganged_secondary(s_taps)),
                               frequencies_hz=tones, command_limit=limit)
    for controller, errors in ((multi, scenario.error_sensors), (ganged, [scenario.error_sensor])):
        on, _, _ = run_closed_loop(
            controller, plant, plant.new_state(0), base, np.full(n, np.nan), np.zeros((n, 0)),
            [plant.sensor_index(e) for e in errors], round(scenario.switch_on_s * fs))
        assert controller.watchdog_events == 0
        for f in tones:
            heave, pitch = (20 * np.log10(tone_amplitude(off[window, k], f, fs)
                                          / tone_amplitude(on[window, k], f, fs))
                            for k in (plant.sensor_index("seat_pan_heave"),
                                      plant.sensor_index("seat_pan_pitch")))
            print(f"{controller.name} {f:g} Hz: heave {heave:.1f} dB, pitch {pitch:.1f} dB")
            assert heave >= 25.0
            assert pitch >= 25.0 if controller.multichannel else abs(pitch) < 3.0
