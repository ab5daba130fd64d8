"""Plots of identified paths, as PNG bytes."""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy import signal

from sysid.paths import PathModel


def path_bode_png(model: PathModel, title: str | None = None) -> bytes:
    """Magnitude and unwrapped phase of a path's FIR taps, 0.5-100 Hz (or up to Nyquist).

    Parameters
    ----------
    model : PathModel
        The identified path.
    title : str or None, optional
        Figure title; None: method, input -> output and the held-out fit (%).

    Returns
    -------
    bytes
        The PNG image.
    """
    f = np.linspace(0.5, min(100.0, model.fs_hz / 2), 400)
    _, h = signal.freqz(model.taps, 1, worN=f, fs=model.fs_hz)
    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    ax[0].semilogy(f, np.abs(h))
    ax[0].set_ylabel(f"|{model.input} -> {model.output}|")
    ax[1].plot(f, np.degrees(np.unwrap(np.angle(h))))
    ax[1].set_ylabel("phase (deg)")
    ax[1].set_xlabel("frequency (Hz)")
    fig.suptitle(title or f"{model.method}: {model.input} -> {model.output} "
                          f"(held-out fit {model.fit_percent:.1f} %)")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buffer.getvalue()
