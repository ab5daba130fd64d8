"""MIMO FIR identification (sysid.mimo, ``activeseat identify`` with several inputs) and the
multichannel path identification of the benchmark."""

from __future__ import annotations

import numpy as np
import pytest
from cli_checks import expect_bad

from activeseat.cli import main
from design.plants.simulation import simulate, write_simulated_recording
from seatbase.errors import InputError
from sysid.mimo import identify_mimo_fir, load_mimo_path, mimo_filter
from sysid.paths import load_path
from sysid.timeseries import write_recording

FS = 1000.0
L = 32
NOISE = 0.01   # output noise r.m.s. (inputs: unit white)
# LS tap error: std ~ NOISE / sqrt(n) = 1.1e-4 at 8000 samples; 1e-3 is ~9 standard deviations
TOLERANCE = 1e-3


def _true_taps(rng) -> np.ndarray:
    """A known 2x2 FIR: decaying resonant impulse responses with a one-sample delay."""
    k = np.arange(L)
    taps = np.zeros((2, 2, L))
    for i in range(2):
        for j in range(2):
            f = 40.0 + 30 * i + 15 * j
            taps[i, j, 1:] = (rng.uniform(0.5, 1.5) * np.exp(-k[1:] / 6.0)
                              * np.sin(2 * np.pi * f / FS * k[1:] + rng.uniform(0, np.pi)))
    return taps


def _record(rng, taps, u, noise=NOISE):
    return mimo_filter(taps, u) + noise * rng.standard_normal((u.shape[0], taps.shape[0]))


def test_two_uncorrelated_inputs_at_once_recover_the_taps():
    rng = np.random.default_rng(0)
    taps = _true_taps(rng)
    u = rng.standard_normal((8000, 2))
    w, cond = identify_mimo_fir([(u, _record(rng, taps, u))], L)
    assert w.shape == (2, 2, L)
    assert cond < 2.0   # ((1 + r) / (1 - r))^2 = 1.43 for r = sqrt(64 / 8000)
    assert np.max(np.abs(w - taps)) < TOLERANCE
    exact, _ = identify_mimo_fir([(u, mimo_filter(taps, u))], L)
    np.testing.assert_allclose(exact, taps, atol=1e-10)


def test_two_recordings_one_input_each_recover_the_same_taps():
    rng = np.random.default_rng(1)
    taps = _true_taps(rng)
    records = []
    for j in range(2):
        u = np.zeros((8000, 2))
        u[:, j] = rng.standard_normal(8000)
        records.append((u, _record(rng, taps, u)))
    w, _ = identify_mimo_fir(records, L)
    assert np.max(np.abs(w - taps)) < TOLERANCE


@pytest.mark.parametrize(("second", "message"), [
    (lambda u: u[:, 0], "ill-conditioned"),                 # the same noise to both
    (lambda u: 0.5 * u[:, 0] + 1e-6 * u[:, 1], "ill-conditioned"),
    (lambda u: np.zeros(u.shape[0]), "ill-conditioned"),     # never excited
])
def test_correlated_or_silent_inputs_are_refused(second, message):
    rng = np.random.default_rng(2)
    u = rng.standard_normal((4000, 2))
    u[:, 1] = second(u)
    with pytest.raises(InputError, match=message):
        identify_mimo_fir([(u, rng.standard_normal((4000, 2)))], L)


def test_nan_short_and_disagreeing_records_are_refused():
    rng = np.random.default_rng(3)
    u, y = rng.standard_normal((4000, 2)), rng.standard_normal((4000, 2))
    bad = u.copy()
    bad[10, 1] = np.nan
    with pytest.raises(InputError, match="NaN"):
        identify_mimo_fir([(bad, y)], L)
    with pytest.raises(InputError, match="channel counts disagree"):
        identify_mimo_fir([(u, y), (rng.standard_normal((4000, 3)), y)], L)
    with pytest.raises(InputError, match="fewer than 2 x taps"):
        identify_mimo_fir([(u[:40], y[:40])], L)


def _write(path, u, y, names=("u0", "u1")):
    channels = {name: u[:, j] for j, name in enumerate(names)}
    channels.update({"y0": y[:, 0], "y1": y[:, 1]})
    write_recording(path, FS, channels, {n: "V" for n in names} | {"y0": "m/s^2",
                                                                  "y1": "m/s^2"}, digits=12)


def test_cli_writes_a_mimo_path_from_one_and_from_two_recordings(tmp_path, capsys):
    rng = np.random.default_rng(4)
    taps = _true_taps(rng)
    u = rng.standard_normal((10000, 2))
    _write(tmp_path / "both.csv", u, _record(rng, taps, u))
    out = tmp_path / "S.json"
    assert main(["identify", "--data", str(tmp_path / "both.csv"), "--input", "u0", "--input",
                 "u1", "--output", "y0,y1", "--method", "fir", "--taps", str(L), "--out",
                 str(out)]) == 0
    assert "mimo-fir: 2 x 2 paths" in capsys.readouterr().out
    model = load_mimo_path(out)
    assert model.inputs == ("u0", "u1") and model.outputs == ("y0", "y1")
    assert model.taps.shape == (2, 2, L)
    assert np.max(np.abs(model.taps - taps)) < TOLERANCE
    assert min(model.fit_percent) > 95.0
    with pytest.raises(InputError, match=r"MIMO PATH\.json"):
        load_path(out)
    files = []
    for j in range(2):
        uj = np.zeros((10000, 2))
        uj[:, j] = rng.standard_normal(10000)
        files.append(str(tmp_path / f"drive{j}.csv"))
        _write(files[-1], uj, _record(rng, taps, uj))
    out2 = tmp_path / "S2.json"
    assert main(["identify", "--data", ",".join(files), "--input", "u0,u1", "--output",
                 "y0,y1", "--method", "fir", "--taps", str(L), "--out", str(out2)]) == 0
    assert np.max(np.abs(load_mimo_path(out2).taps - taps)) < TOLERANCE


def test_cli_refuses_correlated_inputs_and_files_that_disagree(tmp_path, capsys):
    rng = np.random.default_rng(5)
    u = rng.standard_normal((4000, 2))
    u[:, 1] = u[:, 0]
    _write(tmp_path / "same.csv", u, rng.standard_normal((4000, 2)))
    out = tmp_path / "S.json"
    argv = ["--input", "u0,u1", "--output", "y0,y1", "--method", "fir", "--taps", str(L),
            "--out", str(out)]
    expect_bad(capsys, ["identify", "--data", str(tmp_path / "same.csv"), *argv], out,
               "ill-conditioned")
    _write(tmp_path / "other.csv", rng.standard_normal((4000, 2)),
           rng.standard_normal((4000, 2)), names=("u0", "u9"))
    expect_bad(capsys, ["identify", "--data", f"{tmp_path / 'same.csv'},{tmp_path / 'other.csv'}",
                        *argv], out, "has no channel 'u1'")
    expect_bad(capsys, ["identify", "--data", str(tmp_path / "same.csv"), *argv[:-4],
                        "--method", "lms", "--out", str(out)], out, "need --method fir")


def test_multichannel_paths_of_the_pitch_plant_predict_a_fresh_record():
    from design.benchmark.identification import identify_multichannel_paths
    from design.plants import build_plant
    from sysid.fir import fit_percent

    plant = build_plant("rig-twin-pitch", realism="ideal")
    errors = ("seat_pan_front", "seat_pan_rear")
    s_taps, p_taps = identify_multichannel_paths(plant, errors, 128, seed=0)
    assert s_taps.shape == (2, 2, 128) and p_taps.shape == (2, 2, 128)
    rng = np.random.default_rng(99)
    idx = [plant.sensor_index(e) for e in errors]
    u = plant.identification_command_rms * rng.standard_normal((5000, 2))
    y = simulate(plant, np.zeros((5000, 2)), u, seed=9)[:, idx]
    b = np.array([1.0, 1.0]) * rng.standard_normal((5000, 2))
    yp = simulate(plant, b, np.zeros((5000, 2)), seed=9)[:, idx]
    for i in range(2):
        assert fit_percent(y[:, i], mimo_filter(s_taps, u)[:, i]) > 95.0     # measured 99.4
        assert fit_percent(yp[:, i], mimo_filter(p_taps, b)[:, i]) > 75.0   # measured 82


def test_cli_identifies_the_pitch_plant_from_its_own_recording(tmp_path, capsys):
    from design.plants import build_plant

    plant = build_plant("rig-twin-pitch", realism="ideal")
    rng = np.random.default_rng(6)
    u = plant.identification_command_rms * rng.standard_normal((8000, 2))
    path = write_simulated_recording(plant, tmp_path / "rec.csv", np.zeros((8000, 2)), u, seed=1)
    out = tmp_path / "S.json"
    assert main(["identify", "--data", str(path), "--input", "command_front,command_rear",
                 "--output", "seat_pan_front,seat_pan_rear", "--method", "fir", "--taps",
                 "128", "--out", str(out)]) == 0
    model = load_mimo_path(out)
    assert model.units["inputs"] == {"command_front": "N", "command_rear": "N"}
    assert min(model.fit_percent) > 95.0
