"""Sub-commands ``sweep`` (SWEEP.toml -> DIR/results/, summary, plots), ``sweep-plot`` and
``pareto`` (attenuation against electrical power of an effort-weight sweep)."""

from __future__ import annotations

import argparse
from pathlib import Path

from design.sweep.engine import EngineOptions, run_sweep
from design.sweep.pareto import metric_label, pareto_report
from design.sweep.spec import load_sweep
from design.sweep.summary import HEADLINE, format_summary, load_results, map_plot, sweep_report
from seatbase.errors import InputError
from seatbase.files import atomic_write_bytes

EXIT_INTERRUPTED = 130


def _sweep(args: argparse.Namespace) -> int:
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers: must be >= 1, got {args.workers}")
    sweep = load_sweep(args.sweep_toml)
    outcome = run_sweep(sweep, args.out, EngineOptions(
        scheduler=args.scheduler, workers=args.workers, resume=args.resume,
        progress=not args.no_progress))
    print(f"{args.out}: {outcome.ran} case(s) run ({outcome.failed} failed), "
          f"{outcome.skipped} already done, {outcome.cases} in the sweep; "
          f"{outcome.wall_s:.1f} s on {outcome.threads} worker thread(s)")
    if outcome.interrupted:
        print(f"interrupted: {outcome.not_run} case(s) not run; every row written is complete, "
              f"run again with --resume to finish")
        return EXIT_INTERRUPTED
    report = sweep_report(args.out, Path(args.out) / "plots")
    _write_table(report.table, Path(args.out) / "summary.parquet")
    print(format_summary(report.table))
    print("plots: " + ", ".join(str(p) for p in report.plots))
    return 0


def _write_table(table, path: Path) -> None:
    import io

    buf = io.BytesIO()
    table.to_parquet(buf, index=False)
    atomic_write_bytes(path, buf.getvalue())


def _sweep_plot(args: argparse.Namespace) -> int:
    frame, manifest = load_results(args.dir)
    factors = manifest["factor_columns"]
    if (args.x is None) != (args.y is None):
        raise InputError("--x and --y: give both (a map over two factors) or neither")
    if args.x is None:
        report = sweep_report(args.dir, Path(args.dir) / "plots")
        print(format_summary(report.table))
        print("plots: " + ", ".join(str(p) for p in report.plots))
        return 0
    for option, name in (("--x", args.x), ("--y", args.y)):
        if name not in factors:
            raise InputError(f"{option}: {name!r} is not a factor of the sweep (factors: "
                             f"{', '.join(factors) or 'none'})")
    if args.x == args.y:
        raise InputError("--x and --y: give two different factors")
    out = args.out or Path(args.dir) / "plots" / f"map_{args.x}_{args.y}.png"
    print(f"wrote {map_plot(frame, args.x, args.y, out, args.metric)}")
    return 0


def _pareto(args: argparse.Namespace) -> int:
    if not 0.0 < args.fraction <= 1.0:
        raise InputError(f"--fraction: must be in (0, 1], got {args.fraction}")
    report = pareto_report(args.dir, Path(args.dir) / "plots", args.fraction)
    shown = report.points.copy()
    print(shown.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    for share in report.shares:
        where = "power above idle" if share.power.startswith("control") else "total power"
        head = (f"{share.controller}, {metric_label(share.metric)}: at {share.fraction:g} x "
                f"the {where} of the "
                f"unweighted design (weight {share.unweighted_weight:g}, "
                f"{share.unweighted_power_w:.3g} W, {share.unweighted_value:.1f} dB)")
        if share.value is None:
            print(f"{head}: not reached ({share.reason})")
        else:
            print(f"{head}: {share.value:.1f} dB, {100 * share.share:.0f} % of it")
    print("plots: " + ", ".join(str(p) for p in report.plots))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``sweep`` and ``sweep-plot`` to the ``activeseat`` parser."""
    p = subparsers.add_parser("sweep", help="run a sweep of closed-loop cases on Dask")
    p.add_argument("sweep_toml", help="SWEEP.toml: base case and factors")
    p.add_argument("--out", required=True, help="sweep folder (results/, plots/, summary)")
    p.add_argument("--scheduler", help="address of a running Dask scheduler, e.g. "
                   "tcp://HOST:8786 (default: an embedded local cluster)")
    p.add_argument("--workers", type=int, help="worker processes of the embedded cluster "
                   "(default: one a core)")
    p.add_argument("--resume", action="store_true", help="run only the cases without a row")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(handler=_sweep)
    q = subparsers.add_parser("sweep-plot", help="summary and plots of a sweep folder")
    q.add_argument("dir", help="sweep folder")
    q.add_argument("--x", help="factor on the horizontal axis of a map")
    q.add_argument("--y", help="factor on the vertical axis of a map")
    q.add_argument("--metric", default=HEADLINE, help="column to map (default: attenuation at "
                   "the error sensor, worst tone, dB)")
    q.add_argument("--out", help="PNG to write (default DIR/plots/map_X_Y.png)")
    q.set_defaults(handler=_sweep_plot)
    r = subparsers.add_parser("pareto", help="Pareto fronts of attenuation against electrical "
                              "power of an effort-weight sweep folder")
    r.add_argument("dir", help="sweep folder of an effort_weight sweep (e.g. of "
                   "datasets/sweeps/effort-pareto.toml)")
    r.add_argument("--fraction", type=float, default=0.5, help="read each front at this "
                   "fraction of the unweighted design's power (default 0.5)")
    r.set_defaults(handler=_pareto)
