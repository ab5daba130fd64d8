"""Lab recordings in the formats they come in, through one reader: CSV, MATLAB, TDMS, UFF 58.

``read_measurement(path, channels)`` returns a ``sysid.timeseries.Recording`` whatever the
format (chosen by the file's suffix); channel names and units are carried through, every unit
is checked against ``seatbase.units`` (an unknown one is an error, not a guess), and the sampling
rate is rounded to 9 significant digits as for CSV. Layouts:

- ``.csv``: ``sysid.timeseries`` (``time_s`` and one column per channel, ``# units:`` line).
- ``.mat`` (MATLAB v5 through ``scipy.io.loadmat``, v7.3 = HDF5 through ``h5py``): one numeric
  vector variable per channel, all of one length; the rate as a scalar ``fs_hz`` or a uniform
  vector ``time_s``; units, optionally, as a struct ``units`` with one text field per channel.
- ``.tdms`` (LabVIEW, through ``npTDMS``): waveform channels, named ``group/channel`` or just
  ``channel`` when that is unique; rate from ``wf_increment`` (s), unit from ``unit_string``.
- ``.uff``/``.unv`` (universal file, through ``pyuff``): datasets 58 of function type 1 (time
  response), channel name from ID line 1, rate from the abscissa increment (s), unit from the
  ordinate axis label. Datasets 58 of type 4 (FRF) are read by ``read_frf_uff58`` and written
  by ``write_frf_uff58`` for modal software.

Selected channels that differ in length or rate, a channel that is not in the file, and an
unreadable file are InputErrors naming the file and the channel.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from seatbase.errors import InputError
from seatbase.files import atomic_write_bytes
from seatbase.units import canonical_unit
from sysid.timeseries import UNIFORM_TOLERANCE, Recording, read_recording

SUFFIXES = (".csv", ".mat", ".tdms", ".uff", ".unv")
UFF_TIME, UFF_FRF = 1, 4


@dataclass(frozen=True)
class FrfFile:
    """FRFs read from a file: ``frequency_hz`` (n_f,), ``h`` (n_out, n_f) complex, ``input``,
    ``outputs`` names, ``units`` name -> unit, ``path``."""

    frequency_hz: np.ndarray
    h: np.ndarray
    input: str
    outputs: tuple[str, ...]
    units: dict
    path: str


def _rate(step_s: float, where: str) -> float:
    if not (np.isfinite(step_s) and step_s > 0):
        raise InputError(f"{where}: sampling step {step_s!r} s is not a positive number")
    return float(f"{1 / step_s:.9g}")


def _assemble(path: str, data: dict, fs: dict, units: dict, channels) -> Recording:
    """Check the selected channels for one length and one rate and build the Recording."""
    names = list(channels) if channels else list(data)
    for name in names:
        if name not in data:
            known = ", ".join(data) or "none"
            raise InputError(f"{path}: channel {name!r} is not in the file (has: {known})")
    lengths = {n: data[n].size for n in names}
    if len(set(lengths.values())) > 1:
        listing = ", ".join(f"{n}={v}" for n, v in lengths.items())
        raise InputError(f"{path}: channels differ in length ({listing} samples)")
    rates = {n: fs[n] for n in names}
    first = rates[names[0]]
    for n, r in rates.items():
        if abs(r - first) > UNIFORM_TOLERANCE * first:
            raise InputError(f"{path}: channel {n!r} is sampled at {r:g} Hz, channel"
                             f" {names[0]!r} at {first:g} Hz")
    for n in names:
        if data[n].size < 2 or not np.all(np.isfinite(data[n])):
            raise InputError(f"{path}: channel {n!r} must hold at least 2 finite samples")
    unit_map = {n: canonical_unit(units.get(n, ""), f"{path}: channel {n!r}") for n in names}
    size = data[names[0]].size
    return Recording(np.arange(size) / first, first, {n: data[n] for n in names}, unit_map, path)


def _read_csv(path, channels):
    rec = read_recording(path)
    names = list(channels) if channels else list(rec.channels)
    for n in names:
        rec.channel(n)
    units = {n: canonical_unit(rec.units.get(n, ""), f"{path}: channel {n!r}") for n in names}
    return Recording(rec.time_s, rec.fs_hz, {n: rec.channels[n] for n in names}, units,
                     rec.path)


def _mat_rate(path, variables) -> float:
    if "fs_hz" in variables:
        fs = np.asarray(variables["fs_hz"], float).ravel()
        if fs.size != 1 or not (np.isfinite(fs[0]) and fs[0] > 0):
            raise InputError(f"{path}: variable 'fs_hz' must be one positive number")
        return float(f"{fs[0]:.9g}")
    if "time_s" in variables:
        t = np.asarray(variables["time_s"], float).ravel()
        steps = np.diff(t)
        if t.size < 2 or not np.all(np.abs(steps - steps.mean()) <= UNIFORM_TOLERANCE
                                    * abs(steps.mean())):
            raise InputError(f"{path}: variable 'time_s' is not uniformly sampled")
        return float(f"{(t.size - 1) / (t[-1] - t[0]):.9g}")
    raise InputError(f"{path}: needs a scalar 'fs_hz' or a vector 'time_s' for the rate")


def _read_mat(path, channels):
    import h5py
    from scipy import io

    if h5py.is_hdf5(path):
        variables, units = _read_mat73(path)
        return _mat_recording(path, variables, units, channels)
    try:
        raw = io.loadmat(path, squeeze_me=True, struct_as_record=False)
        variables = {k: v for k, v in raw.items() if not k.startswith("__")}
        units_struct = variables.pop("units", None)
        units = ({f: str(getattr(units_struct, f)) for f in units_struct._fieldnames}
                 if units_struct is not None and hasattr(units_struct, "_fieldnames") else {})
    except (ValueError, TypeError, OSError, NotImplementedError) as error:
        raise InputError(f"{path}: not a readable MATLAB file ({error})") from None
    return _mat_recording(path, variables, units, channels)


def _mat_recording(path, variables, units, channels):
    fs = _mat_rate(path, variables)
    data = {}
    for name, value in variables.items():
        array = np.asarray(value)
        if name in ("fs_hz", "time_s") or array.dtype.kind not in "fiu":
            continue
        if array.ndim >= 1 and array.size > 1 and max(array.shape) == array.size:
            data[name] = array.astype(float).ravel()
    return _assemble(path, data, dict.fromkeys(data, fs), units, channels)


def _read_mat73(path):
    import h5py

    def text(dataset):
        return "".join(chr(c) for c in np.asarray(dataset).ravel())

    variables, units = {}, {}
    try:
        with h5py.File(path, "r") as handle:
            for name, item in handle.items():
                if name.startswith("#"):
                    continue
                if isinstance(item, h5py.Group) and name == "units":
                    units = {k: text(v) for k, v in item.items()}
                elif isinstance(item, h5py.Dataset):
                    variables[name] = np.asarray(item)
    except OSError as error:
        raise InputError(f"{path}: not a readable MATLAB v7.3 file ({error})") from None
    return variables, units


def _read_tdms(path, channels):
    from nptdms import TdmsFile

    try:
        tdms = TdmsFile.read(path)
    except (OSError, ValueError, KeyError) as error:
        raise InputError(f"{path}: not a readable TDMS file ({error})") from None
    found = [(g.name, c) for g in tdms.groups() for c in g.channels()]
    plain = [c.name for _, c in found]
    data, fs, units = {}, {}, {}
    for group, channel in found:
        names = [f"{group}/{channel.name}"]
        if plain.count(channel.name) == 1:
            names.append(channel.name)
        where = f"{path}: channel {names[-1]!r}"
        increment = channel.properties.get("wf_increment")
        if increment is None:
            continue
        for name in names:
            data[name] = np.asarray(channel[:], float)
            fs[name] = _rate(float(increment), where)
            units[name] = str(channel.properties.get("unit_string", ""))
    if channels:
        missing = [c for c in channels if c not in data]
        if missing:
            known = ", ".join(n for n in data if "/" not in n or n.split("/", 1)[1] not in data)
            raise InputError(f"{path}: channel {missing[0]!r} is not in the file (has:"
                             f" {known or 'no waveform channel'})")
    else:
        channels = [n for n in data if "/" not in n] or list(data)
    return _assemble(path, data, fs, units, channels)


def _uff_sets(path):
    import pyuff

    try:
        sets = pyuff.UFF(str(path)).read_sets()
    except Exception as error:  # pyuff raises bare Exceptions for malformed files
        raise InputError(f"{path}: not a readable universal file ({error})") from None
    sets = [sets] if isinstance(sets, dict) else list(sets)
    return [s for s in sets if s.get("type") == 58]


def _uff_name(dataset, where):
    name = str(dataset.get("id1", "")).strip()
    if not name:
        raise InputError(f"{where}: a dataset 58 has an empty ID line 1 (the channel name)")
    return name


def _read_uff(path, channels):
    data, fs, units = {}, {}, {}
    for s in _uff_sets(path):
        if s.get("func_type") != UFF_TIME:
            continue
        name = _uff_name(s, path)
        data[name] = np.asarray(s["data"], float).ravel()
        fs[name] = _rate(float(s.get("abscissa_inc", 0.0)), f"{path}: channel {name!r}")
        units[name] = str(s.get("ordinate_axis_units_lab", "")).strip()
    if not data:
        raise InputError(f"{path}: no dataset 58 of function type 1 (time response)")
    return _assemble(path, data, fs, units, channels)


def read_measurement(path: str | os.PathLike, channels=None) -> Recording:
    """Read a recording of any supported format (module docstring).

    Parameters
    ----------
    path : str or os.PathLike
        ``.csv``, ``.mat``, ``.tdms``, ``.uff`` or ``.unv`` file (format chosen by suffix).
    channels : list of str, optional
        Channels to read (default all); each must be in the file.

    Returns
    -------
    Recording
        The selected channels, with canonical units and a common sampling rate (Hz).

    Raises
    ------
    InputError
        If the suffix is unknown, the file is missing or unreadable, a channel is not in it,
        the channels differ in length or rate, hold fewer than 2 finite samples, or have a unit
        :func:`seatbase.units.canonical_unit` does not know.
    """
    name = str(path)
    suffix = Path(name).suffix.lower()
    if suffix not in SUFFIXES:
        raise InputError(f"{name}: unknown recording format {suffix!r} (one of"
                         f" {', '.join(SUFFIXES)})")
    if not Path(name).is_file():
        raise InputError(f"{name}: file not found")
    reader = {".csv": _read_csv, ".mat": _read_mat, ".tdms": _read_tdms, ".uff": _read_uff,
              ".unv": _read_uff}[suffix]
    return reader(name, channels)


def is_frf_file(path: str | os.PathLike) -> bool:
    """True for a universal file whose datasets 58 are FRFs (function type 4).

    Parameters
    ----------
    path : str or os.PathLike
        Any file; only an existing ``.uff`` or ``.unv`` file is opened.

    Returns
    -------
    bool
        Whether it holds at least one dataset 58 of function type 4.

    Raises
    ------
    InputError
        If a universal file cannot be read.
    """
    if Path(str(path)).suffix.lower() not in (".uff", ".unv") or not Path(str(path)).is_file():
        return False
    return any(s.get("func_type") == UFF_FRF for s in _uff_sets(path))


def read_frf_uff58(path: str | os.PathLike, outputs=None) -> FrfFile:
    """FRFs (datasets 58, function type 4) of one reference channel from a universal file.

    The output name is ID line 1, the input name ID line 2 (as ``write_frf_uff58`` writes
    them), the unit the ordinate axis label. All FRFs must share their frequency axis.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.uff`` or ``.unv`` file.
    outputs : list of str, optional
        The FRFs (output names) to read, in this order; default all in the file.

    Returns
    -------
    FrfFile
        Frequencies (Hz), the complex FRFs (n_out, n_f), the input name, the output names and
        their canonical units.

    Raises
    ------
    InputError
        If the file is unreadable, holds no FRF, lacks an asked output, has FRFs on different
        frequency axes, non-finite values, or an unknown unit.
    """
    name = str(path)
    found = {}
    for s in _uff_sets(name):
        if s.get("func_type") == UFF_FRF:
            found[_uff_name(s, name)] = s
    if not found:
        raise InputError(f"{name}: no dataset 58 of function type 4 (FRF)")
    outputs = list(outputs) if outputs else list(found)
    for o in outputs:
        if o not in found:
            raise InputError(f"{name}: FRF {o!r} is not in the file (has: {', '.join(found)})")
    first = found[outputs[0]]
    f = np.asarray(first["x"], float)
    h = []
    for o in outputs:
        fo = np.asarray(found[o]["x"], float)
        if fo.shape != f.shape or np.max(np.abs(fo - f)) > 1e-9 * max(f.max(), 1.0):
            raise InputError(f"{name}: FRF {o!r} has another frequency axis than {outputs[0]!r}")
        h.append(np.asarray(found[o]["data"], complex))
    h = np.array(h)
    if not (np.all(np.isfinite(h)) and np.all(np.isfinite(f))):
        raise InputError(f"{name}: FRF values must be finite")
    units = {o: canonical_unit(str(found[o].get("ordinate_axis_units_lab", "")).strip(),
                               f"{name}: FRF {o!r}") for o in outputs}
    return FrfFile(f, h, str(first.get("id2", "")).strip(), tuple(outputs), units, name)


def write_frf_uff58(path: str | os.PathLike, frequency_hz, h, input_name: str, outputs,
                    units: dict | None = None) -> Path:
    """Write FRFs (n_out, n_f) as datasets 58 of function type 4, atomically.

    ID line 1 is the output name, ID line 2 the input name; the ordinate label is the unit of
    the FRF (``units[output]``); the abscissa is frequency in Hz (uneven spacing allowed).

    Parameters
    ----------
    path : str or os.PathLike
        The universal file to write.
    frequency_hz : array_like
        (n_f,) frequencies in Hz.
    h : array_like
        (n_out, n_f) complex FRFs (a single (n_f,) FRF is taken as one output).
    input_name : str
        The reference (input) channel's name.
    outputs : sequence of str
        The n_out output names.
    units : dict or None, optional
        Output name -> unit of its FRF (``""`` when not given).

    Returns
    -------
    Path
        The written file.
    """
    import pyuff

    f = np.asarray(frequency_hz, float)
    h = np.atleast_2d(np.asarray(h, complex))
    units = units or {}
    steps = np.diff(f)
    even = f.size > 1 and np.allclose(steps, steps[0], rtol=1e-9)
    sets = []
    for o, name in enumerate(outputs):
        sets.append(pyuff.prepare_58(
            binary=0, id1=name, id2=input_name, id3="", id4="", id5="", func_type=UFF_FRF,
            rsp_node=o + 1, rsp_dir=3, ref_node=0, ref_dir=3, ord_data_type=6,
            abscissa_spacing=1 if even else 0, abscissa_min=float(f[0]),
            abscissa_inc=float(steps[0]) if even else 0.0, abscissa_spec_data_type=18,
            abscissa_axis_units_lab="Hz", ordinate_spec_data_type=4,
            ordinate_axis_units_lab=units.get(name, ""), orddenom_spec_data_type=0,
            orddenom_axis_units_lab="", z_axis_spec_data_type=0, z_axis_axis_units_lab="",
            data=h[o], x=f))
    with tempfile.TemporaryDirectory() as folder:
        scratch = Path(folder) / "frf.uff"
        pyuff.UFF(str(scratch)).write_sets(sets, mode="overwrite")
        return atomic_write_bytes(path, scratch.read_bytes())
