"""`activeseat record`: plants write rig recordings in the sysid CSV format."""

import numpy as np
import pytest

from activeseat.cli import main
from sysid.identify import identify_path
from sysid.timeseries import read_recording


def test_record_rig_twin_white_command_is_identifiable(tmp_path):
    out = tmp_path / "rig.csv"
    assert main(["record", "--twin", "ideal", "--command-rms", "100", "--duration-s", "4",
                 "--seed", "3", "--out", str(out)]) == 0
    recording = read_recording(out)
    assert recording.fs_hz == 1000.0
    assert set(recording.channels) >= {"base_accel", "command", "seat_pan", "pelvis",
                                       "shoulder", "head"}
    assert recording.units["command"] == "N"
    path = identify_path(recording, "command", "seat_pan", "fir", taps=128)
    assert path.fit_percent > 90.0


def test_record_validated_twin_is_in_volts(tmp_path):
    out = tmp_path / "rig.csv"
    assert main(["record", "--command-rms", "0.63", "--duration-s", "4", "--seed", "3",
                 "--out", str(out)]) == 0
    recording = read_recording(out)
    assert recording.units["command"] == "V" and recording.units["seat_pan"] == "m/s^2"
    path = identify_path(recording, "command", "seat_pan", "fir", taps=128)
    assert path.fit_percent > 80.0


def test_record_thesis_sim_from_an_excitation_file(tmp_path):
    base = tmp_path / "base.csv"
    assert main(["excite", "--type", "white", "--duration-s", "1", "--out", str(base)]) == 0
    out = tmp_path / "sim.csv"
    assert main(["record", "--plant", "thesis-sim", "--base", str(base), "--base-channel", "u",
                 "--out", str(out)]) == 0
    assert read_recording(out).channels["error"].size == 1000


@pytest.mark.parametrize("arguments, message", [
    (["--out", "{tmp}/r.txt"], "must be a .csv"),
    (["--command-rms", "-1", "--out", "{tmp}/r.csv"], "--command-rms"),
    (["--plant", "thesis-sim", "--occupant", "dummy", "--out", "{tmp}/r.csv"], "no occupant"),
    (["--plant", "nope", "--out", "{tmp}/r.csv"], "unknown plant"),
    (["--duration-s", "0", "--out", "{tmp}/r.csv"], "--duration-s"),
])
def test_record_bad_input(tmp_path, capsys, arguments, message):
    arguments = [a.format(tmp=tmp_path) for a in arguments]
    assert main(["record", *arguments]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_record_of_a_multichannel_plant_has_every_channel_and_independent_commands(tmp_path):
    out = tmp_path / "pitch.csv"
    assert main(["record", "--plant", "rig-twin-pitch", "--twin", "ideal", "--duration-s", "2",
                 "--command-rms", "1", "--base-rms", "0.1", "--out", str(out)]) == 0
    recording = read_recording(out)
    front, rear = recording.channel("command_front"), recording.channel("command_rear")
    assert abs(np.corrcoef(front, rear)[0, 1]) < 0.1
    assert np.std(recording.channel("base_pitch")) > 0.05
    assert {"seat_pan_heave", "seat_pan_pitch"} <= set(recording.channels)
