"""Benchmark harness: pure function of (scenario, controller, seed); bad input on the CLI."""

import pytest

from activeseat.cli import main
from design import benchmark


def test_same_seed_same_record():
    a = benchmark.run("sim-single-6hz", "fxlms", 3)
    b = benchmark.run("sim-single-6hz", "fxlms", 3)
    a.pop("wall_s")
    b.pop("wall_s")
    assert a == b
    assert a["attenuation_db"]["error"]["6"] >= 40.0
    for key in ("scenario", "controller", "seed", "wk_rms_before", "wk_rms_after", "vdv_before",
                "vdv_after", "settling_s", "command_peak", "saturated_fraction",
                "watchdog_events"):
        assert key in a


@pytest.mark.parametrize("argv", [
    ["benchmark", "--scenario", "nope", "--controller", "fxlms"],
    ["benchmark", "--scenario", "sim-single-6hz", "--controller", "nope"],
    ["benchmark", "--scenario", "sim-single-6hz", "--controller", "fxlms", "--seed", "-1"],
])
def test_bad_input_exit_2(argv, capsys, tmp_path):
    out = tmp_path / "BENCH.json"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("activeseat: error:") and "\n" not in err
    assert not out.exists()
