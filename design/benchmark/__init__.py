"""The controller benchmark: harness (:mod:`.harness`), off-line identification
(:mod:`.identification`), the run record (:mod:`.record`), the terminal table (:mod:`.table`)
and the plots (:mod:`.plots`, imported on demand: it loads matplotlib)."""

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

__all__ = ["RunData", "check_controller", "controller_names", "controllers_for", "design_for",
           "format_table", "resolve_scenario", "run", "run_suite", "scenario_paths",
           "scenario_plant", "simulate_run", "suite_names", "uncontrolled", "with_realism"]
