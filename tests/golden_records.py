"""The golden results of the benchmark suite: the numeric fields of every record.

``python tests/golden_records.py BENCH.json`` writes ``tests/golden/suite_records.json`` from a
BENCH.json of the main job (all scenarios x all controllers, seed 0): per run
(``"<scenario> <controller>"``), every number of the record by its path (``a.b.0``), the run's
wall time left out. :func:`numeric_fields` flattens a record the same way for the comparison.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

GOLDEN = Path(__file__).resolve().parent / "golden" / "suite_records.json"
SKIPPED = frozenset({"wall_s"})


def numeric_fields(value, prefix: str = "") -> dict[str, float]:
    """Every int or float leaf of ``value`` (dicts, lists) by its dotted path; bools, strings,
    None and the wall time left out."""
    out: dict[str, float] = {}
    if isinstance(value, dict):
        items = ((str(k), v) for k, v in value.items() if k not in SKIPPED)
    elif isinstance(value, list | tuple):
        items = ((str(i), v) for i, v in enumerate(value))
    else:
        if isinstance(value, int | float) and not isinstance(value, bool):
            out[prefix] = float(value)
        return out
    for key, item in items:
        out.update(numeric_fields(item, f"{prefix}.{key}" if prefix else key))
    return out


def golden_document(records: list[dict]) -> dict:
    """``{"<scenario> <controller>": {path: number}}`` of a suite's records (seed 0)."""
    return {f"{r['scenario']} {r['controller']}": numeric_fields(r) for r in records}


if __name__ == "__main__":
    runs = json.loads(Path(sys.argv[1]).read_text())
    GOLDEN.write_text(json.dumps(golden_document(runs), indent=0, sort_keys=True) + "\n")
