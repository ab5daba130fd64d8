"""Sub-commands of biodynamic model fitting: ``fit``, ``gof``, ``compare``, ``models``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from fitting.compare import compare_models, format_table
from fitting.data import GOF_KEYS, read_response_csv
from fitting.fit import fit_model
from fitting.gof import gof_table, mean_gof
from fitting.models import (
    check_parameters,
    library,
    load_model,
    read_bounds_csv,
    read_parameter_values,
)
from seatbase.errors import InputError
from seatbase.files import atomic_write_bytes, atomic_write_json, sha256_of_file


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add this module's sub-commands to the ``activeseat`` parser."""
    model_help = "library model name (see `activeseat models`) or a model TOML file"
    fit = subparsers.add_parser("fit", help="fit a biodynamic model to measured responses")
    fit.add_argument("--model", required=True, help=model_help)
    fit.add_argument("--data", required=True,
                     help="CSV: frequency_hz (Hz) + stht/dpmi (N s/m)/apm (kg) columns")
    fit.add_argument("--bounds", help="CSV name,initial,lower,upper (default: the model's)")
    fit.add_argument("--mode", default="joint", choices=("joint", "thesis"),
                     help="joint: one parameter set for every curve (default); thesis: per-"
                     "function fits averaged (thesis 3.5)")
    fit.add_argument("--objective", default="mean", choices=("mean", "dominate"),
                     help="mean: maximise the mean GOF (default); dominate: the same with every "
                     "GOF at least Table 3.5's")
    fit.add_argument("--starts", type=int, default=8, help="multi-start count (default 8)")
    fit.add_argument("--seed", type=int, default=0, help="seed of the start points (default 0)")
    fit.add_argument(
        "--weight", action="append", default=[], metavar="KEY=W",
        help="weight of one GOF term in the joint objective, e.g. apm_phase=2 (repeatable)",
    )
    fit.add_argument("--out", required=True, help="FIT.json to write")
    fit.add_argument("--plot", help="PNG of the fitted functions against the data (default: none)")
    fit.set_defaults(handler=run_fit)

    gof = subparsers.add_parser("gof", help="goodness of fit of a parameter set")
    gof.add_argument("--model", required=True, help=model_help)
    gof.add_argument("--params", required=True, help="FIT.json (a 'parameters' map) or CSV")
    gof.add_argument("--data", required=True,
                     help="CSV: frequency_hz (Hz) + stht/dpmi (N s/m)/apm (kg) columns")
    gof.add_argument("--json", action="store_true", help="print JSON (default: a table)")
    gof.set_defaults(handler=run_gof)

    compare = subparsers.add_parser("compare", help="the Table 3.5 model comparison")
    compare.add_argument("--direction", required=True, choices=("vertical", "fore-and-aft"),
                         help="which Table 3.5 row block to reproduce")
    compare.add_argument("--starts", type=int, default=8,
                         help="starts of the fresh joint fit (default 8)")
    compare.add_argument("--seed", type=int, default=0,
                         help="seed of the joint fit's start points (default 0)")
    compare.add_argument("--json", action="store_true", help="print JSON (default: a table)")
    compare.set_defaults(handler=run_compare)

    models = subparsers.add_parser("models", help="list the model library")
    models.set_defaults(handler=run_models)


def _weights(items: list[str]) -> dict[str, float]:
    weights = {}
    for item in items:
        key, _, value = item.partition("=")
        if key not in GOF_KEYS:
            raise InputError(f"--weight {item!r}: key must be one of {', '.join(GOF_KEYS)}")
        try:
            weights[key] = float(value)
        except ValueError:
            raise InputError(f"--weight {item!r}: weight is not a number") from None
    return weights


def _bounds(path: str, spec) -> dict:
    bounds = read_bounds_csv(path)
    unknown = [n for n in bounds if n not in spec.parameter_names]
    if unknown:
        raise InputError(f"{path}: parameter(s) {', '.join(unknown)} not in model {spec.name}")
    missing = [n for n in spec.parameter_names if n not in bounds]
    if missing:
        raise InputError(f"{path}: no bounds for parameter(s) {', '.join(missing)}")
    return bounds


def run_fit(args: argparse.Namespace) -> int:
    """``activeseat fit``: validate everything, fit, then write FIT.json (and the plot)."""
    from fitting.fit_plots import response_plot_png

    spec = load_model(args.model)
    data = read_response_csv(args.data)
    bounds = _bounds(args.bounds, spec) if args.bounds else None
    if args.plot and not args.plot.lower().endswith(".png"):
        raise InputError(f"--plot {args.plot}: must be a .png file")
    result = fit_model(
        spec, data, bounds=bounds, mode=args.mode, objective=args.objective,
        starts=args.starts, seed=args.seed, weights=_weights(args.weight),
    )
    payload = result.to_json(args.data, sha256_of_file(args.data))
    png = None
    if args.plot:
        title = f"{spec.name} {args.mode}/{args.objective}: mean GOF {100 * result.mean_gof:.1f} %"
        png = response_plot_png(spec, {"fit": result.parameters}, data, title=title)
    atomic_write_json(args.out, payload)
    if png is not None:
        atomic_write_bytes(args.plot, png)
    print(_gof_line(result.gof) + f"  mean {100 * result.mean_gof:.1f} %")
    if result.flags:
        print("flags: " + ", ".join(f"{n} {'/'.join(f)}" for n, f in result.flags.items()))
    print(f"solver: {result.solver['status']}, {result.solver['wall_s']} s -> {args.out}")
    return 0


def _gof_line(table: dict) -> str:
    return "  ".join(
        f"{k} {100 * v:.1f} %" if v is not None else f"{k} -" for k, v in table.items()
    )


def run_gof(args: argparse.Namespace) -> int:
    """``activeseat gof``: GOF of a parameter set on a dataset."""
    spec = load_model(args.model)
    data = read_response_csv(args.data)
    parameters = read_parameter_values(args.params)
    check_parameters(spec, parameters, args.params)
    table = gof_table(spec, {n: parameters[n] for n in spec.parameter_names}, data)
    if args.json:
        print(json.dumps({"model": spec.name, "gof": table, "mean_gof": mean_gof(table)}))
    else:
        print(f"{spec.name} on {Path(args.data).name}: {_gof_line(table)}")
        print(f"mean GOF {100 * mean_gof(table):.1f} %")
    return 0


def run_compare(args: argparse.Namespace) -> int:
    """``activeseat compare``: Table 3.5 for one direction, ours beside the thesis's."""
    if args.starts < 1:
        raise InputError("--starts must be at least 1")
    comparison = compare_models(args.direction, starts=args.starts, seed=args.seed)
    if args.json:
        print(json.dumps(comparison))
    else:
        print(format_table(comparison))
    return 0


def run_models(args: argparse.Namespace) -> int:
    """``activeseat models``: the library."""
    for name in library():
        spec = load_model(name)
        print(
            f"{name:22s} {spec.direction:13s} {len(spec.bodies)} DOF  "
            f"{len(spec.parameter_names):2d} parameters  {spec.description}"
        )
    return 0
