"""The main job end to end: `activeseat run --quick` writes fits, paths, controllers, the
benchmark and a self-contained report whose numbers are those of the run."""

import json
import re

import pytest
import scipy.io

from activeseat.cli import main
from activeseat.pipeline import SHIPPED_CONTROLLERS
from design.runtime import Runtime


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    return main(["run", "--quick", "--out", str(out)]), out


def test_run_quick_succeeds_and_writes_every_stage(quick_run):
    code, out = quick_run
    assert code == 0
    for folder in ("fitting", "identification", "controllers", "benchmark", "reproduction"):
        assert (out / folder).is_dir()
    assert (out / "report.html").is_file()
    assert not list(out.rglob("*.tmp")), "no temporary files may be left behind"


def test_fitting_stage_outputs(quick_run):
    _, out = quick_run
    folder = out / "fitting"
    for name in ("gan2015-vertical-joint", "gan2015-vertical-joint-dominate",
                 "gan2015-vertical-thesis", "gan2015-fore-and-aft-joint",
                 "gan2015-fore-and-aft-thesis"):
        fit = json.loads((folder / f"{name}.json").read_text())
        assert set(fit["gof"]) >= {"stht_mag", "apm_phase"}
        assert (folder / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    comparison = json.loads((folder / "comparison.json").read_text())
    assert {"vertical", "fore-and-aft"} == set(comparison)
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["fits"]["gan2015-vertical-joint"]["mean_gof"] >= 0.90


def test_exported_controllers_load_and_carry_the_same_numbers(quick_run):
    _, out = quick_run
    for kind in SHIPPED_CONTROLLERS:
        runtime = Runtime.load(out / "controllers" / f"{kind}.json")
        assert runtime.config["controller"] == kind
        assert runtime.fs_hz == 1000.0
        header = (out / "controllers" / f"{kind}.h").read_text()
        assert "#define" in header
        mat = scipy.io.loadmat(out / "controllers" / f"{kind}.mat")
        assert float(mat["fs_hz"].ravel()[0]) == runtime.fs_hz


def test_exported_fxlms_cancels_the_6hz_tone_from_its_file(quick_run):
    _, out = quick_run
    summary = json.loads((out / "summary.json").read_text())
    record = summary["design"]["controllers"]["fxlms"]["closed_loop"]
    assert record["attenuation_db"]["seat_pan"]["6"] >= 30.0
    assert record["watchdog_events"] == 0


def test_report_is_self_contained_and_quotes_this_runs_numbers(quick_run):
    _, out = quick_run
    html = (out / "report.html").read_text()
    assert not re.search(r"""src=["']https?:""", html)
    assert html.count("data:image/png;base64,") >= 8
    for heading in ("headline numbers", "Biodynamic model fits", "Identified seat paths",
                    "Exported controllers", "Controller benchmark", "Section 7.6"):
        assert heading in html
    bench = json.loads((out / "benchmark" / "BENCH.json").read_text())
    summary = json.loads((out / "summary.json").read_text())
    assert summary["benchmark"]["records"] == bench
    fxlms = next(r for r in bench
                 if (r["scenario"], r["controller"]) == ("rig-single-6hz-sp1", "fxlms"))
    assert f"{fxlms['attenuation_db']['seat_pan']['6']:.1f} dB" in html


def test_headline_verdicts_follow_from_the_records(quick_run):
    from activeseat.report_sections import headline_findings

    _, out = quick_run
    summary = json.loads((out / "summary.json").read_text())
    table = headline_findings(summary)
    assert set(table["appears"]) <= {"yes", "NO", "not run"}
    sp1 = table[table["result"] == "6 Hz, seat pan, fxlms (off-line S_hat)"].iloc[0]
    record = next(r for r in summary["benchmark"]["records"]
                  if (r["scenario"], r["controller"]) == ("rig-single-6hz-sp1", "fxlms"))
    expected = "yes" if record["attenuation_db"]["seat_pan"]["6"] >= 30 else "NO"
    assert sp1["appears"] == expected
    assert "not run" in set(table["appears"]), "a quick run leaves scenarios out"


@pytest.mark.parametrize("arguments, message", [
    (["--out", "{file}"], "is not a folder"),
    (["--seed", "-1"], "--seed"),
])
def test_run_refuses_bad_settings_before_working(tmp_path, capsys, arguments, message):
    existing = tmp_path / "a-file"
    existing.write_text("x")
    arguments = [a.format(file=existing) for a in arguments]
    if "--out" not in arguments:
        arguments += ["--out", str(tmp_path / "out")]
    assert main(["run", "--quick", *arguments]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]
