"""Sweep scaling: the shipped population sweep on an embedded cluster of 2 workers against 1.

The sweep: ``datasets/sweeps/population-drift.toml`` (128 cases: fxlms and lqg on
rig-single-6hz-sp1, 40 s at 1 kHz, at 64 Latin-hypercube points of occupant mass, upper-torso
stiffness, secondary-path drift and tone), so that every point identifies its own plant, and
its two controllers share that identification, the uncontrolled run and the bound (one task
runs both: :func:`design.sweep.engine.group_cases`). Each run writes its rows to a fresh
folder. Times are from the first task submitted to the last row written (the cluster start is
not counted; the workers' first case, which loads the numba cache, is).

``cases_per_core_hour`` = 3600 x cases / summed task time of the 1-worker run (each case's own
wall time inside its task, summed: what one core does in an hour, scheduling not counted);
``cases_per_core_hour_2w`` the same from the 2-worker run. Scheduling overhead = (worker
threads x wall time - summed task time) / summed task time: the share of the workers' time
not spent inside a case (scheduling, transfers, the client writing rows, the idle tail).
``case_time_ratio_2v1`` is the summed task time on 2 workers over that on 1: above 1 when a
case itself ran slower with both cores busy (other load on the machine, memory bandwidth). The
2-core machine is shared, so every number is what was measured at the time, not a bound.
Last line: ``speedup_2v1=... cases_per_core_hour=... cases_per_core_hour_2w=...
overhead_1w=... overhead_2w=... case_time_ratio_2v1=... cases=...``.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from design.sweep.engine import EngineOptions, run_sweep
from design.sweep.spec import load_sweep

SWEEP = Path(__file__).resolve().parents[1] / "datasets" / "sweeps" / "population-drift.toml"


def main() -> None:
    sweep = load_sweep(SWEEP)
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, 2):
            outcome = run_sweep(sweep, Path(tmp) / f"w{workers}",
                                EngineOptions(workers=workers, progress=False))
            assert outcome.ran == outcome.cases and outcome.failed == 0, outcome
            overhead = (outcome.threads * outcome.wall_s - outcome.task_s) / outcome.task_s
            results[workers] = (outcome.wall_s, outcome.task_s, overhead)
            print(f"{workers} worker(s): {outcome.ran} cases in {outcome.wall_s:.1f} s, summed "
                  f"task time {outcome.task_s:.1f} s ({outcome.task_s / outcome.ran:.3f} s a "
                  f"case), scheduling overhead {100 * overhead:.1f} %")
    cases = outcome.cases
    speedup = results[1][0] / results[2][0]
    per_core_hour = {w: 3600.0 * cases / results[w][1] for w in results}
    # > 1 when a case itself ran slower on 2 workers (cores shared with other work)
    case_time_ratio = results[2][1] / results[1][1]
    print(f"speedup_2v1={speedup:.2f} cases_per_core_hour={per_core_hour[1]:.0f} "
          f"cases_per_core_hour_2w={per_core_hour[2]:.0f} overhead_1w={results[1][2]:.3f} "
          f"overhead_2w={results[2][2]:.3f} case_time_ratio_2v1={case_time_ratio:.2f} "
          f"cases={cases}")


if __name__ == "__main__":
    main()
