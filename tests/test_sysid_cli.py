"""Command line of the sysid area: outputs, and every bad input (exit 2, one line)."""

import json

import numpy as np
import pytest
from cli_checks import expect_bad

from activeseat.cli import main
from sysid.paths import load_path
from sysid.reproduce import thesis_secondary_path
from sysid.timeseries import read_recording, write_recording


def _white_recording(path, n=4000, seed=0):
    from scipy import signal

    b, a = thesis_secondary_path()
    u = np.random.default_rng(seed).normal(size=n)
    write_recording(path, 1000.0, {"u": u, "seat_pan": signal.lfilter(b, a, u)},
                    {"u": "1", "seat_pan": "m/s^2"})
    return path


def _write(path, text):
    path.write_text(text)
    return path


def test_identify_writes_path_json(tmp_path):
    data = _white_recording(tmp_path / "rec.csv", n=20_000)
    out = tmp_path / "S.json"
    argv = ["identify", "--data", str(data), "--input", "u", "--output", "seat_pan",
            "--method", "fblms", "--taps", "256", "--out", str(out)]
    assert main(argv) == 0
    payload = json.loads(out.read_text())
    for key in ("kind", "fs_hz", "input", "output", "taps", "fit_percent", "data"):
        assert key in payload
    assert payload["kind"] == "fir" and len(payload["taps"]) == 256
    model = load_path(out)
    assert model.fit_percent > 90.0 and model.sha256 == payload["data"]["sha256"]


def test_excite_and_spectra(tmp_path):
    rec = tmp_path / "a.csv"
    assert main(["excite", "--type", "B", "--frequencies-hz", "4", "--amplitudes-mm", "1,2",
                 "--duration-s", "3", "--out", str(rec)]) == 0
    r = read_recording(rec)
    assert r.fs_hz == 1000.0 and r.units["base_accel"] == "m/s^2"
    out = tmp_path / "frf.json"
    assert main(["spectra", "--data", str(rec), "--input", "base_accel", "--output",
                 "displacement_m", "--segment-s", "1", "--out", str(out)]) == 0
    frf = json.loads(out.read_text())
    keys = ("frequency_hz", "h1_mag", "h1_phase_deg", "h2_mag", "h2_phase_deg", "coherence",
            "psd_input", "psd_output")
    assert len({len(frf[k]) for k in keys}) == 1
    assert "amplitude_dependence" in frf


def test_excite_over_limit_is_refused(tmp_path, capsys):
    out = tmp_path / "x.csv"
    expect_bad(capsys, ["excite", "--type", "A", "--amplitude-mm", "5.5", "--frequencies-hz",
                         "20", "--max-accel-g", "5", "--out", str(out)], out, "--max-accel-g")


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("t,u,seat_pan\n0,1,2\n0.001,1,2\n0.002,1,3\n", "'time_s' is missing"),
        ("time_s,u,time_s\n0,1,0\n0.001,1,0.001\n0.002,1,0.002\n", "more than once"),
        ("time_s,u,seat_pan\n0,1,2\n0.001,1,2\n0.003,1,3\n0.004,1,2\n", "non-uniform"),
        ("time_s,u,seat_pan\n0,1,2\n0.001,nan,2\n0.002,1,3\n", "NaN"),
    ],
)
def test_bad_recordings(tmp_path, capsys, text, fragment):
    data = _write(tmp_path / "bad.csv", text)
    out = tmp_path / "S.json"
    expect_bad(capsys, ["identify", "--data", str(data), "--input", "u", "--output",
                         "seat_pan", "--method", "fir", "--taps", "1", "--out", str(out)],
                out, fragment)


def test_unknown_channel(tmp_path, capsys):
    data = _white_recording(tmp_path / "rec.csv", n=600)
    out = tmp_path / "S.json"
    expect_bad(capsys, ["identify", "--data", str(data), "--input", "force", "--output",
                         "seat_pan", "--method", "fir", "--out", str(out)], out, "'force'")


def test_fewer_samples_than_taps(tmp_path, capsys):
    data = _white_recording(tmp_path / "rec.csv", n=300)
    out = tmp_path / "S.json"
    expect_bad(capsys, ["identify", "--data", str(data), "--input", "u", "--output",
                         "seat_pan", "--method", "lms", "--taps", "256", "--out", str(out)],
                out, "--taps")


@pytest.mark.parametrize(("method", "step"), [("lms", "5"), ("fblms", "20")])
def test_diverging_step(tmp_path, capsys, method, step):
    data = _white_recording(tmp_path / "rec.csv")
    out = tmp_path / "S.json"
    expect_bad(capsys, ["identify", "--data", str(data), "--input", "u", "--output",
                         "seat_pan", "--method", method, "--taps", "64", "--step", step,
                         "--out", str(out)], out, "diverges")


def test_reproduce_json(capsys):
    assert main(["reproduce", "online-identification", "--json"]) == 0
    records = json.loads(capsys.readouterr().out)
    assert {(r["method"], r["mode"]) for r in records} == {
        (m, mode) for m in ("lms", "fblms") for mode in ("offline", "online")}


def test_path_json_validation(tmp_path):
    from seatbase.errors import InputError
    from sysid.paths import PathModel, save_path

    model = PathModel("modal", 1000.0, "u", "seat_pan", np.r_[0.0, 0.1, 0.05],
                      {"frequency_hz": [25.0], "damping": [0.2], "gain": [1.2]}, 0.001, 97.0)
    save_path(tmp_path / "S.json", model)
    loaded = load_path(tmp_path / "S.json")
    assert loaded.modes["frequency_hz"] == [25.0] and loaded.delay_s == 0.001
    bad = json.loads((tmp_path / "S.json").read_text())
    bad["taps"] = [0.1, None]
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    with pytest.raises(InputError, match=r"bad\.json"):
        load_path(tmp_path / "bad.json")
    with pytest.raises(InputError, match="damping"):
        save_path(tmp_path / "x.json", PathModel("modal", 1000.0, "u", "y", np.ones(3),
                                                 {"frequency_hz": [5.0], "damping": [-0.1],
                                                  "gain": [1.0]}))
    assert not (tmp_path / "x.json").exists()
