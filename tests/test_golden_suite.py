"""The one controller stack against the golden results of the code before it (the main job's
BENCH.json, seed 0: ``tests/golden/suite_records.json``, see ``tests/golden_records.py``).

The whole suite (68 runs) takes minutes, so CI reruns a subset with every controller kind on
every plant of the suite at least once (thesis-sim, rig-twin, rig-twin-pitch; the ganged
single-channel kinds on the 2x2 plant included) and asserts every number of each record equal
to 1e-9 relative (absolute 1e-9 times the record's largest magnitude of that field for values
near 0). ``ACTIVESEAT_GOLDEN_ALL=1`` reruns all 68.
"""

import json
import os

import numpy as np
import pytest

from design import benchmark
from design.controllers import CONTROLLER_KINDS
from tests.golden_records import GOLDEN, numeric_fields

GOLDEN_RUNS = json.loads(GOLDEN.read_text())
SUBSET = (
    [f"sim-single-6hz {c}" for c in ("fxlms", "fxlms-online", "fxlms-broadband", "lqg", "ffpi")]
    + [f"rig-single-6hz-sp1 {c}"
       for c in ("fxlms", "fxlms-online", "fxlms-broadband", "lqg", "ffpi")]
    + [f"rig-bounce-pitch {c}" for c in ("fxlms", "fxlms-mc", "fxlms-mc-online", "lqg-mc")]
    + [f"rig-road-bounce-pitch {c}"
       for c in ("fxlms-broadband", "fxlms-broadband-mc", "lqg", "lqg-mc")]
)
RUNS = sorted(GOLDEN_RUNS) if os.environ.get("ACTIVESEAT_GOLDEN_ALL") else SUBSET
RELATIVE = 1e-9


def mismatches(expected: dict[str, float], got: dict[str, float]) -> list[str]:
    """The fields of ``got`` that differ from ``expected`` by more than 1e-9 relative (floor:
    1e-9 absolute for values of magnitude below 1), or are missing on either side."""
    out = sorted(f"{k}: missing" for k in set(expected) ^ set(got))
    for key in sorted(set(expected) & set(got)):
        a, b = expected[key], got[key]
        if np.isnan(a) and np.isnan(b):
            continue
        if not abs(a - b) <= RELATIVE * max(abs(a), 1.0):
            out.append(f"{key}: golden {a!r}, now {b!r}")
    return out


def test_subset_covers_every_kind_and_plant():
    runs = [r.split(" ") for r in SUBSET]
    assert {c for _, c in runs} == set(CONTROLLER_KINDS)
    plants = {benchmark.scenario_plant(s).name for s, _ in runs}
    assert plants == {benchmark.scenario_plant(r.split(" ")[0]).name for r in GOLDEN_RUNS}


def test_mismatch_detects_a_changed_number():
    assert mismatches({"a": 1.0, "b": 0.0}, {"a": 1.0 + 2e-9, "b": 0.0})
    assert mismatches({"a": 1.0}, {"a": 1.0, "c": 2.0})
    assert not mismatches({"a": 1.0, "b": 1e-12}, {"a": 1.0 + 5e-10, "b": 5e-10})


@pytest.mark.parametrize("run", RUNS)
def test_record_equals_golden(run):
    scenario, controller = run.split(" ")
    record = benchmark.run(scenario, controller, 0)
    assert mismatches(GOLDEN_RUNS[run], numeric_fields(record)) == []
