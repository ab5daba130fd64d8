"""Chapter 8 plots of one benchmark run (spectra, spectrogram, tap-weight trajectories)."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib
import numpy as np
import scipy.signal

from seatbase.files import atomic_write_bytes

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def write_plots(data, folder) -> list:
    """Chapter 8 plots of one run: spectra before/after per sensor, a spectrogram of the error
    sensor for multi-segment runs, tap-weight trajectories. ``data`` is a
    :class:`design.benchmark.RunData`; returns the written paths."""
    out_dir = Path(folder)
    stem = f"{data.scenario.name}_{data.record['controller']}"
    written = []

    def save(fig, name):
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=90)
        plt.close(fig)
        written.append(atomic_write_bytes(out_dir / f"{stem}_{name}.png", buf.getvalue()))

    fs = data.fs_hz
    nwin = int(data.scenario.evaluate_s * fs)
    fig, axes = plt.subplots(len(data.sensor_names), 1, figsize=(7, 2.2 * len(data.sensor_names)),
                             squeeze=False)
    for c, sensor in enumerate(data.sensor_names):
        f, p_off = scipy.signal.welch(data.off[-nwin:, c], fs=fs, nperseg=min(nwin, 8192))
        _, p_on = scipy.signal.welch(data.on[-nwin:, c], fs=fs, nperseg=min(nwin, 8192))
        ax = axes[c, 0]
        ax.semilogy(f, p_off, label="before (uncontrolled)")
        ax.semilogy(f, p_on, label="after")
        ax.set_xlim(0, 30)
        ax.set_ylabel(f"{sensor}\nPSD")
        ax.legend(fontsize=7)
    axes[-1, 0].set_xlabel("frequency (Hz)")
    save(fig, "spectra")
    if len(data.scenario.segments) > 1:
        err = data.sensor_names.index(data.scenario.error_sensor)
        fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
        for ax, x, title in ((axes[0], data.off, "original"), (axes[1], data.on, "controlled")):
            f, t, sxx = scipy.signal.spectrogram(x[:, err], fs=fs, nperseg=2048, noverlap=1024)
            ax.pcolormesh(t, f, 10 * np.log10(sxx + 1e-12), shading="auto")
            ax.set_ylim(0, 30)
            ax.set_title(f"{data.scenario.error_sensor}: {title}")
            ax.set_ylabel("Hz")
        axes[-1].set_xlabel("time (s)")
        save(fig, "spectrogram")
    if data.trace.size:
        fig, ax = plt.subplots(figsize=(7, 3))
        t = np.arange(data.trace.shape[0]) * data.trace_every / fs
        ax.plot(t, data.trace, lw=0.7)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("weights")
        save(fig, "weights")
    return written
