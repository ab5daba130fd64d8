"""Sub-command ``robustness``: a controller's attenuation and divergence over gain and phase
errors of the true secondary path (ROBUST.json, and a PNG map); see :mod:`design.robustness`."""

from __future__ import annotations

import argparse
import re
import sys

from seatbase.errors import InputError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``robustness`` to the ``activeseat`` parser."""
    from design.plants import PLANT_KINDS
    from design.robustness import DEFAULT_GAINS, DEFAULT_PHASES, SETTLE_TIME_CONSTANTS
    from design.scenarios import shipped_scenarios

    p = subparsers.add_parser(
        "robustness", help="map a controller's attenuation and divergence over gain and "
        "phase errors of the secondary path", allow_abbrev=False)
    p.add_argument("--controller-file", required=True, metavar="CONTROLLER.json",
                   help="CONTROLLER.json to run (reset before each point); --controller is a "
                   "kind in every other sub-command, here the file is --controller-file")
    p.add_argument("--plant", help=f"a registered plant ({', '.join(PLANT_KINDS)}) or a "
                   "PLANT.toml of identified paths (default: the scenario's plant)")
    p.add_argument("--scenario", required=True, help="a shipped scenario or a SCENARIO.toml "
                   f"({', '.join(shipped_scenarios())}); the phase error is exact at its "
                   "first target")
    p.add_argument("--gain-error-db", default=DEFAULT_GAINS,
                   help="gain errors of the true S in dB: start:stop:step (stop included) "
                   f"or a comma list (default {DEFAULT_GAINS})")
    p.add_argument("--phase-error-deg", default=DEFAULT_PHASES,
                   help="phase errors of the true S at the target in degrees: start:stop:step "
                   f"or a comma list (default {DEFAULT_PHASES})")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the base motion and sensor noise (default 0)")
    p.add_argument("--duration-s", type=float,
                   help="length of each run in s (default: the scenario's, or switch-on + "
                   f"{SETTLE_TIME_CONSTANTS:g} controller time constants + the evaluation "
                   "window if longer)")
    p.add_argument("--out", required=True, help="ROBUST.json to write")
    p.add_argument("--plot", help="PNG of the map to write (default: none)")
    # grids such as -150:150:10 or -6,0,6 are values, not options (argparse before Python 3.13
    # takes only plain negative numbers for values; the sub-command has no option like them)
    p._negative_number_matcher = re.compile(r"^-\.?\d[\d.:,eE+-]*$")
    p.set_defaults(handler=_robustness)


def _robustness(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from design.robustness import parse_grid, robustness_map, write_map_json, write_map_png

    if not args.out.lower().endswith(".json"):
        raise InputError(f"--out: {args.out!r} must be a .json file")
    if args.plot is not None and not args.plot.lower().endswith(".png"):
        raise InputError(f"--plot: {args.plot!r} must be a .png file")
    gains = parse_grid(args.gain_error_db, "--gain-error-db")
    phases = parse_grid(args.phase_error_deg, "--phase-error-deg")
    if args.seed < 0:
        raise InputError(f"--seed: must be >= 0, got {args.seed}")
    bars = []   # opened at the first point, so that an input error prints one line only

    def progress(gain, phase):
        if not bars:
            bars.append(tqdm(total=len(gains) * len(phases), file=sys.stderr))
        bars[0].set_description(f"{gain:+g} dB {phase:+g} deg")
        bars[0].update(1)

    try:
        result = robustness_map(args.controller_file, args.plant, args.scenario, gains, phases,
                                args.seed, args.duration_s, progress)
    finally:
        for bar in bars:
            bar.close()
    write_map_json(args.out, result)
    if args.plot:
        write_map_png(args.plot, result)
    edge = result.stability_edge
    sides = "" if edge is None else ", ".join(
        f"{name} side: diverged at {edge[name]['diverged_deg']}, stable at "
        f"{edge[name]['stable_deg']} deg" for name in ("negative", "positive"))
    print(f"{len(result.points)} points, {sum(p.diverged for p in result.points)} diverged, "
          f"{result.wall_s:.1f} s; runs of {result.scenario['duration_s']:g} s at "
          f"{result.target_hz:g} Hz" + (f"; edge at 0 dB: {sides}" if sides else "")
          + f" -> {args.out}")
    return 0
