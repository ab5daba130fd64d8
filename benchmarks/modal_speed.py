"""Time of a modal fit of 60 000 samples x 3 outputs against a 30 s budget.

The record: eight modes with 0.5-2 % damping in 2-15 Hz (``tests/sysid_synthetic.py``), a
2-15 Hz random-phase multisine at 400 Hz, 8 periods of 18.75 s, 5 % output noise, three
outputs. Timed: ``sysid.identify.identify_path(..., "modal")`` as the ``identify`` command
runs it (period detection, periodic FRF, LSCF stabilisation diagram, CasADi refinement,
taps and validation), best of ``--repeats`` runs. The last line is key=value pairs:
``seconds``, ``budget_ratio`` (seconds / 30 s, below 1 meets the goal), and the largest
frequency and damping errors of the identified modes (relative).

Usage: python benchmarks/modal_speed.py [--repeats N]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from sysid_synthetic import eight_modes, multisine_record

from sysid.identify import identify_path
from sysid.timeseries import Recording

FS_HZ = 400.0
BUDGET_S = 30.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="timed runs (default 3)")
    args = parser.parse_args()
    structure = eight_modes(FS_HZ)
    u, y = multisine_record(structure, 18.75, 8, noise=0.05)
    channels = {"force": u, "acc1": y[0], "acc2": y[1], "acc3": y[2]}
    rec = Recording(np.arange(u.size) / FS_HZ, FS_HZ, channels, {}, "benchmark")
    times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        path = identify_path(rec, "force", "acc1,acc2,acc3", "modal")
        times.append(time.perf_counter() - t0)
    f = np.array(path.modes["frequency_hz"])
    z = np.array(path.modes["damping"])
    if f.size != structure.frequency_hz.size:
        raise SystemExit(f"found {f.size} modes, the structure has {structure.frequency_hz.size}")
    best = min(times)
    print(f"samples={u.size} outputs=3 modes_found={f.size} runs={args.repeats}")
    print(f"seconds={best:.2f} budget_ratio={best / BUDGET_S:.3f}"
          f" max_frequency_error={np.max(np.abs(f / structure.frequency_hz - 1)):.2e}"
          f" max_damping_error={np.max(np.abs(z / structure.damping - 1)):.2e}")


if __name__ == "__main__":
    main()
