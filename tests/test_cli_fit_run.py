"""The fitting stage of `activeseat run --quick`: JSON results, plots, the GOF table."""

import json

from activeseat.cli import main


def test_run_quick_writes_fits_comparison_and_plots(capsys, tmp_path):
    assert main(["run", "--quick", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "gan2015-vertical (published parameters)" in printed
    folder = tmp_path / "fitting"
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
