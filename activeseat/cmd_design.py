"""Sub-commands ``design`` (PATH.json -> CONTROLLER.json) and ``export`` (-> C header, .mat)."""

from __future__ import annotations

import argparse
import sys

from design.controllers import kinds
from design.export import (
    FORMATS,
    PHASE_MARGIN_WARNING_DEG,
    design_from_files,
    export,
    load_controller,
    write_controller,
)
from seatbase.errors import InputError
from sysid.iso2631 import WEIGHTINGS


def _numbers(text: str | None, option: str) -> list[float] | None:
    if text is None:
        return None
    values = []
    for item in text.split(","):
        try:
            values.append(float(item))
        except ValueError:
            raise InputError(f"{option}: {item.strip()!r} is not a number") from None
    return values


def _step_size(text: str | None):
    if text is None:
        return None
    try:
        return _numbers(text, "--step-size")
    except InputError:
        return text.strip()


def _design(args: argparse.Namespace) -> int:
    if args.frequencies is not None and args.harmonics is not None:
        raise InputError("--frequencies and --harmonics: give one of them, not both")
    given = {
        "frequencies_hz": _numbers(args.frequencies, "--frequencies"),
        "harmonics": _numbers(args.harmonics, "--harmonics"),
        "step_size": _step_size(args.step_size),
        "fundamental_hz": args.fundamental_hz,
        "time_constant_s": args.time_constant_s,
        "effort_weight": args.effort_weight,
        "comfort_weighting": args.comfort_weighting,
    }
    # only the options the user gave: a kind that has no such option says so by name
    options = {k: v for k, v in given.items() if v is not None}
    controller = design_from_files(args.controller, args.secondary, args.primary,
                                   command_limit=args.command_limit, **options)
    write_controller(args.out, controller)
    print(f"wrote {args.out} ({args.controller}, fs {controller.fs_hz:g} Hz)")
    phase = controller.config["design"].get("secondary_phase_uncertainty", {})
    if phase.get("available"):
        for f, u, m in zip(phase["frequency_hz"], phase["phase_uncertainty_deg"],
                           phase["margin_to_90_deg"], strict=True):
            print(f"S_hat phase uncertainty at {f:g} Hz: +-{u:.1f} deg (95 %), margin to the "
                  f"90 deg FXLMS limit {m:.1f} deg")
        if phase["warning"]:
            print(f"activeseat: warning: the phase uncertainty of S_hat leaves less than "
                  f"{PHASE_MARGIN_WARNING_DEG:g} deg to the 90 deg limit: identify S with more "
                  "data or a stronger excitation", file=sys.stderr)
    else:
        print(f"S_hat phase uncertainty: not available ({phase.get('reason', 'unknown')})")
    return 0


def _export(args: argparse.Namespace) -> int:
    controller = load_controller(args.controller_json)
    export(controller, args.format, args.out)
    print(f"wrote {args.out} ({args.format})")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``design`` and ``export`` to the ``activeseat`` parser."""
    p = subparsers.add_parser("design", help="design a controller from identified path files")
    p.add_argument("--secondary", required=True, help="S PATH.json (command -> error sensor; "
                   "a MIMO PATH.json of `identify` with several inputs for the multichannel "
                   "kinds)")
    p.add_argument("--primary", help="P PATH.json (base accelerometer -> error sensor; needed "
                   "by ffpi and a broadband lqg; default: none)")
    p.add_argument("--controller", required=True, choices=kinds(), help="controller kind")
    p.add_argument("--frequencies", help="target frequencies in Hz, e.g. 4,6,8,12")
    p.add_argument("--harmonics", help="harmonic numbers of a measured fundamental, e.g. 1,2,3 "
                   "(fxlms, fxlms-online)")
    p.add_argument("--fundamental-hz", type=float,
                   help="nominal fundamental in Hz for --harmonics (default: none)")
    p.add_argument("--step-size", help="step size(s), e.g. 1e-3 or 1e-3,5e-4, or a thesis "
                   "table name such as table-8.1-offline (default: the documented rule)")
    p.add_argument("--time-constant-s", type=float,
                   help="convergence time constant of the default step rule, s (fxlms, "
                   "fxlms-online, lqg; default 0.25): a longer one is a smaller step, closer "
                   "to the textbook 90 degree phase-error limit")
    p.add_argument("--effort-weight", type=float,
                   help="weight rho of command power in the cost E[e^2] + rho "
                   "min|S_hat(f)|^2 E[u^2] (fxlms, fxlms-online: sets the leakage; lqg: the "
                   "LQR's r; default: none for fxlms, 1e-3 for lqg)")
    p.add_argument("--comfort-weighting", choices=list(WEIGHTINGS),
                   help="minimise the ISO 2631-1 weighted error (Wk vertical, We rotational, "
                   "Wd horizontal, ...): per-tone weights (fxlms, fxlms-online), a weighting "
                   "filter (fxlms-broadband), weighted states (lqg); default: the raw error")
    p.add_argument("--command-limit", type=float, default=1116.0,
                   help="command limit in the unit of S's input (default 1116: one actuator's "
                   "peak force in N, thesis Table 5.1)")
    p.add_argument("--out", required=True, help="CONTROLLER.json to write")
    p.set_defaults(handler=_design)
    e = subparsers.add_parser("export", help="export a CONTROLLER.json as a C header or .mat")
    e.add_argument("controller_json", help="CONTROLLER.json")
    e.add_argument("--format", required=True, choices=FORMATS,
                   help="c-header (C99, for the seat's processor) or mat (MATLAB)")
    e.add_argument("--out", required=True, help="file to write")
    e.set_defaults(handler=_export)
