"""The registries are the one source of the controller kinds and plants: the compiled dispatch,
the shipped schema file and the command line agree with them."""

import argparse
import json

import numpy as np

from activeseat.cli import build_parser
from design.benchmark import controller_names, design_for
from design.controllers import CONTROLLER_KINDS, kinds
from design.controllers.controller_dispatch import BUILTIN_CODES, controller_kernel
from design.export import SCHEMA_PATH, schema
from design.plants import PLANT_KINDS, build_plant
from design.plants.plant_dispatch import BUILTIN_CODES as PLANT_CODES
from design.plants.plant_dispatch import open_loop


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


def test_schema_file_command_line_and_benchmark_follow_the_registry():
    shipped = json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))
    built = schema()
    assert shipped["properties"]["controller"]["enum"] == list(kinds())
    assert shipped["allOf"] == built["allOf"]
    assert set(controller_names()) == {name for name, kind in CONTROLLER_KINDS.items()
                                       if kind.channels == "single"}
    design = next(a for a in _subparser("design")._actions if a.dest == "controller")
    assert tuple(design.choices) == kinds()


def test_every_command_line_option_has_a_help_line():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    missing = [f"{name} {action.option_strings or action.dest}"
               for name, subparser in sub.choices.items() for action in subparser._actions
               if not isinstance(action, argparse._HelpAction) and not action.help]
    assert missing == []
