"""One entry point for path identification from a recording, shared by the CLI and the pipeline.

The first 70 % of the record identifies the path; the last 30 % is held out for the fit
percentage (``sysid.fir.fit_percent``: 100 (1 - ||y - y_hat|| / ||y - mean y||)).
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from fitting.errors import InputError
from sysid import adaptive, fir, modal
from sysid.paths import PathModel
from sysid.timeseries import Recording

METHODS = ("fir", "fir-regularized", "modal", "lms", "fblms")
DEFAULT_TAPS = 256
IDENTIFICATION_FRACTION = 0.7


def identify_path(
    recording: Recording,
    input_channel: str,
    output_channel: str,
    method: str,
    taps: int | None = None,
    modes: int = 2,
    step: float | None = None,
) -> PathModel:
    """Identify the path ``input_channel`` -> ``output_channel`` of a recording.

    Parameters
    ----------
    recording : Recording
        The measured time series (``sysid.timeseries.read_recording``).
    input_channel, output_channel : str
        Channel names, e.g. ``"command"`` and ``"seat_pan"``.
    method : str
        One of ``fir``, ``fir-regularized`` (TC kernel), ``modal`` (CasADi), ``lms``, ``fblms``.
    taps : int, optional
        FIR length (default 256; modal: from the fitted decay).
    modes : int
        Number of second-order modes of the modal model.
    step : float, optional
        lms: normalised step mu_bar (default 0.05); fblms: mu0 (default 0.1).

    Returns
    -------
    PathModel
        With the discrete FIR taps in every case and the held-out fit percentage.
    """
    if method not in METHODS:
        raise InputError(f"--method: unknown method {method!r} (one of {', '.join(METHODS)})")
    u, y = recording.channel(input_channel), recording.channel(output_channel)
    if taps is not None and taps < 1:
        raise InputError(f"--taps must be at least 1, got {taps}")
    if method != "modal":
        taps = taps or DEFAULT_TAPS
        if u.size < 2 * taps:
            raise InputError(
                f"{recording.path}: {u.size} samples, fewer than 2 x --taps ({2 * taps})"
            )
    mode_table = None
    delay_s = 0.0
    kind = "fir"
    split = round(IDENTIFICATION_FRACTION * u.size)
    if method in ("fir", "fir-regularized"):
        w = fir.identify_fir(u[:split], y[:split], taps, method == "fir-regularized")
    elif method == "lms":
        w = adaptive.lms_identify(u[:split], y[:split], taps, step or 0.05).taps
    elif method == "fblms":
        w = adaptive.fblms_identify(u[:split], y[:split], taps, step or 0.1).taps
    else:
        result = modal.identify_modal(u, y, recording.fs_hz, modes, n_taps=taps)
        w, kind, delay_s = result.taps, "modal", result.delay_s
        mode_table = {
            "frequency_hz": result.frequency_hz.tolist(),
            "damping": result.damping.tolist(),
            "gain": result.gain.tolist(),
        }
    fit = fir.fit_percent(y[split:], signal.lfilter(w, 1.0, u)[split:])
    return PathModel(kind, recording.fs_hz, input_channel, output_channel, np.asarray(w),
                     mode_table, delay_s, fit, method=method)
