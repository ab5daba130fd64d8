"""Goodness of fit (GOF) of section 3.6 of the thesis, per function, magnitude and phase.

``GOF = 1 - sqrt(sum((y_m - y_c)^2) / (N - 2)) / |mean(y_m)|`` with y_m the measured and y_c
the computed values. The mean is taken in absolute value because the mean of a phase curve can
be negative (STHT and APM phase). A model phase is unwrapped along frequency and shifted by the
multiple of 360 degrees that brings it closest to the data (one shift for the whole curve).
The thesis's own GOF of each model, Table 3.5, is the reference (:func:`reference_gof`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from fitting.data import GOF_KEYS, ResponseData
from fitting.model_response import frequency_response
from fitting.models import ModelSpec
from seatbase.errors import InputError
from seatbase.shipped import datasets_dir


def gof(measured: np.ndarray, computed: np.ndarray) -> float:
    """GOF of one curve (a fraction; 1 is a perfect fit, it can be negative).

    ``1 - sqrt(sum((y_m - y_c)^2) / (N - 2)) / |mean(y_m)|`` (module docstring).

    Parameters
    ----------
    measured : np.ndarray
        The measured values y_m (N of them).
    computed : np.ndarray
        The model's values y_c at the same frequencies, same unit.

    Returns
    -------
    float
        The goodness of fit.
    """
    measured = np.asarray(measured, dtype=float)
    computed = np.asarray(computed, dtype=float)
    rms = np.sqrt(np.sum((measured - computed) ** 2) / (measured.size - 2))
    return float(1.0 - rms / abs(np.mean(measured)))


def aligned_phase_deg(response: np.ndarray, measured_phase_deg: np.ndarray) -> np.ndarray:
    """Unwrapped phase of a complex response (deg), shifted by 360 k to the measured phase.

    Parameters
    ----------
    response : np.ndarray
        Complex response along frequency.
    measured_phase_deg : np.ndarray
        The measured phase at the same frequencies (deg).

    Returns
    -------
    np.ndarray
        The unwrapped phase (deg) plus the multiple of 360 degrees nearest the mean difference
        to the measured phase (one shift for the whole curve).
    """
    phase = np.degrees(np.unwrap(np.angle(response)))
    shift = 360.0 * np.round(np.mean(np.asarray(measured_phase_deg) - phase) / 360.0)
    return phase + shift


def model_curves(response: Mapping[str, np.ndarray], data: ResponseData) -> dict[str, np.ndarray]:
    """The model's curve for each GOF key present in ``data`` (magnitudes, aligned phases).

    Parameters
    ----------
    response : Mapping[str, np.ndarray]
        Complex response per function (``stht``, ``dpmi``, ``apm``) at ``data``'s frequencies.
    data : ResponseData
        The measured curves (their keys and phases for the alignment).

    Returns
    -------
    dict of str to np.ndarray
        GOF key -> magnitude (SI unit) or phase aligned with :func:`aligned_phase_deg` (deg).
    """
    curves = {}
    for key in data.keys:
        function, part = key.split("_")
        if part == "mag":
            curves[key] = np.abs(response[function])
        else:
            curves[key] = aligned_phase_deg(response[function], data.curves[key])
    return curves


def gof_table(
    spec: ModelSpec, parameters: Mapping[str, float], data: ResponseData
) -> dict[str, float | None]:
    """GOF of every Table 3.5 key (None for a curve the data lacks).

    Parameters
    ----------
    spec : ModelSpec
        The body model.
    parameters : Mapping[str, float]
        Its parameter values (SI units).
    data : ResponseData
        The measured curves.

    Returns
    -------
    dict of str to float or None
        :data:`GOF_KEYS` -> GOF (fraction), None where ``data`` has no such curve.
    """
    response = frequency_response(spec, parameters, data.frequency_hz)
    curves = model_curves(response, data)
    return {k: (gof(data.curves[k], curves[k]) if k in curves else None) for k in GOF_KEYS}


def mean_gof(table: Mapping[str, float | None]) -> float:
    """Mean of the GOF values present in a table.

    Parameters
    ----------
    table : Mapping[str, float or None]
        GOF per key as from :func:`gof_table` (None values are skipped).

    Returns
    -------
    float
        The mean GOF (fraction).
    """
    return float(np.mean([v for v in table.values() if v is not None]))


def table_3_5_models(direction: str) -> tuple[str, ...]:
    """The library models of Table 3.5's ``direction`` block, in the table's order.

    Parameters
    ----------
    direction : str
        ``"vertical"`` or ``"fore-and-aft"``.

    Returns
    -------
    tuple of str
        The model names (empty for an unknown direction).
    """
    frame = pd.read_csv(datasets_dir() / "table_3_5_gof.csv")
    return tuple(frame.loc[frame["direction"] == direction, "model"])


def reference_gof(name: str) -> dict[str, float | None]:
    """Table 3.5 GOF of a library model as fractions (None where the table prints "~").

    Parameters
    ----------
    name : str
        A model of Table 3.5.

    Returns
    -------
    dict of str to float or None
        The six GOF keys (``stht_mag`` ... ``apm_phase``) -> printed GOF / 100.

    Raises
    ------
    InputError
        If the model has no row in Table 3.5.
    """
    frame = pd.read_csv(datasets_dir() / "table_3_5_gof.csv")
    rows = frame[frame["model"] == name]
    if rows.empty:
        raise InputError(f"model '{name}' has no row in Table 3.5")
    row = rows.iloc[0]
    keys = ("stht_mag", "stht_phase", "dpmi_mag", "dpmi_phase", "apm_mag", "apm_phase")
    return {k: (None if pd.isna(row[k]) else float(row[k]) / 100.0) for k in keys}
