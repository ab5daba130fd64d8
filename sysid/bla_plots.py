"""Plot of a best linear approximation (``sysid.bla``): the BLA, its noise std and its
nonlinear std per output, its phase, and the output on the excited and detection lines."""

from __future__ import annotations

import numpy as np

from sysid.bla import BlaResult

MARKERS = {"even": "s", "odd": "^"}


def bla_plot_png(result: BlaResult, names: list[str], title: str) -> bytes:
    """Three panels, per output (colour): |BLA| (line), noise std (dashed), nonlinear std
    (dots), output unit per input unit; the BLA's phase (deg); the output power on the
    excited lines and on the even and odd detection lines with the noise level (dB, output
    unit^2 on the DFT scale)."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = result.frequency_hz
    tiny = np.finfo(float).tiny
    fig, ax = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    for o, name in enumerate(names):
        color = f"C{o}"
        ax[0].semilogy(f, np.abs(result.bla[o]), "-", lw=1.2, color=color, label=f"{name} BLA")
        ax[0].semilogy(f, np.sqrt(result.noise_variance[o]), "--", lw=1, color=color,
                       label=f"{name} noise std")
        ax[0].semilogy(f, np.maximum(np.sqrt(result.nonlinear_variance[o]), tiny), ".", ms=4,
                       color=color, label=f"{name} nonlinear std")
        ax[1].plot(f, np.degrees(np.angle(result.bla[o])), "-", lw=1, color=color)
        ax[2].plot(f, 10 * np.log10(result.excited_power[o]), "o", ms=3, color=color,
                   label=f"{name} excited")
        for lines in result.detection:
            ax[2].plot(lines.frequency_hz, 10 * np.log10(np.maximum(lines.power[o], tiny)),
                       MARKERS[lines.kind], ms=3, mfc="none", color=color,
                       label=f"{name} {lines.kind} detection")
            ax[2].plot(lines.frequency_hz, 10 * np.log10(lines.noise[o]), "_", ms=5,
                       color="0.4")
    bottom = max(ax[0].get_ylim()[0], 1e-6 * np.max(np.abs(result.bla)))
    ax[0].set_ylim(bottom=bottom)
    ax[0].set_ylabel("|BLA|, std")
    ax[0].legend(fontsize=7, ncol=3)
    ax[1].set_ylabel("phase (deg)")
    ax[2].set_ylabel("output power (dB)")
    ax[2].legend(fontsize=7, ncol=3)
    d = result.design
    ax[2].set_xlabel(f"frequency (Hz); {d.realisations} realisations x {result.periods_used}"
                     f" periods of {d.period_s:g} s ({d.grid} grid); grey: noise level")
    fig.suptitle(title, fontsize=10)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buffer.getvalue()
