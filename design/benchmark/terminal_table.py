"""The benchmark's terminal table: one line per run."""

from __future__ import annotations

import pandas as pd

NO_LIMIT_DB = 150.0


def format_bound(value_db: float) -> str:
    """A bound for a table: above ``NO_LIMIT_DB`` (a tone through a linear plant, cancellable
    completely) it reads ``>150``."""
    return f">{NO_LIMIT_DB:.0f}" if value_db > NO_LIMIT_DB else f"{value_db:.1f}"


def format_table(records: list[dict]) -> str:
    """Terminal table: attenuation at the error sensor per target beside the optimum of a
    causal linear feedforward filter (``bound_db``), settling, command peak, saturation."""
    rows = []
    for r in records:
        att = r["attenuation_db"][r["error_sensor"]]
        bound = r.get("bound_db", {}).get(r["error_sensor"], {})
        rows.append({
            "scenario": r["scenario"], "controller": r["controller"],
            "error": r["error_sensor"],
            "attenuation_db": " ".join(f"{f}:{v:.1f}" for f, v in att.items()),
            "bound_db": " ".join(f"{f}:{format_bound(bound[f])}" for f in att if f in bound)
            or "-",
            "settling_s": "-" if r["settling_s"] is None else f"{r['settling_s']:.1f}",
            "adaptation_s": "-" if r.get("adaptation_s") is None else f"{r['adaptation_s']:.1f}",
            "command_peak": f"{r['command_peak']:.1f}",
            "saturated": f"{r['saturated_fraction']:.3f}",
            "watchdog": r["watchdog_events"],
            "wall_s": f"{r['wall_s']:.2f}",
        })
    return pd.DataFrame(rows).to_string(index=False)
