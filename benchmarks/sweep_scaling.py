"""Sweep scaling: a 200-case sweep on an embedded cluster of 2 workers against 1 worker.

The sweep: fxlms on rig-single-6hz-sp1 (40 s at 1 kHz) for 200 occupant masses of a seeded
Latin hypercube over 45-100 kg, so that every case identifies its own plant, designs and runs
the closed loop (about 0.3-0.5 s a case; no case reuses another's cached identification).
Each run writes its rows to a fresh folder. Times are from the first task submitted to the last
row written (the cluster start is not counted; the workers' first case, which loads the numba
cache, is). Scheduling overhead = (worker threads x wall time - summed task time) / summed task
time: the share of the workers' time not spent inside a case (scheduling, transfers, the
client writing rows, the idle tail). The 2-core machine is shared, so both numbers are what
was measured at the time, not a bound.
``case_time_ratio_2v1`` is the summed task time on 2 workers over that on 1: above 1 when a
case itself ran slower with both cores busy (other load on the machine, memory bandwidth).
Last line: ``speedup_2v1=... overhead_1w=... overhead_2w=... case_time_ratio_2v1=... cases=...``.
"""

from __future__ import annotations

import tempfile
import tomllib
from pathlib import Path

from design.sweep.engine import EngineOptions, run_sweep
from design.sweep.spec import parse_sweep

SWEEP = """
scenario = "rig-single-6hz-sp1"
controllers = ["fxlms"]
design = "latin-hypercube"
samples = 200
seed = 12
[factors]
occupant_mass_kg = { range = [45.0, 100.0] }
"""


def main() -> None:
    sweep = parse_sweep(tomllib.loads(SWEEP), Path("sweep_scaling.toml"), SWEEP)
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, 2):
            outcome = run_sweep(sweep, Path(tmp) / f"w{workers}",
                                EngineOptions(workers=workers, progress=False))
            assert outcome.ran == outcome.cases == 200 and outcome.failed == 0, outcome
            overhead = (outcome.threads * outcome.wall_s - outcome.task_s) / outcome.task_s
            results[workers] = (outcome.wall_s, outcome.task_s, overhead)
            print(f"{workers} worker(s): {outcome.ran} cases in {outcome.wall_s:.1f} s, summed "
                  f"task time {outcome.task_s:.1f} s ({outcome.task_s / outcome.ran:.3f} s a "
                  f"case), scheduling overhead {100 * overhead:.1f} %")
    speedup = results[1][0] / results[2][0]
    # > 1 when a case itself ran slower on 2 workers (cores shared with other work)
    case_time_ratio = results[2][1] / results[1][1]
    print(f"speedup_2v1={speedup:.2f} overhead_1w={results[1][2]:.3f} "
          f"overhead_2w={results[2][2]:.3f} case_time_ratio_2v1={case_time_ratio:.2f} cases=200")


if __name__ == "__main__":
    main()
