"""Rig recordings: CSV time series with a ``time_s`` column and one column per channel.

File format (read and written here)::

    # units: time_s=s, base_accel=m/s^2, seat_pan=m/s^2, u=N
    time_s,base_accel,seat_pan,u
    0,0.0123,0.0101,0.5
    0.001,...

- The first line MAY be a ``# units:`` comment giving ``name=unit`` pairs separated by commas;
  channels without a unit there get ``""``. No other comment lines are allowed. The line may
  end with ``; design: {...}``, a JSON object describing the excitation the record was made
  with (``sysid.multisine.multisine_realisations``); ``read_design`` returns it.
- ``time_s`` (seconds) is required exactly once; every other column is a channel of floats.
- Sampling must be uniform: every time step within 0.1 % of the median step; the sampling rate
  is 1 / (median step).
- Every value must be finite (NaN or infinity is refused with the file, column and row).
"""

from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from seatbase.errors import InputError
from seatbase.files import atomic_write_text, read_text

UNIFORM_TOLERANCE = 1e-3
DESIGN_MARK = "; design:"


@dataclass(frozen=True)
class Recording:
    """A uniformly sampled multi-channel recording.

    ``time_s`` (n,), ``fs_hz`` the sampling rate, ``channels`` name -> (n,) array,
    ``units`` name -> unit string (``""`` when unknown), ``path`` the file it came from.
    """

    time_s: np.ndarray
    fs_hz: float
    channels: dict[str, np.ndarray]
    units: dict[str, str] = field(default_factory=dict)
    path: str = ""

    def channel(self, name: str) -> np.ndarray:
        """Return one channel; an unknown name is an InputError listing the known ones.

        Parameters
        ----------
        name : str
            The channel's column name.

        Returns
        -------
        np.ndarray
            (n,) samples, in the channel's unit (``units[name]``).

        Raises
        ------
        InputError
            If the recording has no such channel.
        """
        if name not in self.channels:
            known = ", ".join(self.channels) or "none"
            raise InputError(f"{self.path}: channel {name!r} is not in the file (has: {known})")
        return self.channels[name]


def _parse_units(line: str, path: str) -> dict[str, str]:
    units = {}
    line = line.split(DESIGN_MARK, 1)[0]
    body = line.split(":", 1)[1] if ":" in line else ""
    for item in body.split(","):
        item = item.strip()
        if not item:
            continue
        if "=" not in item:
            raise InputError(f"{path}: units header entry {item!r} is not name=unit")
        name, unit = item.split("=", 1)
        units[name.strip()] = unit.strip()
    return units


def read_recording(path: str | os.PathLike) -> Recording:
    """Read a recording CSV (format in the module docstring); every problem is an InputError.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file.

    Returns
    -------
    Recording
        Time (s), sampling rate (Hz, from the whole span, 9 significant digits), channels and
        units.

    Raises
    ------
    InputError
        If the file is unreadable, has a comment other than a first ``# units:`` line, lacks or
        repeats a column (``time_s`` included), has fewer than 2 samples, a ragged row, a
        non-number, NaN or infinity, a time that does not increase, non-uniform sampling (a step
        more than 0.1 % off the median) or no channel besides ``time_s``.
    """
    name = str(path)
    text = read_text(path)
    lines = text.splitlines()
    units: dict[str, str] = {}
    if lines and lines[0].lstrip().startswith("#"):
        if not lines[0].lstrip("# ").lower().startswith("units:"):
            raise InputError(f"{name}: the only comment allowed is a first '# units:' line")
        units = _parse_units(lines[0], name)
        lines = lines[1:]
    rows = list(csv.reader(lines))
    if not rows or not rows[0]:
        raise InputError(f"{name}: empty file (no header)")
    header = [h.strip() for h in rows[0]]
    if header.count("time_s") == 0:
        raise InputError(f"{name}: column 'time_s' is missing")
    duplicated = sorted({h for h in header if header.count(h) > 1})
    if duplicated:
        raise InputError(f"{name}: column {duplicated[0]!r} appears more than once")
    if any(not h for h in header):
        raise InputError(f"{name}: a column has an empty name")
    body = rows[1:]
    if len(body) < 2:
        raise InputError(f"{name}: needs at least 2 samples, has {len(body)}")
    try:
        data = np.array(body, dtype=float)
    except ValueError:
        for i, row in enumerate(body, start=2):
            if len(row) != len(header):
                raise InputError(
                    f"{name}: row {i} has {len(row)} values, header has {len(header)}"
                ) from None
            for h, value in zip(header, row, strict=True):
                try:
                    float(value)
                except ValueError:
                    raise InputError(
                        f"{name}: column {h!r} row {i}: {value!r} is not a number"
                    ) from None
        raise
    if data.ndim != 2 or data.shape[1] != len(header):
        raise InputError(f"{name}: rows do not all have {len(header)} values")
    bad = ~np.isfinite(data)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise InputError(f"{name}: column {header[col]!r} row {row + 2} is NaN or infinite")
    columns = {h: data[:, i].copy() for i, h in enumerate(header)}
    time_s = columns.pop("time_s")
    steps = np.diff(time_s)
    step = float(np.median(steps))
    if not step > 0:
        raise InputError(f"{name}: time_s does not increase")
    worst = int(np.argmax(np.abs(steps - step)))
    if abs(steps[worst] - step) > UNIFORM_TOLERANCE * step:
        raise InputError(
            f"{name}: non-uniform sampling: time_s step {steps[worst]:g} s at row {worst + 3}"
            f" differs from the median step {step:g} s"
        )
    if not columns:
        raise InputError(f"{name}: no channel columns besides time_s")
    unit_map = {h: units.get(h, "") for h in columns}
    # Rate from the whole span, rounded to 9 significant digits (the file's time resolution).
    fs_hz = float(f"{(time_s.size - 1) / (time_s[-1] - time_s[0]):.9g}")
    return Recording(time_s, fs_hz, columns, unit_map, name)


def read_design(path: str | os.PathLike) -> dict | None:
    """The excitation design written in a recording CSV's header line.

    Parameters
    ----------
    path : str or os.PathLike
        The recording (only ``.csv`` files carry a design).

    Returns
    -------
    dict or None
        The ``design`` object after the header's design mark, or None when there is none.

    Raises
    ------
    InputError
        Naming the file when the design is not valid JSON or not a JSON object.
    """
    name = str(path)
    if not name.lower().endswith(".csv"):
        return None
    first = read_text(path).split("\n", 1)[0]
    if not first.lstrip().startswith("#") or DESIGN_MARK not in first:
        return None
    try:
        design = json.loads(first.split(DESIGN_MARK, 1)[1])
    except ValueError:
        raise InputError(f"{name}: the header's design is not valid JSON") from None
    if not isinstance(design, dict):
        raise InputError(f"{name}: the header's design must be a JSON object")
    return design


def write_recording(
    path: str | os.PathLike,
    fs_hz: float,
    channels: dict[str, np.ndarray],
    units: dict[str, str] | None = None,
    digits: int = 6,
    design: dict | None = None,
) -> Path:
    """Write channels sampled at ``fs_hz`` as a recording CSV (atomic), ``digits`` significant.

    ``time_s`` = n / fs_hz is added as the first column; ``units`` goes to the ``# units:``
    header, and ``design`` (the settings of ``sysid.multisine.multisine_realisations``) after
    it on the same line.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV to write.
    fs_hz : float
        Sampling rate in Hz (positive).
    channels : dict of str to np.ndarray
        Channel name -> samples (equal lengths, at least 2, finite).
    units : dict of str to str or None, optional
        Channel name -> unit for the header (``time_s`` is always ``s``).
    digits : int, optional
        Significant digits of the channel values (time has 10).
    design : dict or None, optional
        A JSON-serialisable excitation design written into the header line.

    Returns
    -------
    Path
        The written file.

    Raises
    ------
    InputError
        For a non-positive rate, no channels, a bad name (``time_s``, empty, or holding one of
        ``,#=`` or a newline), unequal or too short lengths, or non-finite values.
    """
    if not (np.isfinite(fs_hz) and fs_hz > 0):
        raise InputError(f"sampling rate must be positive, got {fs_hz}")
    if not channels:
        raise InputError("no channels to write")
    names = list(channels)
    for n in names:
        if n == "time_s" or not n or any(ch in n for ch in ",#=\n"):
            raise InputError(f"bad channel name {n!r}")
    arrays = [np.asarray(channels[n], dtype=float).ravel() for n in names]
    length = arrays[0].size
    if any(a.size != length for a in arrays) or length < 2:
        raise InputError("channels must have equal lengths of at least 2 samples")
    if not all(np.all(np.isfinite(a)) for a in arrays):
        raise InputError("refusing to write NaN or infinite samples")
    time_s = np.arange(length) / fs_hz
    buffer = io.StringIO()
    unit_map = {"time_s": "s", **(units or {})}
    tail = f"{DESIGN_MARK} {json.dumps(design)}" if design else ""
    buffer.write("# units: " + ", ".join(f"{k}={v}" for k, v in unit_map.items()) + tail
                 + "\n")
    buffer.write(",".join(["time_s", *names]) + "\n")
    table = np.column_stack([time_s, *arrays])
    fmt = ["%.10g"] + [f"%.{digits}g"] * len(names)
    np.savetxt(buffer, table, delimiter=",", fmt=fmt)
    return atomic_write_text(path, buffer.getvalue())


def check_record(u, y, taps: int) -> tuple[np.ndarray, np.ndarray]:
    """Input and output of an identification as contiguous float arrays.

    Parameters
    ----------
    u : array_like
        Input record (flattened).
    y : array_like
        Output record (flattened), same length.
    taps : int
        Number of FIR taps the record is for (at least 1).

    Returns
    -------
    u : np.ndarray
        The input as a contiguous float64 array.
    y : np.ndarray
        The output as a contiguous float64 array.

    Raises
    ------
    InputError
        If they differ in length, ``taps`` < 1, they are shorter than twice ``taps``, or they
        hold NaN or infinity.
    """
    u = np.ascontiguousarray(np.asarray(u, float).ravel())
    y = np.ascontiguousarray(np.asarray(y, float).ravel())
    if u.size != y.size:
        raise InputError(f"input and output lengths differ ({u.size} vs {y.size})")
    if taps < 1:
        raise InputError(f"--taps must be at least 1, got {taps}")
    if u.size < 2 * taps:
        raise InputError(f"record has {u.size} samples, fewer than 2 x taps ({2 * taps})")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise InputError("input or output contains NaN or infinity")
    return u, y
