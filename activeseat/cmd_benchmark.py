"""Sub-commands ``benchmark`` (controllers on the scenario suite), ``calibrate`` (the rig-twin
calibration report) and ``record`` (a simulated plant's recording)."""

from __future__ import annotations

import argparse
import inspect
import json
import sys
import typing

from design.plants.simulation import write_simulated_recording
from seatbase.errors import InputError
from seatbase.files import atomic_write_json


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add this module's sub-commands to the ``activeseat`` parser."""
    from design.benchmark import controller_names
    from design.plants import PLANT_KINDS
    from design.plants.rig_twin import REALISMS
    from design.scenarios import shipped_scenarios

    bench = subparsers.add_parser("benchmark", help="run controllers on the scenario suite")
    bench.add_argument("--scenario", required=True,
                       help="a shipped scenario, 'all' (every shipped one) or a SCENARIO.toml: "
                       f"{', '.join(shipped_scenarios())}")
    bench.add_argument("--controller", required=True,
                       help=f"controller kind or 'all' ({', '.join(controller_names())})")
    bench.add_argument("--plant", help="run on this plant instead of each scenario's own: "
                       f"a registered plant ({', '.join(PLANT_KINDS)}) or a PLANT.toml of "
                       "identified paths (default: the scenario's plant)")
    bench.add_argument("--seed", type=int, default=0,
                       help="seed of the excitation and sensor noise (default 0)")
    bench.add_argument("--out", help="BENCH.json to write (default: none, table only)")
    bench.add_argument("--plots", help="folder for the plots of each run (default: none)")
    bench.add_argument("--twin", choices=REALISMS,
                       help="rig twin of the rig scenarios: validated (the default of "
                       "rig_twin.toml) or ideal (the linear limit); default: the TOML's")
    bench.set_defaults(handler=_benchmark)
    cal = subparsers.add_parser(
        "calibrate", help="rig-twin calibration: chapter 5 report, --fit, --validate")
    cal.add_argument("--json", action="store_true",
                     help="print the report as JSON (default: a text summary)")
    what = cal.add_mutually_exclusive_group()
    what.add_argument("--fit", action="store_true",
                      help="fit the validated twin's calibrated parameter to thesis 8.2 "
                      "(6 Hz, path 1, off-line, 30 dB) and compare with the shipped value")
    what.add_argument("--validate", action="store_true",
                      help="the validation table: thesis vs the validated twin, held-out "
                      "results predicted with the shipped calibration")
    cal.set_defaults(handler=_calibrate)
    rec = subparsers.add_parser(
        "record", help="simulate a plant and write a rig recording (sysid CSV format)")
    rec.add_argument("--plant", default="rig-twin", choices=tuple(PLANT_KINDS),
                     help="registered plant to simulate (default rig-twin): " + "; ".join(
                         f"{name}: {kind.description}" for name, kind in PLANT_KINDS.items()))
    rec.add_argument("--plant-option", action="append", metavar="KEY=VALUE",
                     help="an option of the plant's builder, by its name (repeatable), read by "
                     "its type, e.g. --plant-option occupant_mass_kg=70 or --plant-option "
                     "file=PLANT.toml (identified); an option the builder has not is an error "
                     "listing its options")
    rec.add_argument("--occupant", choices=["model", "dummy", "empty"],
                     help="occupant of a plant that has one (rig-twin, rig-twin-pitch): fitted "
                     "5-DOF model (the builder's default), 55 kg dummy, or empty seat")
    rec.add_argument("--twin", choices=REALISMS,
                     help="realism of a plant that has one (rig-twin, rig-twin-pitch): "
                     "validated (command in V) or ideal (command in N); default: "
                     "rig_twin.toml's")
    rec.add_argument("--duration-s", type=float, default=20.0,
                     help="length of the recording in s (default 20; ignored with --base)")
    rec.add_argument("--command-rms", type=float, default=0.0,
                     help="white noise on the actuator command, in the plant's command unit "
                     "(V for the validated rig-twin, N for the ideal; default 0); independent "
                     "per actuator on a multichannel plant (rig-twin-pitch)")
    rec.add_argument("--base-rms", type=float, default=0.0,
                     help="white base acceleration in m/s^2 (default 0); independent per base "
                     "channel on a multichannel plant (heave m/s^2, pitch rad/s^2)")
    rec.add_argument("--base", help="base acceleration from a recording CSV (e.g. of "
                     "`activeseat excite`) instead of white noise (default: none; on a "
                     "multichannel plant the heave, its other channels at rest)")
    rec.add_argument("--base-channel", default="base_accel",
                     help="channel of --base, in m/s^2 (default base_accel)")
    rec.add_argument("--seed", type=int, default=0,
                     help="seed of the white noise and the sensor noise (default 0)")
    rec.add_argument("--out", required=True, help="recording CSV to write")
    rec.set_defaults(handler=_record)


def _benchmark(args: argparse.Namespace) -> int:
    import numpy as np
    from tqdm import tqdm

    from design import benchmark
    from design.benchmark.run_plots import write_plots
    from design.scenarios import base_signal

    if args.seed < 0:
        raise InputError(f"--seed: must be >= 0, got {args.seed}")
    names = benchmark.suite_names() if args.scenario == "all" else (args.scenario,)
    scenarios = [benchmark.with_realism(benchmark.resolve_scenario(s, args.plant), args.twin)
                 for s in names]
    if args.controller != "all":
        benchmark.check_controller(args.controller)
    controllers = {s.name: benchmark.controllers_for(s) if args.controller == "all"
                   else (args.controller,) for s in scenarios}
    # every input problem (files, rates, targets, designs) before anything is written
    designed = {}
    for s in scenarios:
        base = base_signal(s, args.seed, benchmark.scenario_plant(s).fs_hz).base_m_s2
        for c in controllers[s.name]:
            designed[s.name, c] = benchmark.design_for(s, c, args.seed, float(np.std(base)))
    records = []
    with tqdm(total=len(designed), file=sys.stderr) as bar:
        for s in scenarios:
            for c in controllers[s.name]:
                bar.set_description(f"{s.name} {c}")
                data = benchmark.simulate_run(s, c, args.seed, controller=designed[s.name, c])
                records.append(data.record)
                if args.plots:
                    write_plots(data, args.plots)
                bar.update(1)
    print(benchmark.format_table(records))
    if args.out:
        atomic_write_json(args.out, {"format": "activeseat-benchmark", "runs": records})
    return 0


def _calibrate(args: argparse.Namespace) -> int:
    if args.fit:
        return _calibrate_fit(args.json)
    if args.validate:
        return _calibrate_validate(args.json)
    from design.plants.calibration import calibration_report

    report = calibration_report()
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print("rig-twin calibration (stepped sine 1-25 Hz, 0.5 Hz steps)")
    print("empty seat, base level -> resonance, peak transmissibility:")
    for lv in report["empty_seat"]:
        print(f"  {lv['base_g']:5.2f} g  {lv['resonance_hz']:5.1f} Hz  "
              f"{lv['peak_transmissibility']:5.2f}")
    print(f"empty seat at 0.1 g: {report['empty_resonance_hz']:.1f} Hz, "
          f"peak {report['empty_peak_transmissibility']:.2f} "
          f"(thesis: 10-14 Hz, > 2) -> {'ok' if report['empty_ok'] else 'NOT MET'}")
    first = report["dummy_first_resonance_transmissibility_hz"]
    print(f"with the dummy: first resonance {first:.1f}"
          f" Hz (base 0.1 g), {report['dummy_first_resonance_force_hz']:.1f} Hz (actuator force)"
          f" (thesis: below 10 Hz) -> {'ok' if report['dummy_ok'] else 'NOT MET'}")
    return 0


def _calibrate_fit(as_json: bool) -> int:
    from design.plants.rig_twin import load_rig_parameters
    from design.plants.twin_validation import (
        TARGET_DB,
        derive_online_time_constant_s,
        fit_calibration,
    )

    config = load_rig_parameters()
    shipped = dict(config["calibration"])
    fitted = fit_calibration()
    derived = {"online_time_constant_s": derive_online_time_constant_s()}
    shipped_derived = {"online_time_constant_s":
                       float(config["validated"]["online_time_constant_s"])}
    if as_json:
        print(json.dumps({"fitted": fitted, "shipped": shipped, "derived": derived,
                          "shipped_derived": shipped_derived}, indent=2))
        return 0
    print(f"fitted to thesis 8.2.1 (6 Hz, path 1, off-line, {TARGET_DB:g} dB at the seat pan):")
    for name, value in fitted.items():
        same = "same as shipped" if shipped.get(name) == value else \
            f"shipped {shipped.get(name)}"
        print(f"  {name} = {value:g} ({same})")
    print("derived from the thesis's rig step sizes on the twin's identified paths (not fitted):")
    for name, value in derived.items():
        same = "same as shipped" if shipped_derived[name] == value else \
            f"shipped {shipped_derived[name]}"
        print(f"  {name} = {value:g} ({same})")
    return 0


def _calibrate_validate(as_json: bool) -> int:
    from design.plants.twin_validation import format_validation, validation_rows

    table = validation_rows()
    print(json.dumps(table, indent=2) if as_json else format_validation(table))
    return 0


def _record(args: argparse.Namespace) -> int:
    import numpy as np

    from design.plants import build_plant

    if not args.out.lower().endswith(".csv"):
        raise InputError(f"--out: {args.out!r} must be a .csv file")
    for option, value in (("--command-rms", args.command_rms), ("--base-rms", args.base_rms)):
        if not (np.isfinite(value) and value >= 0):
            raise InputError(f"{option}: must be a finite number >= 0, got {value}")
    if args.seed < 0:
        raise InputError(f"--seed: must be >= 0, got {args.seed}")
    options = plant_options(args.plant, args)
    plant = build_plant(args.plant, **options)
    rng = np.random.default_rng(args.seed)
    if args.base:
        from sysid.timeseries import read_recording

        recording = read_recording(args.base)
        if recording.fs_hz != plant.fs_hz:
            raise InputError(f"{args.base}: sampled at {recording.fs_hz:g} Hz, the plant runs "
                             f"at {plant.fs_hz:g} Hz")
        base = recording.channel(args.base_channel)
        if args.base_rms:
            raise InputError("--base-rms: give either --base or --base-rms, not both")
    else:
        if not args.duration_s > 0:
            raise InputError(f"--duration-s: must be > 0, got {args.duration_s}")
        n = round(args.duration_s * plant.fs_hz)
        base = args.base_rms * rng.standard_normal(n)
    n_base, n_cmd = len(plant.base_names), len(plant.command_names)
    if n_base > 1:   # a multichannel base: white in every channel, or the recording in the first
        extra = (args.base_rms * rng.standard_normal((base.size, n_base - 1)) if not args.base
                 else np.zeros((base.size, n_base - 1)))
        base = np.column_stack([base, extra])
    # independent white commands per actuator (uncorrelated: a MIMO path can be identified)
    command = args.command_rms * rng.standard_normal((base.shape[0], n_cmd) if n_cmd > 1
                                                     else base.shape[0])
    write_simulated_recording(plant, args.out, base, command, seed=args.seed)
    print(f"recorded {base.shape[0]} samples of {plant.name} ({', '.join(plant.sensor_names)}) "
          f"-> {args.out}")
    return 0


def plant_options(name: str, args: argparse.Namespace) -> dict:
    """The builder options of plant ``name`` from ``--plant-option KEY=VALUE`` (read by the
    builder's annotation: :func:`design.controllers.registry.parse_option_text`) and the
    aliases ``--occupant`` (occupant; empty: None) and ``--twin`` (realism), refused with one
    line by a builder that has no such parameter; a required parameter left out is an error."""
    from design.controllers.registry import parse_option_text
    from design.plants import PLANT_KINDS

    build = PLANT_KINDS[name].build
    parameters = inspect.signature(build).parameters
    try:
        hints = typing.get_type_hints(build)
    except Exception:  # an annotation a plug-in cannot resolve: its values stay text
        hints = {}
    open_ended = any(p.kind is p.VAR_KEYWORD for p in parameters.values())
    named = [n for n, p in parameters.items() if p.kind in (p.POSITIONAL_OR_KEYWORD,
                                                            p.KEYWORD_ONLY)]
    options = {}
    for item in args.plant_option or ():
        key, equals, text = (part.strip() for part in item.partition("="))
        if not equals or not key:
            raise InputError(f"--plant-option: {item!r} is not KEY=VALUE")
        if key in options:
            raise InputError(f"--plant-option {key}: given twice")
        if key not in named and not open_ended:
            raise InputError(f"--plant-option {key}: {name} has no option {key!r} (its "
                             f"options: {', '.join(named) or 'none'})")
        options[key] = parse_option_text(hints.get(key, str), text, f"--plant-option {key}")
    for flag, key, value, refusal in (
            ("--occupant", "occupant", args.occupant, "has no occupant"),
            ("--twin", "realism", args.twin, "has no realism (not a rig twin)")):
        if value is None:
            continue
        if key not in named:
            raise InputError(f"{flag}: {name} {refusal}")
        if key in options:
            raise InputError(f"{flag}: {key} is given twice ({flag} and --plant-option)")
        options[key] = None if value == "empty" else value
    missing = [n for n in named if parameters[n].default is inspect.Parameter.empty
               and n not in options]
    if missing:
        raise InputError(f"--plant {name}: needs --plant-option {missing[0]}=... (its required "
                         f"options: {', '.join(missing)})")
    return options
