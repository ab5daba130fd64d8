"""`activeseat record`: any registered plant writes a rig recording in the sysid CSV format."""

import numpy as np
import pytest
from test_extension import TOY_PLANT

from activeseat.cli import main
from design.plants import PLANT_KINDS, register_plant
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
    (["--plant", "nope", "--out", "{tmp}/r.csv"], "invalid choice: 'nope'"),
    (["--plant", "thesis-sim", "--twin", "ideal", "--out", "{tmp}/r.csv"], "no realism"),
    (["--plant", "identified", "--out", "{tmp}/r.csv"], "needs --plant-option file="),
    (["--plant-option", "wheels=4", "--out", "{tmp}/r.csv"],
     "rig-twin has no option 'wheels' (its options: occupant,"),
    (["--plant-option", "occupant_mass_kg=heavy", "--out", "{tmp}/r.csv"],
     "--plant-option occupant_mass_kg: 'heavy' is not a number or none"),
    (["--plant-option", "occupant=dummy", "--occupant", "empty", "--out", "{tmp}/r.csv"],
     "given twice"),
    (["--plant", "thesis-sim", "--plant-option", "gain=2", "--out", "{tmp}/r.csv"],
     "thesis-sim takes no options"),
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


def test_record_builder_options_reach_the_plant(tmp_path):
    light, heavy = tmp_path / "light.csv", tmp_path / "heavy.csv"
    for out, mass in ((light, "45"), (heavy, "110")):
        assert main(["record", "--twin", "ideal", "--plant-option", f"occupant_mass_kg={mass}",
                     "--plant-option", "measurement_noise=false", "--base-rms", "1",
                     "--duration-s", "2", "--seed", "4", "--out", str(out)]) == 0
    # the same base motion on another occupant mass: the seat responds differently
    a, b = read_recording(light), read_recording(heavy)
    np.testing.assert_array_equal(a.channel("base_accel"), b.channel("base_accel"))
    assert np.max(np.abs(a.channel("seat_pan") - b.channel("seat_pan"))) > 1e-3


def test_record_an_identified_plant_from_its_file(tmp_path):
    from test_registry import _identified_plant_file

    out = tmp_path / "seat.csv"
    plant = _identified_plant_file(tmp_path)
    assert main(["record", "--plant", "identified", "--plant-option", f"file={plant}",
                 "--command-rms", "1", "--duration-s", "1", "--out", str(out)]) == 0
    recording = read_recording(out)
    assert recording.fs_hz == 1000.0 and recording.channel("error").size == 1000
    assert np.std(recording.channel("error")) > 0.1   # S u, not the 0.01 noise alone


def test_record_a_plant_registered_outside_the_package(tmp_path):
    register_plant(TOY_PLANT)
    try:
        out = tmp_path / "toy.csv"
        assert main(["record", "--plant", "toy-plant", "--base-rms", "1", "--duration-s", "1",
                     "--out", str(out)]) == 0
    finally:
        PLANT_KINDS.pop(TOY_PLANT.name)
    recording = read_recording(out)
    base, error = recording.channel("base_accel"), recording.channel("error")
    # the toy plant's y(n+1) = 0.9 y(n) + 0.1 base(n)
    np.testing.assert_allclose(error[1:], 0.9 * error[:-1] + 0.1 * base[:-1],
                               atol=1e-5)   # the CSV holds 7 significant digits
