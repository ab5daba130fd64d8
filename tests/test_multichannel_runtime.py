"""Multichannel controllers through CONTROLLER.json, Runtime and the C99 runtime: a recorded
closed-loop run of the 2x2 FIR seat replayed by Python and C (equal to 1e-9), and the one-line
refusals of bad files (channel counts that disagree, an S_hat singular at a target)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from mimo_fir_plant import FS, mimo_fir_plant, refused_file, two_by_two

from design.closed_loop import run_closed_loop
from design.controllers import design_controller
from design.export import c_header, load_controller, write_controller
from design.runtime import Runtime
from seatbase.errors import InputError

C_DIR = Path(__file__).resolve().parents[1] / "design" / "c"
N = 3000


def _base_and_frequency(tracking: bool):
    """(base (n, 2), frequency track (n,)): heave and pitch at f and 2 f."""
    k = np.arange(N)
    f = 6.0 + 0.3 * np.sin(k / 400.0) if tracking else np.full(N, 6.0)
    phase = 2 * np.pi * np.cumsum(f) / FS
    heave = np.sin(phase) + 0.5 * np.sin(2 * phase + 0.3)
    pitch = 0.8 * np.sin(phase + 1.0) + 0.4 * np.sin(2 * phase - 0.5)
    return np.column_stack([heave, pitch]), f


def _controller(kind, s):
    if kind == "fxlms-mc":
        return design_controller(kind, s, harmonics=[1, 2], fundamental_hz=6.0)
    if kind == "fxlms-broadband-mc":
        return design_controller(kind, s, reference_count=2, filter_taps=32)
    if kind == "lqg-mc":
        return design_controller(kind, s, frequencies_hz=[6.0, 12.0])
    return design_controller(kind, s, frequencies_hz=[6.0, 12.0], identification_step=0.05)


@pytest.fixture(scope="module")
def seat():
    s, p = two_by_two()
    return s, mimo_fir_plant(s.taps, p.taps, noise_rms=1e-3)


def _recorded_run(path, plant, kind):
    """A closed loop of the loaded controller on the seat: (errors, references, frequency,
    commands); the broadband kind reads the base heave and pitch as its references."""
    tracking = kind == "fxlms-mc"
    base, f = _base_and_frequency(tracking)
    if kind == "fxlms-broadband-mc":
        rng = np.random.default_rng(5)
        base = base + 0.5 * rng.standard_normal(base.shape)
    controller = load_controller(path)
    track = f if tracking else np.full(N, np.nan)
    reference = base if controller.reference_count else np.zeros((N, 0))
    outputs, commands, _ = run_closed_loop(controller, plant, plant.new_state(0), base, track,
                                           reference, [0, 1], 0)
    return outputs, reference, track, commands


@pytest.mark.parametrize("kind", ["fxlms-mc", "fxlms-mc-online", "fxlms-broadband-mc",
                                  "lqg-mc"])
def test_runtime_replays_the_closed_loop_and_c_equals_python(seat, tmp_path, kind):
    s, plant = seat
    path = tmp_path / "CONTROLLER.json"
    write_controller(path, _controller(kind, s))
    document = json.loads(path.read_text())
    assert document["channels"]["errors"] == ["front", "rear"]
    coefficients = document["coefficients"]
    if kind == "lqg-mc":  # a state-space model of S_hat: C (n_err x n), B (n x n_cmd)
        assert (len(coefficients["C"]), len(coefficients["B"][0])) == s.taps.shape[:2]
    else:
        assert np.shape(coefficients["secondary_taps"]) == s.taps.shape
    errors, ref, track, recorded = _recorded_run(path, plant, kind)
    reduced = 0.5 if kind == "fxlms-broadband-mc" else 0.1
    assert np.std(errors[-500:]) < reduced * np.std(errors[:500])  # it cancels
    runtime = Runtime.load(path)
    np.testing.assert_array_equal(runtime.run(errors, ref, track), recorded)
    runtime.reset()
    first = [runtime.step_multichannel(e, r, f) for e, r, f in zip(errors[:50], ref[:50],
                                                                   track[:50], strict=True)]
    np.testing.assert_array_equal(first, recorded[:50])
    errors[1500, 1] = np.nan  # a sensor drop-out: the watchdog path must agree too
    python = Runtime.load(path)
    py_commands = python.run(errors, ref, track)
    c_commands, c_events = _c_replay(tmp_path, python.controller, errors, ref, track)
    scale = float(np.max(np.abs(py_commands)))
    assert scale > 0.1
    np.testing.assert_allclose(c_commands, py_commands, rtol=1e-9, atol=1e-9 * scale)
    assert c_events == python.watchdog_events >= 1
    worst = np.max(np.abs(c_commands - py_commands)) / scale
    print(f"{kind}: max |C - Python| / max|u| = {worst:.2e}")
    assert worst <= 1e-12


def _c_replay(folder: Path, controller, errors, reference, track):
    if shutil.which("gcc") is None:
        pytest.skip("gcc is not installed")
    (folder / "controller.h").write_text(c_header(controller))
    exe = folder / "replay_mc"
    subprocess.run(
        ["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", f"-I{C_DIR}", f"-I{folder}",
         str(C_DIR / "replay_mc_main.c"), str(C_DIR / "activeseat_runtime.c"), "-o", str(exe),
         "-lm"],
        check=True, capture_output=True, text=True,
    )
    lines = "".join(" ".join(float(v).hex() for v in (*e, *r, f)) + "\n"
                    for e, r, f in zip(errors, reference, track, strict=True))
    done = subprocess.run([str(exe)], input=lines, check=True, capture_output=True, text=True)
    commands = np.array([[float.fromhex(v) for v in row.split()]
                         for row in done.stdout.splitlines()])
    return commands, int(done.stderr.strip())


def test_bad_multichannel_files_are_refused_in_one_line(seat, tmp_path):
    s, _ = seat
    good = _controller("fxlms-mc", s).config
    extra = json.loads(json.dumps(good))
    extra["channels"]["errors"].append("middle")
    refused_file(tmp_path, extra, r"channels.errors: names 3 channels, the coefficients have 2")
    counts = json.loads(json.dumps(good))
    counts["coefficients"]["error_count"] = 3
    refused_file(tmp_path, counts, r"disagrees with error_count")
    singular = json.loads(json.dumps(good))
    taps = np.asarray(singular["coefficients"]["secondary_taps"])
    taps[:, 1] = 2.0 * taps[:, 0]  # the rear actuator a copy of the front one
    singular["coefficients"]["secondary_taps"] = taps.tolist()
    print(refused_file(tmp_path, singular, r"S_hat is singular at 6 Hz"))
    missing = json.loads(json.dumps(good))
    del missing["channels"]
    refused_file(tmp_path, missing, r"channels")
    with pytest.raises(InputError, match=r"expected an \(n, 2\) array"):
        Runtime(load_controller_from(good, tmp_path)).run(np.zeros(10))


def load_controller_from(document, folder):
    path = folder / "GOOD.json"
    path.write_text(json.dumps(document))
    return load_controller(path)


def test_c_header_and_mat_carry_the_channels(seat, tmp_path):
    import scipy.io

    from design.export import export

    controller = _controller("fxlms-mc-online", seat[0])
    header = c_header(controller)
    assert "#define AS_N_ERR 2" in header and "#define AS_N_CMD 2" in header
    assert "#define AS_N_REF 0" in header
    assert "errors: front, rear; commands: actuator_front, actuator_rear" in header
    export(controller, "mat", tmp_path / "c.mat")
    mat = scipy.io.loadmat(tmp_path / "c.mat")
    np.testing.assert_array_equal(mat["coef_secondary_taps"].ravel(), seat[0].taps.ravel())
    np.testing.assert_array_equal(mat["params"].ravel(), controller.params)
