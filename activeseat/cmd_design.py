"""Sub-commands ``design`` (PATH.json -> CONTROLLER.json) and ``export`` (-> C header, .mat)."""

from __future__ import annotations

import argparse
import dataclasses
import sys
import typing

from design.controllers import CONTROLLER_KINDS, DesignOptions, kinds
from design.controllers.registry import (
    controller_kind,
    make_options,
    option_fields,
    type_members,
)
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

# the common flags: each is an alias of --option KEY=VALUE, with one meaning for every kind
# that has the option (a kind that has not refuses it by name, listing its own options)
ALIASES = (("--frequencies", "frequencies_hz"), ("--harmonics", "harmonics"),
           ("--fundamental-hz", "fundamental_hz"), ("--step-size", "step_size"),
           ("--time-constant-s", "time_constant_s"), ("--effort-weight", "effort_weight"),
           ("--comfort-weighting", "comfort_weighting"), ("--command-limit", "command_limit"))


def option_texts(args: argparse.Namespace) -> tuple[dict[str, str], dict[str, str]]:
    """({option name: text}, {option name: the flag it was given as}) from the alias flags
    and the repeatable ``--option KEY=VALUE``; a name given twice is an InputError."""
    texts, sources = {}, {}

    def add(name: str, text: str, source: str) -> None:
        if name in texts:
            raise InputError(f"{source}: {name} is given twice ({sources[name]} and {source})")
        texts[name], sources[name] = text, source

    for flag, name in ALIASES:
        value = getattr(args, flag[2:].replace("-", "_"))
        if value is not None:
            add(name, str(value), flag)
    for item in args.option or ():
        name, equals, text = item.partition("=")
        if not equals or not name.strip():
            raise InputError(f"--option: {item!r} is not KEY=VALUE")
        add(name.strip(), text.strip(), f"--option {name.strip()}")
    if "frequencies_hz" in texts and "harmonics" in texts:
        raise InputError(f"{sources['frequencies_hz']} and {sources['harmonics']}: give one of "
                         "them, not both")
    return texts, sources


def _design(args: argparse.Namespace) -> int:
    texts, sources = option_texts(args)
    options = make_options(controller_kind(args.controller), where="design", texts=texts,
                           sources=sources)
    controller = design_from_files(args.controller, args.secondary, args.primary,
                                   options=options)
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


_SHORT = {type(None): "none", bool: "bool", int: "int", float: "float", str: "text"}


def _option_line(name: str, annotation, default) -> str:
    """``name=TYPES (default)`` of one option, e.g. ``step_size=float|floats|text|none (none)``."""
    types = "|".join("floats" if typing.get_origin(m) is tuple else _SHORT.get(m, "?")
                     for m in type_members(annotation))
    shown = "required" if default is dataclasses.MISSING else "none" if default is None \
        else ",".join(map(str, default)) if isinstance(default, tuple) else str(default)
    return f"{name}={types} ({shown})"


def _packed(head: str, items: list[str], width: int = 98) -> list[str]:
    """``head: item, item, ...`` over lines of at most ``width`` characters (an item is never
    split; continuation lines indented)."""
    lines, line = [], f"  {head}:"
    for k, item in enumerate(items):
        piece = f" {item}" + ("," if k < len(items) - 1 else "")
        if len(line) + len(piece) > width:
            lines.append(line)
            line = "     "
        line += piece
    return [*lines, line]


def kind_options_help() -> str:
    """The help's epilog: the options of every registered kind, from the registry."""
    common = option_fields(DesignOptions)
    lines = ["options of each controller kind, name=types (default), for --option KEY=VALUE",
             "(floats: a comma list such as 6,12; bool: true or false; the flags above are",
             "aliases of the options of their name):"]
    lines += _packed("every kind", [_option_line(n, *v) for n, v in common.items()])
    for name in kinds():
        kind = CONTROLLER_KINDS[name]
        own = [_option_line(n, *v) for n, v in option_fields(kind.options).items()
               if n not in common]
        head = name + (f" ({kind.description})" if kind.description else "")
        lines += _packed(head, own or ["no other options"])
    return "\n".join(lines)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``design`` and ``export`` to the ``activeseat`` parser."""
    p = subparsers.add_parser("design", help="design a controller from identified path files",
                              epilog=kind_options_help(),
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--secondary", required=True, help="S PATH.json (command -> error sensor; "
                   "a MIMO PATH.json of `identify` with several inputs for the multichannel "
                   "kinds)")
    p.add_argument("--primary", help="P PATH.json (base accelerometer -> error sensor; needed "
                   "by ffpi and a broadband lqg; default: none)")
    p.add_argument("--controller", required=True, choices=kinds(),
                   help="controller kind (its options: below)")
    p.add_argument("--option", action="append", metavar="KEY=VALUE",
                   help="an option of the kind, by its name (repeatable), e.g. "
                   "--option leakage=1e-5 --option frequencies_hz=6,12; the value is read by "
                   "the option's type (a number, an integer, true/false, a text, a comma list, "
                   "none); an option the kind has not is an error listing its options")
    p.add_argument("--frequencies", help="target frequencies in Hz, e.g. 4,6,8,12 "
                   "(= --option frequencies_hz=...)")
    p.add_argument("--harmonics", help="harmonic numbers of a measured fundamental, e.g. 1,2,3 "
                   "(= --option harmonics=...; fxlms, fxlms-online, the -mc kinds)")
    p.add_argument("--fundamental-hz",
                   help="nominal fundamental in Hz for --harmonics (= --option "
                   "fundamental_hz=...; default: none)")
    p.add_argument("--step-size", help="step size(s), e.g. 1e-3 or 1e-3,5e-4, or a thesis "
                   "table name such as table-8.1-offline (= --option step_size=...; default: "
                   "the documented rule)")
    p.add_argument("--time-constant-s",
                   help="convergence time constant of the default step rule, s (= --option "
                   "time_constant_s=...; fxlms, fxlms-online, lqg and their -mc kinds; default "
                   "0.25): a longer one is a smaller step, closer to the textbook 90 degree "
                   "phase-error limit")
    p.add_argument("--effort-weight",
                   help="rho, the dimensionless weight of command power in the cost "
                   "J = E[e^2] + rho min|S_hat(f_k)|^2 E[u^2], one meaning for every kind that "
                   "takes it (design.controllers.effort): the narrow-band FXLMS kinds realise "
                   "it as their leakage, the LQG kinds as the LQR's r (= --option "
                   "effort_weight=...; default: the kind's, none for fxlms and fxlms-online, "
                   "1e-3 for lqg)")
    p.add_argument("--comfort-weighting", choices=list(WEIGHTINGS),
                   help="minimise the ISO 2631-1 weighted error (Wk vertical, We rotational, "
                   "Wd horizontal, ...): per-tone weights (fxlms, fxlms-online), a weighting "
                   "filter (fxlms-broadband), weighted states (lqg); (= --option "
                   "comfort_weighting=...; default: the raw error)")
    p.add_argument("--command-limit",
                   help="command limit in the unit of S's input (= --option command_limit=...; "
                   "default 1116: one actuator's peak force in N, thesis Table 5.1)")
    p.add_argument("--out", required=True, help="CONTROLLER.json to write")
    p.set_defaults(handler=_design)
    e = subparsers.add_parser("export", help="export a CONTROLLER.json as a C header or .mat")
    e.add_argument("controller_json", help="CONTROLLER.json")
    e.add_argument("--format", required=True, choices=FORMATS,
                   help="c-header (C99, for the seat's processor) or mat (MATLAB)")
    e.add_argument("--out", required=True, help="file to write")
    e.set_defaults(handler=_export)
