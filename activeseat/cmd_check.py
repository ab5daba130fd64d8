"""``activeseat check``: regression check of identified parameters for a lab's own CI."""

from __future__ import annotations

import argparse
from dataclasses import fields

from seatbase.errors import InputError

EXIT_DRIFT = 1


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``check`` sub-command."""
    from sysid.check import Tolerances

    defaults = Tolerances()
    ck = subparsers.add_parser(
        "check", help="compare a new PATH.json or FIT.json with a baseline; exit 1 on drift")
    ck.add_argument("new", help="the new PATH.json or FIT.json")
    ck.add_argument("--baseline", required=True,
                    help="the baseline file of the same kind (required)")
    ck.add_argument("--tolerance", default="",
                    help="comma-separated key=value allowances added to coverage x the"
                         " combined standard uncertainty: frequency_percent (%%, default"
                         f" {defaults.frequency_percent:g}), damping_percent (%%, default"
                         f" {defaults.damping_percent:g}), gain_db (dB, default"
                         f" {defaults.gain_db:g}), phase_deg (deg, default"
                         f" {defaults.phase_deg:g}), parameter_percent (%%, default"
                         f" {defaults.parameter_percent:g}), gof (fraction, default"
                         f" {defaults.gof:g}), coverage (dimensionless, default"
                         f" {defaults.coverage:g})")
    ck.add_argument("--targets-hz", default=None,
                    help="PATH.json: comma-separated frequencies, Hz, for gain and phase"
                         " (default: the baseline's modes, else 4,6,8,12)")
    ck.set_defaults(handler=_check)


def _tolerances(text: str):
    from sysid.check import Tolerances

    known = {f.name for f in fields(Tolerances)}
    values = {}
    for item in (t.strip() for t in text.split(",") if t.strip()):
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or key not in known:
            raise InputError(f"--tolerance {item!r}: expected key=value with key one of"
                             f" {', '.join(sorted(known))}")
        try:
            number = float(value)
        except ValueError:
            raise InputError(f"--tolerance {key}: {value!r} is not a number") from None
        if not number >= 0:
            raise InputError(f"--tolerance {key} must be >= 0, got {value}")
        values[key] = number
    return Tolerances(**values)


def _check(args: argparse.Namespace) -> int:
    from activeseat.cmd_sysid import _floats
    from sysid.check import compare_files

    targets = _floats(args.targets_hz) if args.targets_hz else None
    result = compare_files(args.new, args.baseline, _tolerances(args.tolerance), targets)
    print(result.table())
    drifted = [r.quantity for r in result.rows if r.drifted]
    if drifted:
        print(f"check: {args.new} has drifted from {args.baseline}: {', '.join(drifted)}")
        return EXIT_DRIFT
    print(f"check: {args.new} matches {args.baseline} within tolerances and uncertainties")
    return 0
