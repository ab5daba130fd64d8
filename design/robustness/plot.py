"""The plot of a robustness map: attenuation over phase and gain error, diverged points marked."""

from __future__ import annotations

import io
import math
import os
from pathlib import Path

import numpy as np

from design.benchmark.record import frequency_key
from design.robustness.map import RobustnessMap, _wrap_deg
from seatbase.files import atomic_write_bytes


def robustness_png(result: RobustnessMap) -> bytes:
    """The map as a PNG, two panels over phase error (x) and gain error (y): the error
    sensor's tone attenuation at the target (as in BENCH.json) and its r.m.s. attenuation
    (which sees a residual that has moved off the target), diverged points marked, the
    +-90 deg lines drawn (dashed: +-90 deg of total phase error, where the model's own phase
    error is known)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.colors
    import matplotlib.pyplot as plt

    sensor = result.scenario["error_sensor"]
    key = frequency_key(result.target_hz)
    gains, phases = result.gains_db, result.phases_deg
    panels = ((f"tone attenuation at {key} Hz, {sensor} (dB)",
               lambda p: p.attenuation_db.get(sensor, {}).get(key)),
              (f"r.m.s. attenuation, {sensor} (dB)", lambda p: p.rms_attenuation_db))
    fig, axes = plt.subplots(2, 1, figsize=(8, 6.4), sharex=True)
    bad = [p for p in result.points if p.diverged]
    for ax, (label, value_of) in zip(axes, panels, strict=True):
        grid = np.full((len(gains), len(phases)), np.nan)
        for p in result.points:
            value = value_of(p)
            if value is not None and math.isfinite(value):
                grid[gains.index(p.gain_error_db), phases.index(p.phase_error_deg)] = value
        finite = grid[np.isfinite(grid)]
        lo = min(float(np.min(finite)) if finite.size else -1.0, -1.0)
        hi = max(float(np.max(finite)) if finite.size else 1.0, 1.0)
        mesh = ax.pcolormesh(phases, gains, grid, shading="nearest", cmap="RdYlGn",
                             norm=matplotlib.colors.TwoSlopeNorm(0.0, lo, hi))
        fig.colorbar(mesh, ax=ax, label=label)
        ax.scatter([p.phase_error_deg for p in bad], [p.gain_error_db for p in bad],
                   marker="x", color="black", s=22, label="diverged")
        for x in (-90.0, 90.0):
            ax.axvline(x, color="black", lw=1.0)
            if result.model_phase_error_deg is not None:
                ax.axvline(_wrap_deg(x - result.model_phase_error_deg), color="black",
                           lw=1.0, ls="--")
        ax.set_ylabel("gain error (dB)")
        if bad:
            ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("phase error of the true S at the target (deg, nominal)"
                        + ("; dashed: +-90 deg total" if result.model_phase_error_deg
                           is not None else ""))
    axes[0].set_title(f"{result.controller['kind']} on {result.plant['name']}, "
                      f"{result.scenario['name']}, {result.target_hz:g} Hz, "
                      f"{result.scenario['duration_s']:g} s runs", fontsize=9)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    plt.close(fig)
    return buffer.getvalue()


def write_map_png(path: str | os.PathLike, result: RobustnessMap) -> Path:
    """Write the map's PNG (:func:`robustness_png`) atomically."""
    return atomic_write_bytes(path, robustness_png(result))
