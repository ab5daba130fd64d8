"""From recordings to a running multichannel controller through the command line: two
uncorrelated command recordings -> ``activeseat identify`` (MIMO FIR) -> ``activeseat design
--controller fxlms-mc`` -> ``Runtime.load`` -> the test seat's closed loop."""

from __future__ import annotations

import numpy as np
from cli_checks import expect_bad
from mimo_fir_plant import FS, mimo_fir_plant, tone_amplitude, two_by_two

from activeseat.cli import main
from design.closed_loop import run_closed_loop
from design.plants.simulation import simulate
from design.runtime import Runtime
from sysid.timeseries import write_recording

TONES = (6.0, 12.0)


def _recording(path, plant, rng, n=8000):
    u = rng.standard_normal((n, 2))
    y = simulate(plant, np.zeros((n, 2)), u, seed=1)
    write_recording(path, FS, {"u_front": u[:, 0], "u_rear": u[:, 1], "front": y[:, 0],
                               "rear": y[:, 1]},
                    {"u_front": "N", "u_rear": "N", "front": "m/s^2", "rear": "m/s^2"},
                    digits=12)


def test_identify_design_run_a_two_by_two_controller_from_files(tmp_path, capsys):
    s, p = two_by_two()
    plant = mimo_fir_plant(s.taps, p.taps, noise_rms=1e-4)
    _recording(tmp_path / "drive.csv", plant, np.random.default_rng(3))
    path = tmp_path / "S.json"
    assert main(["identify", "--data", str(tmp_path / "drive.csv"), "--input", "u_front,u_rear",
                 "--output", "front,rear", "--method", "fir", "--taps", "64",
                 "--out", str(path)]) == 0
    out = tmp_path / "CONTROLLER.json"
    assert main(["design", "--controller", "fxlms-mc", "--secondary", str(path),
                 "--frequencies", "6,12", "--command-limit", "100", "--out", str(out)]) == 0
    assert "fxlms-mc" in capsys.readouterr().out
    runtime = Runtime.load(out)
    t = np.arange(int(4 * FS)) / FS
    base = np.column_stack([sum(np.sin(2 * np.pi * f * t) for f in TONES),
                            sum(0.8 * np.cos(2 * np.pi * f * t) for f in TONES)])
    off = simulate(plant, base, np.zeros((t.size, 2)), seed=2)
    on, _, _ = run_closed_loop(runtime.controller, plant, plant.new_state(2), base,
                               np.full(t.size, np.nan), np.zeros((t.size, 0)), [0, 1], 0)
    last = slice(-1000, None)
    for c in range(2):
        for f in TONES:
            drop = 20 * np.log10(tone_amplitude(off[last, c], f) / tone_amplitude(on[last, c], f))
            assert drop > 20.0, (c, f, drop)
    # a single-channel PATH.json for a multichannel kind, and the reverse: one line, exit 2
    single = tmp_path / "single.json"
    assert main(["identify", "--data", str(tmp_path / "drive.csv"), "--input", "u_front",
                 "--output", "front", "--method", "fir", "--taps", "64",
                 "--out", str(single)]) == 0
    capsys.readouterr()
    bad = tmp_path / "BAD.json"
    expect_bad(capsys, ["design", "--controller", "fxlms-mc", "--secondary", str(single),
                        "--frequencies", "6", "--out", str(bad)], bad, "MIMO PATH.json")
    expect_bad(capsys, ["design", "--controller", "fxlms", "--secondary", str(path),
                        "--frequencies", "6", "--out", str(bad)], bad, "MIMO PATH.json")
