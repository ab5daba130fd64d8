"""Sub-commands of the design area: ``benchmark`` (controllers on the scenario suite) and
``calibrate`` (the rig-twin calibration report)."""

from __future__ import annotations

import argparse
import json
import sys

from fitting.errors import InputError
from fitting.files import atomic_write_json


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add this module's sub-commands to the ``activeseat`` parser."""
    bench = subparsers.add_parser("benchmark", help="run controllers on the scenario suite")
    bench.add_argument("--scenario", required=True, help="scenario name or 'all'")
    bench.add_argument("--controller", required=True, help="controller name or 'all'")
    bench.add_argument("--seed", type=int, default=0)
    bench.add_argument("--out", help="BENCH.json to write")
    bench.add_argument("--plots", help="folder for plots")
    bench.set_defaults(handler=_benchmark)
    cal = subparsers.add_parser("calibrate", help="rig-twin calibration report (chapter 5)")
    cal.add_argument("--json", action="store_true", help="print the report as JSON")
    cal.set_defaults(handler=_calibrate)


def _benchmark(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from design import benchmark
    from design.scenarios import get_scenario

    scenarios = benchmark.suite_names() if args.scenario == "all" else (args.scenario,)
    controllers = benchmark.CONTROLLERS if args.controller == "all" else (args.controller,)
    for s in scenarios:
        get_scenario(s)
    for c in controllers:
        benchmark.check_controller(c)
    if args.seed < 0:
        raise InputError(f"--seed: must be >= 0, got {args.seed}")
    records = []
    with tqdm(total=len(scenarios) * len(controllers), file=sys.stderr) as bar:
        for s in scenarios:
            for c in controllers:
                bar.set_description(f"{s} {c}")
                data = benchmark.simulate_run(s, c, args.seed)
                records.append(data.record)
                if args.plots:
                    benchmark.write_plots(data, args.plots)
                bar.update(1)
    print(benchmark.format_table(records))
    if args.out:
        atomic_write_json(args.out, {"format": "activeseat-benchmark", "runs": records})
    return 0


def _calibrate(args: argparse.Namespace) -> int:
    from design.plants import calibration_report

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
