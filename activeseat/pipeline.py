"""``activeseat run``: the main job on the shipped data, one stage after another.

1. fitting: joint (mean and dominate) and thesis-mode fits of the thesis's vertical and
   fore-and-aft models to Tables 3.1/3.2, the Table 3.5 comparison, JSON results and plots;
2. identification: white-noise recordings of the rig twin (sysid CSV), S and P identified from
   them (PATH.json, Bode plots);
3. design and export: fxlms, fxlms-online, lqg and ffpi designed on those files (6 Hz), written
   as CONTROLLER.json, C header and .mat, and each exported file loaded back with
   ``Runtime.load`` and run in closed loop against the rig twin;
4. benchmark: the scenario suite for those four and fxlms-broadband (BENCH.json, key plots);
5. the section 7.6 reproduction (on-line identification);
6. the shipped sweep (occupant mass 40-120 kg x fxlms, lqg) on the embedded Dask cluster, and
   the effort-weight sweep with its Pareto fronts of attenuation against electrical power;
7. ``report.html``: every number in it comes from this run.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from activeseat.report import render_report
from activeseat.report_sections import headline_findings, report_sections
from design import benchmark
from design.benchmark.identification import IDENT_DURATION_S
from design.benchmark.run_plots import write_plots
from design.export import design_from_files, export, write_controller
from design.plants.simulation import write_simulated_recording
from design.plants.twin_validation import SEED as VALIDATION_SEED
from design.plants.twin_validation import validation_rows
from design.robustness import robustness_map
from design.runtime import Runtime
from design.scenarios import get_scenario
from fitting.compare import THESIS_MODEL, compare_models, format_table, target_data
from fitting.fit import fit_model
from fitting.fit_plots import response_plot_png
from fitting.models import load_model, thesis_parameters
from seatbase.errors import InputError
from seatbase.files import atomic_write_bytes, atomic_write_json, sha256_of_file
from sysid.identify import identify_path
from sysid.path_plots import path_bode_png
from sysid.paths import save_path
from sysid.reproduce import online_identification, online_identification_plot
from sysid.timeseries import read_recording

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



IDENTIFICATION_SCENARIO = "rig-single-6hz-sp1"
DESIGN_FREQUENCIES_HZ = (6.0,)
SHIPPED_CONTROLLERS = ("fxlms", "fxlms-online", "lqg", "ffpi")
QUICK_SCENARIOS = ("sim-single-6hz", "rig-single-6hz-sp1", "rig-harmonics-4-6-8-12")
PLOTTED_RUNS = (
    ("rig-single-6hz-sp1", "fxlms"),
    ("rig-harmonics-4-6-8-12", "ffpi"),
    ("rig-switching-sp1", "fxlms"),
    ("rig-mass-change", "fxlms-online"),
    ("rig-road", "fxlms-broadband"),
)


def run_identification_stage(out_dir: str | Path, quick: bool = False, seed: int = 0) -> dict:
    """Record white-noise identification data on the rig twin and identify S and P from it.

    S: white actuator force (the plant's ``identification_command_rms``) with the base at
    rest; P: white base acceleration (``identification_base_rms``) with no command; both to
    the seat-pan accelerometer of ``IDENTIFICATION_SCENARIO``, FIR of that scenario's length
    (128 taps, as secondary path 1 on the rig). The recordings are written in the sysid CSV
    format and read back, so this is the path a user's own recordings take.
    """
    t0 = time.perf_counter()
    out = Path(out_dir) / "identification"
    scenario = get_scenario(IDENTIFICATION_SCENARIO)
    plant = benchmark.scenario_plant(scenario)
    n = round((0.5 if quick else 1.0) * IDENT_DURATION_S * plant.fs_hz)
    rng = np.random.default_rng(seed)
    zeros = np.zeros(n)
    force = plant.identification_command_rms * rng.standard_normal(n)
    base = plant.identification_base_rms * rng.standard_normal(n)
    recordings = {
        "secondary": write_simulated_recording(plant, out / "secondary_recording.csv", zeros,
                                               force, seed),
        "primary": write_simulated_recording(plant, out / "primary_recording.csv", base, zeros,
                                             seed + 1),
    }
    inputs = {"secondary": "command", "primary": "base_accel"}
    summary: dict = {"paths": {}, "fit_percent": {}, "plots": {}, "recordings": {}}
    for role, csv_path in recordings.items():
        model = identify_path(read_recording(csv_path), inputs[role], scenario.error_sensor,
                              "fir", taps=scenario.secondary_taps)
        path = out / f"{role}.json"
        save_path(path, model, data_path=str(csv_path))
        summary["paths"][role] = str(path)
        summary["recordings"][role] = str(csv_path)
        summary["fit_percent"][role] = model.fit_percent
        summary["plots"][role] = str(atomic_write_bytes(out / f"{role}_bode.png",
                                                        path_bode_png(model)))
    summary["plant"] = plant.name
    summary["error_sensor"] = scenario.error_sensor
    summary["wall_s"] = round(time.perf_counter() - t0, 2)
    return summary


def write_plant_file(out_dir: Path, identification: dict, command_limit: float) -> Path:
    """The PLANT.toml of the identified S and P (a user's seat as the workbench sees it)."""
    paths = {role: Path(p).resolve() for role, p in identification["paths"].items()}
    text = (f'kind = "identified"\n'
            f'description = "the rig twin as identified from its white-noise recordings"\n'
            f'secondary = "{paths["secondary"]}"\nprimary = "{paths["primary"]}"\n'
            f"command_limit = {command_limit!r}\n")
    return atomic_write_bytes(out_dir / "PLANT.toml", text.encode("utf-8"))


def run_design_stage(out_dir: str | Path, identification: dict, seed: int = 0,
                     quick: bool = False) -> dict:
    """Design the shipped controllers on the identified files, export them, and run each
    exported CONTROLLER.json (``Runtime.load``) twice: on the plant identified from the files
    (the prediction a user gets from their recordings) and on the rig twin itself (what the
    loop then achieves)."""
    t0 = time.perf_counter()
    out = Path(out_dir) / "controllers"
    paths = identification["paths"]
    scenario = get_scenario(IDENTIFICATION_SCENARIO)
    command_limit = benchmark.scenario_plant(scenario).command_limit
    plant_file = write_plant_file(Path(out_dir) / "identification", identification,
                                  float(command_limit))
    on_files = benchmark.resolve_scenario(scenario, str(plant_file))
    summary: dict = {"controllers": {}, "plant_file": str(plant_file)}
    for kind in SHIPPED_CONTROLLERS:
        controller = design_from_files(kind, paths["secondary"], paths["primary"],
                                       frequencies_hz=list(DESIGN_FREQUENCIES_HZ),
                                       command_limit=float(command_limit))
        files = {"json": write_controller(out / f"{kind}.json", controller)}
        files["c-header"] = export(controller, "c-header", out / f"{kind}.h")
        files["mat"] = export(controller, "mat", out / f"{kind}.mat")
        shipped = Runtime.load(files["json"]).controller
        record = benchmark.simulate_run(scenario, kind, seed, controller=shipped).record
        predicted = benchmark.simulate_run(on_files, kind, seed, controller=shipped).record
        summary["controllers"][kind] = {
            "files": {k: str(v) for k, v in files.items()},
            "closed_loop": record,
            "predicted": predicted,
            "phase_uncertainty": shipped.config["design"]["secondary_phase_uncertainty"],
        }
    summary["robustness"] = run_robustness(Path(out_dir), out / "fxlms.json", plant_file,
                                           quick=quick, seed=seed)
    summary["wall_s"] = round(time.perf_counter() - t0, 2)
    return summary


def run_robustness(out_dir: Path, controller_file: Path, plant_file: Path, quick: bool,
                   seed: int) -> dict:
    """Robustness map of the exported fxlms on the plant identified from the files: gain
    errors -6..6 dB (0 only with ``quick``) by phase errors -150..150 deg of the true S."""
    from design.robustness import map_document, robustness_png, write_map_json

    gains = (0.0,) if quick else (-6.0, -3.0, 0.0, 3.0, 6.0)
    phases = tuple(float(p) for p in range(-150, 151, 30 if quick else 10))
    result = robustness_map(controller_file, str(plant_file), IDENTIFICATION_SCENARIO, gains,
                            phases, seed=seed)
    folder = out_dir / "robustness"
    path = write_map_json(folder / "ROBUST.json", result)
    plot = atomic_write_bytes(folder / "ROBUST.png", robustness_png(result))
    return {"path": str(path), "plot": str(plot), "stability_edge": result.stability_edge,
            "textbook": map_document(result)["textbook"], "points": len(result.points),
            "wall_s": result.wall_s}


def run_benchmark_stage(out_dir: str | Path, quick: bool = False, seed: int = 0) -> dict:
    """Run the scenario suite for every controller (the shipped four and fxlms-broadband, the
    one meant for broadband input; ``quick``: three scenarios, the shipped four); write
    BENCH.json and key plots."""
    t0 = time.perf_counter()
    out = Path(out_dir) / "benchmark"
    scenarios = QUICK_SCENARIOS if quick else benchmark.suite_names()
    pairs = [(s, c) for s in scenarios
             for c in (SHIPPED_CONTROLLERS if quick
                       else benchmark.controllers_for(benchmark.resolve_scenario(s)))]
    records, plots = [], {}
    with tqdm(pairs, desc="benchmark", unit="run", leave=False) as bar:
        for scenario, controller in bar:
            bar.set_postfix_str(f"{scenario} {controller}")
            data = benchmark.simulate_run(scenario, controller, seed)
            records.append(data.record)
            if (scenario, controller) in PLOTTED_RUNS:
                plots[f"{scenario} {controller}"] = [
                    str(p) for p in write_plots(data, out / "plots")]
    atomic_write_json(out / "BENCH.json", records)
    return {"records": records, "plots": plots, "path": str(out / "BENCH.json"),
            "table": benchmark.format_table(records),
            "wall_s": round(time.perf_counter() - t0, 2)}


SHIPPED_SWEEP = "sweeps/occupant-mass.toml"


def _shipped_sweep(out_dir: str | Path, folder: str, spec_name: str) -> tuple[Path, dict]:
    """Run the shipped sweep ``spec_name`` on the embedded Dask cluster into
    ``out_dir/folder`` (resuming what is there); return the folder and the run's facts."""
    from design.sweep.engine import EngineOptions, run_sweep
    from design.sweep.spec import load_sweep
    from seatbase.shipped import dataset_path

    out = Path(out_dir) / folder
    spec = dataset_path(spec_name)
    outcome = run_sweep(load_sweep(spec), out, EngineOptions(resume=out.exists(),
                                                            progress=False))
    return out, {"run": True, "spec": str(spec), "results": str(out / "results"),
                 "cases": outcome.cases, "failed": outcome.failed}


def run_sweep_stage(out_dir: str | Path, quick: bool = False) -> dict:
    """The shipped sweep (occupant mass 40-120 kg x fxlms, lqg) on the embedded Dask cluster;
    its summary table and plots (``quick``: not run, it starts a cluster of worker processes)."""
    if quick:
        return {"run": False, "reason": "not run with --quick (it starts a Dask cluster)"}
    from design.sweep.summary import sweep_report

    t0 = time.perf_counter()
    out, run = _shipped_sweep(out_dir, "sweep", SHIPPED_SWEEP)
    report = sweep_report(out, out / "plots")
    return {**run, "table": report.table.to_dict(orient="records"),
            "plots": [str(p) for p in report.plots],
            "wall_s": round(time.perf_counter() - t0, 2)}


PARETO_SWEEP = "sweeps/effort-pareto.toml"


def _json_rows(table) -> list[dict]:
    """A DataFrame's rows as dicts with missing values as None (JSON null, not NaN)."""
    return table.astype(object).where(table.notna(), None).to_dict(orient="records")


def run_pareto_stage(out_dir: str | Path, quick: bool = False) -> dict:
    """The effort-weight sweep (fxlms, lqg on the validated twin at 6 Hz, Dask) and its Pareto
    fronts of attenuation against electrical power (about 25 s; ``quick``: not run)."""
    if quick:
        return {"run": False, "reason": "not run with --quick (it starts a Dask cluster)"}
    from design.sweep.pareto import pareto_report

    t0 = time.perf_counter()
    out, run = _shipped_sweep(out_dir, "pareto", PARETO_SWEEP)
    report = pareto_report(out, out / "plots")
    return {**run, "points": _json_rows(report.points),
            "shares": _json_rows(report.share_table()),
            "plots": [str(p) for p in report.plots],
            "wall_s": round(time.perf_counter() - t0, 2)}


COMFORT_SCENARIO = "rig-road-iso8608"
COMFORT_CONTROLLERS = (("lqg", "effort_weight", "EFFORT_GRID"),
                       ("fxlms-broadband", "leakage", "LEAKAGE_GRID"))


def run_comfort_stage(out_dir: str | Path, quick: bool = False, seed: int = 0) -> dict:
    """The Wk-weighted designs against the raw-error ones on the ISO 8608 road, at equal
    command power (:func:`design.benchmark.comfort_gain.equal_power_comparison`; ``quick``: not
    run)."""
    if quick:
        return {"run": False, "reason": "not run with --quick"}
    from design.benchmark import comfort_gain

    t0 = time.perf_counter()
    results = [comfort_gain.equal_power_comparison(COMFORT_SCENARIO, kind, seed, option=option,
                                                   values=getattr(comfort_gain, grid))
               for kind, option, grid in COMFORT_CONTROLLERS]
    path = atomic_write_json(Path(out_dir) / "comfort" / "COMFORT.json", results)
    return {"run": True, "scenario": COMFORT_SCENARIO, "comparisons": results,
            "path": str(path), "wall_s": round(time.perf_counter() - t0, 2)}


def run_reproduction_stage(out_dir: str | Path, quick: bool = False, seed: int = 0) -> dict:
    """Section 7.6: off-line and on-line identification of the thesis's S(s), LMS vs FBLMS."""
    t0 = time.perf_counter()
    out = Path(out_dir) / "reproduction"
    kwargs = {"duration_s": 50.0} if quick else {}
    result = online_identification(seed=seed, **kwargs)
    atomic_write_json(out / "online_identification.json", result.records)
    plot = atomic_write_bytes(out / "online_identification.png",
                              online_identification_plot(result))
    return {"records": result.records, "plot": str(plot),
            "wall_s": round(time.perf_counter() - t0, 2)}


def run_validation_stage(out_dir: str | Path, quick: bool = False) -> dict:
    """The validated rig twin's held-out validation table (``activeseat calibrate --validate``,
    seed 0: one seed, as the calibration); ``quick`` skips it (about 100 s) and says so."""
    if quick:
        return {"skipped": "not computed in a --quick run (about 100 s); run `activeseat "
                           "calibrate --validate` or the full `activeseat run` for it"}
    t0 = time.perf_counter()
    table = validation_rows()
    path = atomic_write_json(Path(out_dir) / "validation" / "VALIDATION.json", table)
    return {**table, "path": str(path), "seeds": [VALIDATION_SEED],
            "wall_s": round(time.perf_counter() - t0, 2)}


def run_all(out_dir: str | Path, quick: bool = False, seed: int = 0) -> dict:
    """Every stage in order; write ``out_dir/report.html`` and ``out_dir/summary.json``."""
    t0 = time.perf_counter()
    stages = [
        ("fitting", lambda: run_fitting_stage(out_dir, quick=quick)),
        ("identification", lambda: run_identification_stage(out_dir, quick=quick, seed=seed)),
        ("design", lambda: run_design_stage(out_dir, results["identification"], seed=seed,
                                            quick=quick)),
        ("benchmark", lambda: run_benchmark_stage(out_dir, quick=quick, seed=seed)),
        ("comfort", lambda: run_comfort_stage(out_dir, quick=quick, seed=seed)),
        ("reproduction", lambda: run_reproduction_stage(out_dir, quick=quick, seed=seed)),
        ("sweep", lambda: run_sweep_stage(out_dir, quick=quick)),
        ("pareto", lambda: run_pareto_stage(out_dir, quick=quick)),
        ("validation", lambda: run_validation_stage(out_dir, quick=quick)),
    ]
    results: dict = {}
    with tqdm(stages, desc="activeseat run", unit="stage") as bar:
        for name, stage in bar:
            bar.set_postfix_str(name)
            results[name] = stage()
    results["wall_s"] = round(time.perf_counter() - t0, 2)
    results["quick"] = quick
    html = render_report("activeseat: main job on the shipped data", report_sections(results))
    results["report"] = str(atomic_write_bytes(Path(out_dir) / "report.html",
                                               html.encode("utf-8")))
    atomic_write_json(Path(out_dir) / "summary.json", _summary(results))
    return results


def _summary(results: dict) -> dict:
    """The JSON-able headline of a run (file paths, wall times, the benchmark records)."""
    fitting = {k: v for k, v in results["fitting"].items() if k != "tables"}
    return {
        "quick": results["quick"],
        "wall_s": results["wall_s"],
        "fitting": fitting,
        "identification": results["identification"],
        "design": results["design"],
        "benchmark": {k: v for k, v in results["benchmark"].items() if k != "table"},
        "comfort": results["comfort"],
        "reproduction": results["reproduction"],
        "sweep": results["sweep"],
        "pareto": results["pareto"],
        "validation": results["validation"],
        "report": results["report"],
    }


def run(args: argparse.Namespace) -> int:
    """``activeseat run``: every stage in order, results under ``--out``."""
    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise InputError(f"--out: {args.out} exists and is not a folder")
    if args.seed < 0:
        raise InputError(f"--seed: must be >= 0, got {args.seed}")
    results = run_all(args.out, quick=args.quick, seed=args.seed)
    for direction in ("vertical", "fore-and-aft"):
        print(results["fitting"]["tables"][direction])
        print()
    print(results["benchmark"]["table"])
    print()
    for kind, entry in results["design"]["controllers"].items():
        record = entry["closed_loop"]
        attenuation = record["attenuation_db"][record["error_sensor"]]
        tones = ", ".join(f"{f} Hz {v:.1f} dB" for f, v in attenuation.items())
        print(f"exported {kind:13s} -> Runtime.load on {IDENTIFICATION_SCENARIO}: {tones}, "
              f"watchdog events {record['watchdog_events']}")
    print()
    print("The thesis's headline results beside this run's:")
    print(headline_findings(results).to_string(index=False))
    print(f"report: {results['report']}  ({results['wall_s']} s)")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``run`` sub-command."""
    parser = subparsers.add_parser("run", help="the main job on the shipped data")
    parser.add_argument("--quick", action="store_true",
                        help="fewer fit starts, shorter records, three scenarios (a first look)")
    parser.add_argument("--out", default="out", help="output folder (default out/)")
    parser.add_argument("--seed", type=int, default=0, help="seed of every random signal")
    parser.set_defaults(handler=run)
