"""Plots of fitted responses against the data (the thesis's Figures 3.2-3.7), as PNG bytes."""

from __future__ import annotations

import io
from collections.abc import Mapping

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from fitting.data import FUNCTIONS, ResponseData
from fitting.gof import aligned_phase_deg
from fitting.model_response import frequency_response
from fitting.models import ModelSpec

UNITS = {"stht": "STHT (1)", "dpmi": "DPMI (N s/m)", "apm": "APM (kg)"}


def response_plot_png(
    spec: ModelSpec,
    curves: Mapping[str, Mapping[str, float]],
    data: ResponseData,
    title: str = "",
) -> bytes:
    """Magnitude and phase of every function in ``data`` for each labelled parameter set.

    Parameters
    ----------
    spec : ModelSpec
        The body model.
    curves : Mapping[str, Mapping[str, float]]
        Legend label -> parameter set (SI units) to draw.
    data : ResponseData
        The measured curves, drawn as dots; its functions set the columns of the figure.
    title : str, optional
        Figure title.

    Returns
    -------
    bytes
        The PNG image (magnitudes on top, phases in degrees aligned to the data below).
    """
    functions = [f for f in FUNCTIONS if any(k.startswith(f + "_") for k in data.keys)]
    grid = np.linspace(data.frequency_hz[0], data.frequency_hz[-1], 300)
    fig, axes = plt.subplots(2, len(functions), figsize=(4.2 * len(functions), 6), squeeze=False)
    for label, parameters in curves.items():
        response = frequency_response(spec, parameters, grid)
        for col, function in enumerate(functions):
            h = response[function]
            axes[0, col].plot(grid, np.abs(h), label=label)
            key = f"{function}_phase"
            if key in data.curves:
                at_data = frequency_response(spec, parameters, data.frequency_hz)[function]
                shift = aligned_phase_deg(at_data, data.curves[key]) - np.degrees(
                    np.unwrap(np.angle(at_data))
                )
                axes[1, col].plot(grid, np.degrees(np.unwrap(np.angle(h))) + shift[0], label=label)
    for col, function in enumerate(functions):
        for row, part in enumerate(("mag", "phase")):
            key = f"{function}_{part}"
            ax = axes[row, col]
            if key in data.curves:
                ax.plot(data.frequency_hz, data.curves[key], "ko", ms=4, label="data")
            ax.set_xlabel("frequency (Hz)")
            ax.set_ylabel(UNITS[function] if part == "mag" else "phase (deg)")
            ax.grid(True, alpha=0.3)
        axes[0, col].set_title(function.upper())
    axes[0, 0].legend(fontsize=7)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    plt.close(fig)
    return buffer.getvalue()
