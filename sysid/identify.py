"""One entry point for path identification from a recording, shared by the CLI and the pipeline.

The first 70 % of the record identifies the path; the last 30 % is held out for the fit
percentage (``sysid.fir.fit_percent``: 100 (1 - ||y - y_hat|| / ||y - mean y||)) and the
residual tests of ``sysid.path_validation`` (whiteness against the AR noise model of the
identification residual, independence of the input), written to PATH.json ``validation``
for every method.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from seatbase.errors import InputError
from seatbase.units import ratio_unit
from sysid import adaptive, fir, modal
from sysid.path_validation import time_validation
from sysid.paths import PathModel
from sysid.timeseries import Recording

METHODS = ("fir", "fir-regularized", "modal", "modal-oe", "lms", "fblms")
DEFAULT_TAPS = 256
IDENTIFICATION_FRACTION = 0.7


def identify_path(
    recording: Recording,
    input_channel: str,
    output_channel: str | list[str],
    method: str,
    taps: int | None = None,
    modes: int | None = None,
    step: float | None = None,
    *,
    band_hz: tuple[float, float] | None = None,
    period_s: float | None = None,
    segment_s: float | None = None,
    validation: Recording | None = None,
) -> PathModel:
    """Identify the path ``input_channel`` -> ``output_channel`` of a recording.

    Parameters
    ----------
    recording : Recording
        The measured time series (``sysid.lab_files.read_measurement``).
    input_channel : str
        Input channel name, e.g. ``"command"``.
    output_channel : str or list of str
        Output channel(s); several (a list or ``"a,b,c"``) only with ``modal``, which fits one
        set of poles to all of them.
    method : str
        ``fir``, ``fir-regularized`` (TC kernel), ``modal`` (the default modal method, zeta
        0.005 to 0.4: periodic or local polynomial FRF, LSCF, maximum likelihood on the FRF
        and time-domain output error, the better validated kept; ``sysid.modal_path``),
        ``modal-oe`` (few well-damped modes with ZOH and delay, refined on the time-domain
        output error of a truncated FIR; ``sysid.modal``), ``lms``, ``fblms``.
    taps : int, optional
        FIR length (default 256; modal: from the fitted decay).
    modes : int, optional
        ``modal``: the most modes to keep (the stabilisation diagram and the residues'
        significance choose, at most this many); ``modal-oe``: the number of modes (default
        2).
    step : float, optional
        lms: normalised step mu_bar (default 0.05); fblms: mu0 (default 0.1).
    band_hz : (float, float), optional
        ``modal``: band to fit, Hz (default the excited band).
    period_s : float, optional
        ``modal``: excitation period, s (default detected).
    segment_s : float, optional
        ``modal`` with random excitation: use a Welch H1 with this segment, s, instead of the
        local polynomial method.
    validation : Recording, optional
        ``modal``: another record for the held-out validation (default: the last 30 % of the
        periods, or of the samples).

    Returns
    -------
    PathModel
        With the discrete FIR taps in every case and the held-out fit percentage.
    """
    if method not in METHODS:
        raise InputError(f"--method: unknown method {method!r} (one of {', '.join(METHODS)})")
    outputs = (output_channel.split(",") if isinstance(output_channel, str)
               else list(output_channel))
    outputs = [o.strip() for o in outputs if o.strip()]
    if not outputs:
        raise InputError("--output: no channel named")
    if method == "modal":
        from sysid.modal_path import identify_modal_path

        return identify_modal_path(recording, input_channel, outputs, taps, modes,
                                   band_hz=band_hz, period_s=period_s, segment_s=segment_s,
                                   validation=validation)
    if len(outputs) > 1:
        raise InputError(f"--output: several outputs need --method modal, not {method}")
    output_channel = outputs[0]
    u, y = recording.channel(input_channel), recording.channel(output_channel)
    if taps is not None and taps < 1:
        raise InputError(f"--taps must be at least 1, got {taps}")
    if method != "modal-oe":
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
        result = modal.identify_modal(u, y, recording.fs_hz, modes or 2, n_taps=taps,
                                      band_hz=band_hz)
        w, kind, delay_s = result.taps, "modal", result.delay_s
        mode_table = {
            "frequency_hz": result.frequency_hz.tolist(),
            "damping": result.damping.tolist(),
            "gain": result.gain.tolist(),
            "frequency_std_hz": result.frequency_std_hz.tolist(),
            "damping_std": result.damping_std.tolist(),
            "gain_std": result.gain_std.tolist(),
        }
    fit = fir.fit_percent(y[split:], signal.lfilter(w, 1.0, u)[split:])
    checks = time_validation([output_channel], u, y[None, :], recording.fs_hz,
                             lambda x: signal.lfilter(w, 1.0, x)[None, :], None, split)
    return PathModel(kind, recording.fs_hz, input_channel, output_channel, np.asarray(w),
                     mode_table, delay_s, fit, method=method, outputs=(output_channel,),
                     units=_units(recording, input_channel, [output_channel]),
                     validation=[c.summary() for c in checks])


def _units(recording: Recording, input_channel: str, outputs: list[str]) -> dict:
    """PATH.json ``units``: the channels' units and the gain's (empty if none are known)."""
    units = recording.units
    if not any(units.get(c) for c in (input_channel, *outputs)):
        return {}
    return {"input": units.get(input_channel, ""),
            "outputs": {o: units.get(o, "") for o in outputs},
            "gain": ratio_unit(units.get(outputs[0], ""), units.get(input_channel, ""))}
