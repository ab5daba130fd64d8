"""The registries are the one source of the controller kinds and plants: the compiled dispatch,
the shipped schema file and the command line agree with them."""

import argparse
import dataclasses
import json
import re

import numpy as np
import pytest

from activeseat.cli import build_parser
from design.benchmark import controller_names, design_for
from design.controllers import CONTROLLER_KINDS, kinds
from design.controllers.controller_dispatch import BUILTIN_CODES, controller_kernel
from design.controllers.registry import parse_option_text
from design.controllers.schema_gen import schema_text, with_kinds
from design.export import SCHEMA_PATH, schema
from design.plants import PLANT_KINDS, build_plant
from design.plants.plant_dispatch import BUILTIN_CODES as PLANT_CODES
from design.plants.plant_dispatch import open_loop
from seatbase.errors import InputError


def _subparser(name: str) -> argparse.ArgumentParser:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[name]


def test_every_builtin_kind_is_dispatched_to_its_own_kernel():
    # one array interface for every kind: a single-channel kind is the (1, 1) case
    assert sorted(BUILTIN_CODES) == sorted(k.code for k in CONTROLLER_KINDS.values())
    rng = np.random.default_rng(0)
    n = 400
    for name, kind in CONTROLLER_KINDS.items():
        multi = kind.channels == "multi"
        scenario = "rig-bounce-pitch" if multi else "sim-harmonics-4-8-12"
        if multi and kind.uses_reference:
            scenario = "rig-road-bounce-pitch"
        a = design_for(scenario, name, 0, 1.0)
        b = design_for(scenario, name, 0, 1.0)
        assert int(a.params[0]) == kind.code
        n_err, n_cmd = a.channel_counts
        errors = 0.1 * rng.standard_normal((n, n_err))
        reference = rng.standard_normal((n, 2))
        fundamental = np.full(n, 6.0 if multi else 4.0)
        via_dispatch, own = np.zeros((n, n_cmd)), np.zeros((n, n_cmd))
        for k in range(n):
            controller_kernel(a.state, a.params, errors[k], reference[k], fundamental[k],
                              via_dispatch[k])
            kind.kernel(b.state, b.params, errors[k], reference[k], fundamental[k], own[k])
        assert np.any(own != 0.0), name
        np.testing.assert_array_equal(via_dispatch, own)


def _identified_plant_file(folder) -> str:
    from sysid.paths import PathModel, save_path

    taps = np.exp(-np.arange(32) / 6.0) * np.sin(np.arange(32) / 3.0)
    save_path(folder / "S.json", PathModel("fir", 1000.0, "command", "seat_pan", taps))
    save_path(folder / "P.json", PathModel("fir", 1000.0, "base_accel", "seat_pan", 0.5 * taps))
    (folder / "PLANT.toml").write_text('kind = "identified"\nsecondary = "S.json"\n'
                                       'primary = "P.json"\ncommand_limit = 10.0\n'
                                       "sensor_noise_rms = 0.01\n")
    return str(folder / "PLANT.toml")


def test_every_builtin_plant_is_dispatched_to_its_own_kernel(tmp_path):
    rng = np.random.default_rng(1)
    base, command = rng.standard_normal(300), rng.standard_normal(300)
    codes = []
    options = {"identified": {"file": _identified_plant_file(tmp_path)}}
    for name in PLANT_KINDS:
        plant = build_plant(name, **options.get(name, {}))
        if plant.multichannel:  # code 0, array I/O: tests/test_bounce_pitch.py
            continue
        codes.append(plant.code)
        compiled = open_loop(plant, plant.new_state(3), base, command)
        state = plant.new_state(3)
        y = np.zeros(len(plant.sensor_names))
        own = []
        for b, u in zip(base, command, strict=True):
            own.append(y.copy())
            plant.kernel(state, plant.params, b, u, y)
        np.testing.assert_array_equal(compiled, np.asarray(own))
    assert sorted(codes) == sorted(PLANT_CODES)


def test_schema_file_is_the_one_the_registry_generates():
    # stale: a kind, its coefficients schema or an options field changed without
    # `python -m design.controllers.schema_gen`
    assert SCHEMA_PATH.read_text(encoding="utf-8") == schema_text()
    shipped = json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))
    assert "do not edit" in shipped["$comment"]
    assert shipped["properties"]["controller"]["enum"] == list(kinds())
    assert schema() == shipped   # no kind registered outside the package here
    for rule in shipped["allOf"]:
        kind = CONTROLLER_KINDS[rule["if"]["properties"]["controller"]["const"]]
        options = rule["then"]["properties"]["design"]["properties"]["options"]["properties"]
        assert list(options) == [f.name for f in dataclasses.fields(kind.options)]


def test_a_changed_options_field_makes_the_schema_differ(monkeypatch):
    @dataclasses.dataclass(frozen=True)
    class Wider(CONTROLLER_KINDS["ffpi"].options):
        extra_gain: float = 2.0

    monkeypatch.setitem(CONTROLLER_KINDS, "ffpi",
                        dataclasses.replace(CONTROLLER_KINDS["ffpi"], options=Wider))
    generated = json.loads(schema_text())
    assert generated != json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))
    rule = next(r for r in generated["allOf"]
                if r["if"]["properties"]["controller"]["const"] == "ffpi")
    assert rule["then"]["properties"]["design"]["properties"]["options"]["properties"][
        "extra_gain"] == {"type": "number", "default": 2.0}


def test_loading_validates_options_against_the_schema(tmp_path):
    from design.export import load_controller, write_controller

    controller = design_for("sim-harmonics-4-8-12", "fxlms", 0, 1.0)
    path = write_controller(tmp_path / "C.json", controller)
    document = json.loads(path.read_text())
    document["design"]["options"]["time_constant_s"] = "slow"
    path.write_text(json.dumps(document))
    with pytest.raises(InputError, match=r"design.options.time_constant_s: 'slow' is not"):
        load_controller(path)


def test_command_line_and_benchmark_follow_the_registry():
    assert set(controller_names()) == {name for name, kind in CONTROLLER_KINDS.items()
                                       if kind.channels == "single"}
    design = next(a for a in _subparser("design")._actions if a.dest == "controller")
    assert tuple(design.choices) == kinds()
    record = next(a for a in _subparser("record")._actions if a.dest == "plant")
    assert tuple(record.choices) == tuple(PLANT_KINDS)


def test_every_command_line_option_has_a_help_line():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    missing = [f"{name} {action.option_strings or action.dest}"
               for name, subparser in sub.choices.items() for action in subparser._actions
               if not isinstance(action, argparse._HelpAction) and not action.help]
    assert missing == []


@pytest.mark.parametrize("annotation, text, value", [
    (float, "2.5", 2.5), (int, "7", 7), (bool, "true", True), (bool, "off", False),
    (str, "newton", "newton"), (float | None, "none", None),
    (tuple[float, ...] | None, "6,12", (6.0, 12.0)), (tuple[float, ...] | None, "6", (6.0,)),
    (tuple[float, float, float] | None, "1,70,2", (1.0, 70.0, 2.0)),
    (float | tuple[float, ...] | str | None, "1e-3", 1e-3),
    (float | tuple[float, ...] | str | None, "1e-3,5e-4", (1e-3, 5e-4)),
    (float | tuple[float, ...] | str | None, "table-8.1-offline", "table-8.1-offline"),
])
def test_option_texts_are_read_by_the_field_type(annotation, text, value):
    parsed = parse_option_text(annotation, text, "--option x")
    assert parsed == value and type(parsed) is type(value)


@pytest.mark.parametrize("annotation, text, fragment", [
    (float, "fast", "is not a number"), (int, "2.5", "is not an integer"),
    (bool, "maybe", "is not true/false"), (float, "nan", "is not a number"),
    (tuple[float, float, float] | None, "1,2", "is not a comma list of 3 numbers or none"),
])
def test_option_texts_of_the_wrong_type_are_one_line_errors(annotation, text, fragment):
    with pytest.raises(InputError, match=rf"^--option x: '{re.escape(text)}' {fragment}"):
        parse_option_text(annotation, text, "--option x")


def test_a_kind_brings_its_own_schema_definitions():
    def base():
        return {"properties": {"controller": {}}, "$defs": {"numbers": {"type": "array"}}}

    kind = dataclasses.replace(CONTROLLER_KINDS["ffpi"], name="own-defs", coefficients_schema={
        "$defs": {"gains": {"type": "array", "items": {"type": "number"}}},
        "type": "object", "properties": {"k": {"$ref": "#/$defs/gains"}}})
    document = with_kinds(base(), [kind])
    assert document["$defs"]["gains"] == {"type": "array", "items": {"type": "number"}}
    assert "$defs" not in document["allOf"][0]["then"]["properties"]["coefficients"]
    assert document["properties"]["controller"]["enum"] == ["own-defs"]
    clash = dataclasses.replace(kind, name="clash", coefficients_schema={
        "$defs": {"numbers": {"type": "object"}}})
    with pytest.raises(ValueError, match="'numbers' differs"):
        with_kinds(base(), [clash])
