"""Measured biodynamic frequency responses (STHT, DPMI, APM) read from the user CSV format.

A CSV has a ``frequency_hz`` column plus any of ``stht_mag``, ``stht_phase_deg``, ``dpmi_mag``
(N s/m), ``dpmi_phase_deg``, ``apm_mag`` (kg), ``apm_phase_deg``. Other columns are ignored.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from seatbase.errors import InputError

FUNCTIONS = ("stht", "dpmi", "apm")
#: The six GOF keys, in the order of Table 3.5.
GOF_KEYS = ("stht_mag", "stht_phase", "dpmi_mag", "dpmi_phase", "apm_mag", "apm_phase")
#: CSV column of each GOF key.
COLUMNS = {key: (key + "_deg" if key.endswith("phase") else key) for key in GOF_KEYS}


@dataclass(frozen=True)
class ResponseData:
    """Target curves on one frequency grid.

    ``curves`` maps a GOF key (``stht_mag``, ``dpmi_phase`` ...) to its values (magnitudes in SI
    units: 1, N s/m, kg; phases in degrees); keys absent from the file are absent here.
    """

    path: str
    frequency_hz: np.ndarray
    curves: dict[str, np.ndarray]

    @property
    def keys(self) -> tuple[str, ...]:
        """The GOF keys present, in Table 3.5 order.

        Returns
        -------
        tuple of str
            The keys of :data:`GOF_KEYS` that ``curves`` holds.
        """
        return tuple(k for k in GOF_KEYS if k in self.curves)


def read_response_csv(path: str | os.PathLike) -> ResponseData:
    """Read and validate a measured-response CSV; raise InputError naming the file and problem.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV: a ``frequency_hz`` column (Hz) and at least one of ``stht_mag``,
        ``stht_phase_deg``, ``dpmi_mag`` (N s/m), ``dpmi_phase_deg``, ``apm_mag`` (kg),
        ``apm_phase_deg``; other columns are ignored.

    Returns
    -------
    ResponseData
        The curves present, keyed by GOF key.

    Raises
    ------
    InputError
        If the file is missing or not a CSV, lacks ``frequency_hz`` or every fittable column, has
        fewer than 3 rows, a non-numeric or missing value, a non-positive, repeated or unsorted
        frequency, or a non-positive magnitude.
    """
    path = Path(path)
    try:
        frame = pd.read_csv(path)
    except FileNotFoundError as error:
        raise InputError(f"{path}: file not found") from error
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as error:
        raise InputError(f"{path}: not a readable CSV ({str(error).splitlines()[0]})") from error
    frame.columns = [str(c).strip() for c in frame.columns]
    if "frequency_hz" not in frame.columns:
        raise InputError(f"{path}: column 'frequency_hz' is missing")
    present = [k for k in GOF_KEYS if COLUMNS[k] in frame.columns]
    if not present:
        wanted = ", ".join(COLUMNS.values())
        raise InputError(f"{path}: no fittable column (need at least one of {wanted})")
    if len(frame) < 3:
        raise InputError(f"{path}: needs at least 3 frequency rows, found {len(frame)}")
    values = {}
    for column in ["frequency_hz"] + [COLUMNS[k] for k in present]:
        numeric = pd.to_numeric(frame[column], errors="coerce")
        bad = numeric.isna() | ~np.isfinite(numeric.to_numpy(dtype=float, na_value=np.nan))
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0])
            raise InputError(
                f"{path}: column '{column}' has a non-numeric or missing value "
                f"({frame[column].iloc[row]!r}) in data row {row + 1}"
            )
        values[column] = numeric.to_numpy(dtype=float)
    frequency = values["frequency_hz"]
    if np.any(frequency <= 0):
        raise InputError(f"{path}: column 'frequency_hz' has a non-positive frequency")
    steps = np.diff(frequency)
    if np.any(steps == 0):
        raise InputError(f"{path}: column 'frequency_hz' has a repeated frequency")
    if np.any(steps < 0):
        raise InputError(f"{path}: column 'frequency_hz' is not sorted in increasing order")
    for key in present:
        if key.endswith("mag") and np.any(values[COLUMNS[key]] <= 0):
            raise InputError(f"{path}: column '{COLUMNS[key]}' has a non-positive magnitude")
    curves = {k: values[COLUMNS[k]] for k in present}
    return ResponseData(path=str(path), frequency_hz=frequency, curves=curves)
