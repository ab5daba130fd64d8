"""``activeseat run``: the main job on the shipped data, one stage after another.

Stage 1 (fitting): joint (mean and dominate) and thesis-mode fits of the thesis's vertical and
fore-and-aft models to Tables 3.1/3.2, the Table 3.5 comparison, JSON results and plots.
Later stages are added by their issues, each as a ``run_<stage>_stage(out_dir, quick) -> dict``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from fitting.compare import THESIS_MODEL, compare_models, format_table, target_data
from fitting.files import atomic_write_bytes, atomic_write_json, sha256_of_file
from fitting.fit import fit_model
from fitting.models import load_model, thesis_parameters
from fitting.plots import response_plot_png

FIT_RUNS = (
    ("vertical", "joint", "mean"),
    ("vertical", "joint", "dominate"),
    ("vertical", "thesis", "mean"),
    ("fore-and-aft", "joint", "mean"),
    ("fore-and-aft", "thesis", "mean"),
)


def run_fitting_stage(out_dir: str | Path, quick: bool = False) -> dict:
    """Run the fits and the comparison; write ``out_dir/fitting/``; return a summary.

    The summary has ``fits`` ({run name: {path, gof, mean_gof, wall_s}}), ``comparison``
    ({direction: comparison dict}), ``tables`` ({direction: text table}), ``plots`` and
    ``wall_s``.
    """
    t0 = time.perf_counter()
    out = Path(out_dir) / "fitting"
    starts = 2 if quick else 10
    summary: dict = {"fits": {}, "comparison": {}, "tables": {}, "plots": {}}
    joint_mean = {}
    for direction, mode, objective in FIT_RUNS:
        spec = load_model(THESIS_MODEL[direction])
        data = target_data(direction)
        result = fit_model(spec, data, mode=mode, objective=objective, starts=starts, seed=0)
        name = f"{spec.name}-{mode}" + ("" if objective == "mean" else f"-{objective}")
        path = out / f"{name}.json"
        atomic_write_json(path, result.to_json(data.path, sha256_of_file(data.path)))
        summary["fits"][name] = {
            "path": str(path),
            "gof": result.gof,
            "mean_gof": result.mean_gof,
            "wall_s": result.solver["wall_s"],
            "status": result.solver["status"],
        }
        if mode == "joint" and objective == "mean":
            joint_mean[direction] = result
        curves = {"fit": result.parameters}
        published = thesis_parameters(spec.name)
        curves["Table 3.4"] = published
        png = response_plot_png(spec, curves, data, title=f"{name}: {100 * result.mean_gof:.1f} %")
        plot = out / f"{name}.png"
        atomic_write_bytes(plot, png)
        summary["plots"][name] = str(plot)
    for direction in ("vertical", "fore-and-aft"):
        comparison = compare_models(direction, fitted=joint_mean[direction])
        summary["comparison"][direction] = comparison
        summary["tables"][direction] = format_table(comparison)
    atomic_write_json(out / "comparison.json", summary["comparison"])
    summary["wall_s"] = round(time.perf_counter() - t0, 2)
    atomic_write_json(out / "summary.json", {k: v for k, v in summary.items() if k != "tables"})
    return summary


def run(args: argparse.Namespace) -> int:
    """``activeseat run``: every stage in order, results under ``--out``."""
    fitting = run_fitting_stage(args.out, quick=args.quick)
    for direction in ("vertical", "fore-and-aft"):
        print(fitting["tables"][direction])
        print()
    for name, fit in fitting["fits"].items():
        print(f"{name:42s} mean GOF {100 * fit['mean_gof']:5.1f} %  ({fit['wall_s']} s)")
    print(f"fitting stage: {fitting['wall_s']} s -> {Path(args.out) / 'fitting'}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``run`` sub-command."""
    parser = subparsers.add_parser("run", help="the main job on the shipped data")
    parser.add_argument("--quick", action="store_true", help="fewer starts (a fast check)")
    parser.add_argument("--out", default="out", help="output folder (default out/)")
    parser.set_defaults(handler=run)
