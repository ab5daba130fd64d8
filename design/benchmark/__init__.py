"""The controller benchmark: the resolved case (:mod:`.benchmark_case`), the harness
(:mod:`.harness`), off-line identification (:mod:`.identification`), the bound (:mod:`.bound`),
the run record (:mod:`.record`), the terminal table (:mod:`.terminal_table`) and the plots
(:mod:`.run_plots`, imported on demand: it loads matplotlib)."""

from design.benchmark.benchmark_case import BenchmarkCase, make_case
from design.benchmark.harness import (
    RunData,
    check_controller,
    controller_names,
    controllers_for,
    design_for,
    resolve_scenario,
    run,
    run_suite,
    scenario_paths,
    scenario_plant,
    simulate_run,
    suite_names,
    uncontrolled,
    with_realism,
)
from design.benchmark.terminal_table import format_table

__all__ = ["BenchmarkCase", "RunData", "check_controller", "controller_names", "controllers_for",
           "design_for", "format_table", "make_case", "resolve_scenario", "run", "run_suite",
           "scenario_paths", "scenario_plant", "simulate_run", "suite_names", "uncontrolled",
           "with_realism"]
