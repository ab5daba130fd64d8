"""`activeseat design`: kind options through --option KEY=VALUE (checked and typed by the kind),
the common flags as its aliases, the help generated from the registry; one meaning per option
name across sub-commands."""

import argparse
import json

import pytest
from cli_checks import expect_bad
from test_export import FS, P_TAPS, S_TAPS

from activeseat.cli import build_parser, main
from design.controllers import CONTROLLER_KINDS, DesignOptions, kinds
from design.controllers.registry import option_fields
from sysid.paths import PathModel, save_path


@pytest.fixture(scope="module")
def paths(tmp_path_factory):
    folder = tmp_path_factory.mktemp("paths")
    save_path(folder / "S.json", PathModel("fir", FS, "u", "seat_pan", S_TAPS))
    save_path(folder / "P.json", PathModel("fir", FS, "base_accel", "seat_pan", P_TAPS))
    return folder / "S.json", folder / "P.json"


def _design(paths, out, *argv) -> dict:
    s, p = paths
    assert main(["design", "--secondary", str(s), "--primary", str(p), "--out", str(out),
                 *argv]) == 0
    return json.loads(out.read_text())


def test_option_and_its_alias_give_the_same_controller(paths, tmp_path):
    by_flag = _design(paths, tmp_path / "a.json", "--controller", "fxlms", "--frequencies",
                      "6,12", "--step-size", "1e-3,5e-4", "--command-limit", "200")
    by_option = _design(paths, tmp_path / "b.json", "--controller", "fxlms", "--option",
                        "frequencies_hz=6,12", "--option", "step_size=1e-3,5e-4",
                        "--option", "command_limit=200")
    assert by_flag["coefficients"] == by_option["coefficients"]
    assert by_flag["design"]["options"] == by_option["design"]["options"]
    options = by_option["design"]["options"]
    assert options["frequencies_hz"] == [6.0, 12.0] and options["step_size"] == [1e-3, 5e-4]
    assert by_option["limits"]["command_limit"] == 200.0


def test_options_without_a_flag_reach_the_kind_typed(paths, tmp_path):
    doc = _design(paths, tmp_path / "o.json", "--controller", "fxlms-online", "--frequencies",
                  "6", "--option", "noise_seed=7", "--option", "leakage=2e-6",
                  "--option", "aux_noise_variance=none")
    options = doc["design"]["options"]
    assert options["noise_seed"] == 7 and isinstance(options["noise_seed"], int)
    assert options["leakage"] == 2e-6 and options["aux_noise_variance"] is None
    assert doc["coefficients"]["online"]["noise_seed"] == 7
    assert doc["coefficients"]["leakage"] == [2e-6]
    taps = _design(paths, tmp_path / "b.json", "--controller", "fxlms-broadband",
                   "--option", "filter_taps=64")
    assert taps["design"]["options"]["filter_taps"] == 64


def test_effort_weight_is_one_rho_for_every_kind_that_takes_it(paths, tmp_path):
    fx = _design(paths, tmp_path / "f.json", "--controller", "fxlms", "--frequencies", "6",
                 "--effort-weight", "0.01")
    lqg = _design(paths, tmp_path / "l.json", "--controller", "lqg", "--frequencies", "6",
                  "--option", "effort_weight=0.01")
    assert fx["design"]["options"]["effort_weight"] == 0.01
    assert lqg["design"]["options"]["effort_weight"] == 0.01
    assert fx["design"]["effort_weight"] == 0.01 and lqg["design"]["effort_weight"] == 0.01
    text = " ".join(_design_help().split())
    assert "rho, the dimensionless weight of command power" in text
    assert "one meaning for every kind that takes it" in text


@pytest.mark.parametrize("argv, fragment", [
    (["--controller", "fxlms", "--frequencies", "6", "--option", "wobble=1"],
     "fxlms has no option 'wobble' (its options: comfort_weighting, command_limit,"),
    (["--controller", "ffpi", "--frequencies", "6", "--effort-weight", "0.1"],
     "ffpi has no option 'effort_weight'"),
    (["--controller", "fxlms", "--frequencies", "6", "--option", "leakage=much"],
     "--option leakage: 'much' is not a number"),
    (["--controller", "fxlms-online", "--frequencies", "6", "--option", "noise_seed=1.5"],
     "--option noise_seed: '1.5' is not an integer"),
    (["--controller", "fxlms", "--frequencies", "6,x"],
     "--frequencies: '6,x' is not a comma list of numbers or none"),
    (["--controller", "fxlms", "--option", "leakage"], "--option: 'leakage' is not KEY=VALUE"),
    (["--controller", "fxlms", "--frequencies", "6", "--option", "frequencies_hz=8"],
     "frequencies_hz is given twice (--frequencies and --option frequencies_hz)"),
    (["--controller", "fxlms", "--option", "frequencies_hz=6", "--harmonics", "1"],
     "--option frequencies_hz and --harmonics: give one of them, not both"),
    (["--controller", "fxlms", "--command-limit", "inf", "--frequencies", "6"],
     "--command-limit: 'inf' is not a number"),
])
def test_bad_options_are_one_line_and_write_nothing(paths, tmp_path, capsys, argv, fragment):
    s, p = paths
    out = tmp_path / "C.json"
    expect_bad(capsys, ["design", "--secondary", str(s), "--primary", str(p), "--out",
                        str(out), *argv], out, fragment)


def _design_help() -> str:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices["design"].format_help()


def test_the_help_lists_every_kind_with_its_options():
    text = _design_help()
    listing = text[text.index("options of each controller kind"):]
    blocks = {}
    for line in listing.splitlines()[3:]:
        if line.startswith("  ") and not line.startswith("     "):
            name = line.split()[0].rstrip(":")
            blocks[name] = line
        else:
            blocks[name] += line
    assert list(blocks) == ["every", *kinds()]
    common = option_fields(DesignOptions)
    for option in common:
        assert f" {option}=" in blocks["every"], option
    for name in kinds():
        for option in set(option_fields(CONTROLLER_KINDS[name].options)) - set(common):
            assert f" {option}=" in blocks[name], (name, option)
    assert "step_size=float|floats|text|none (none)" in blocks["fxlms"]
    assert "filter_taps=int (128)" in blocks["fxlms-broadband"]


def test_controller_is_a_kind_and_the_file_is_controller_file(tmp_path, capsys):
    out = tmp_path / "R.json"
    # robustness has no --controller (nor an abbreviation of --controller-file)
    expect_bad(capsys, ["robustness", "--controller", "C.json", "--scenario", "x", "--out",
                        str(out)], out, "--controller-file")
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, subparser in sub.choices.items():
        for action in subparser._actions:
            if "--controller" in action.option_strings:
                assert action.metavar is None and "CONTROLLER.json" not in action.help, name
