"""MIMO FIR identification: several inputs driven at once (or one per recording), least squares.

Model, for every output i: y_i(n) = sum_j sum_k taps[i, j, k] u_j(n - k) + e_i(n), with the
taps of shape (n_out, n_in, L) (taps[i, j, k] multiplies input j k samples before output i, the
convention of the multichannel secondary and primary paths). One regressor row per sample with a
full input history in its own record, [u_0(n) .. u_0(n-L+1), u_1(n) .. u_1(n-L+1), ...] (the
SISO rows of :func:`sysid.fir.regressor` side by side); the rows of several records are stacked
(each record's history starts in itself). Solved on the normal equations with a Cholesky factor
(:mod:`scipy.linalg`) once the problem is known to be well posed: the Gram matrix scaled to unit
diagonal must have a condition number below ``max_condition`` (default
:data:`MAX_CONDITION`). It is not when two inputs are correlated (e.g. the same noise sent to
both actuators: the paths of the two cannot be told apart), or an input is silent in every
record; then an InputError says so in one line. Uncorrelated white inputs give a condition near
((1 + r) / (1 - r))^2, r = sqrt(regressors / samples) (measured: 1.66 for two channels of 20 000
samples and 128 taps); two copies of one noise give infinity, one plus 1e-6 of another ~1e12.

Records may drive all inputs at once (uncorrelated noises) or one input each (the others at
zero): two recordings with one actuator driven in each identify the same 2x2 paths.

MIMO PATH.json (``kind = "mimo-fir"``): ``method``, ``fs_hz``, ``inputs``, ``outputs`` (channel
names), ``taps`` (nested lists of shape (n_out, n_in, L), see above), ``taps_shape``,
``fit_percent`` (per output, held out: the last 30 % of each record), ``condition_number``,
``units`` (``inputs``, ``outputs`` name -> unit), ``data`` (list of ``path``, ``sha256`` of each
recording).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import linalg

from seatbase.errors import InputError
from seatbase.files import atomic_write_json, read_json, sha256_of_file
from sysid.fir import fit_percent, regressor
from sysid.paths import payload_taps

MAX_CONDITION = 1e8
IDENTIFICATION_FRACTION = 0.7
KIND = "mimo-fir"


@dataclass(frozen=True)
class MimoPath:
    """A MIMO FIR path model; the fields are the MIMO PATH.json keys (module docstring)."""

    fs_hz: float
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    taps: np.ndarray
    fit_percent: tuple[float, ...] = ()
    condition_number: float = float("nan")
    method: str = KIND
    units: dict = field(default_factory=dict)
    data: tuple[dict, ...] = ()


def _check(records, taps: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Records as (n, n_in), (n, n_out) float arrays, checked (one-line InputErrors)."""
    if isinstance(taps, bool) or not isinstance(taps, int | np.integer) or taps < 1:
        raise InputError(f"--taps must be an integer of at least 1, got {taps!r}")
    if not records:
        raise InputError("MIMO identification: no record given")
    out = []
    for r, (u, y) in enumerate(records):
        u = np.asarray(u, dtype=float)
        y = np.asarray(y, dtype=float)
        u = u[:, None] if u.ndim == 1 else u
        y = y[:, None] if y.ndim == 1 else y
        if u.ndim != 2 or y.ndim != 2 or u.shape[0] != y.shape[0]:
            raise InputError(f"record {r}: inputs (n, n_in) and outputs (n, n_out) must have "
                             f"the same number of samples, got {u.shape} and {y.shape}")
        if out and (u.shape[1], y.shape[1]) != (out[0][0].shape[1], out[0][1].shape[1]):
            raise InputError(f"record {r}: {u.shape[1]} inputs and {y.shape[1]} outputs, "
                             f"record 0 has {out[0][0].shape[1]} and {out[0][1].shape[1]}: "
                             "channel counts disagree")
        if u.shape[0] < 2 * taps:
            raise InputError(f"record {r}: {u.shape[0]} samples, fewer than 2 x taps "
                             f"({2 * taps})")
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
            raise InputError(f"record {r}: inputs or outputs contain NaN or infinity")
        out.append((np.ascontiguousarray(u), np.ascontiguousarray(y)))
    return out


def mimo_regressor(u: np.ndarray, taps: int) -> np.ndarray:
    """Rows [u_0(n) .. u_0(n-L+1), u_1(n) ..] for n = taps-1 .. N-1 of a (N, n_in) input.

    Parameters
    ----------
    u : np.ndarray
        (N, n_in) inputs.
    taps : int
        FIR length L (samples).

    Returns
    -------
    np.ndarray
        (N - L + 1, n_in L) regressor matrix.
    """
    return np.hstack([regressor(u[:, j], taps) for j in range(u.shape[1])])


def _normal_equations(records, taps: int) -> tuple[np.ndarray, np.ndarray]:
    """Gram matrix Phi^T Phi and Phi^T Y summed over the records."""
    n_in, n_out = records[0][0].shape[1], records[0][1].shape[1]
    gram = np.zeros((n_in * taps, n_in * taps))
    cross = np.zeros((n_in * taps, n_out))
    for u, y in records:
        phi = mimo_regressor(u, taps)
        gram += phi.T @ phi
        cross += phi.T @ y[taps - 1:]
    return gram, cross


def condition_number(gram: np.ndarray) -> float:
    """Condition number of the Gram matrix scaled to unit diagonal (inf when singular).

    Parameters
    ----------
    gram : np.ndarray
        Symmetric Gram matrix Phi^T Phi.

    Returns
    -------
    float
        Largest over smallest eigenvalue of D^-1 G D^-1 (D = sqrt(diag G)); inf when a diagonal
        entry is zero (a silent input) or the matrix is singular.
    """
    d = np.sqrt(np.diag(gram))
    if not np.all(d > 0):
        return math.inf
    eig = np.linalg.eigvalsh(gram / np.outer(d, d))
    return math.inf if eig[0] <= eig[-1] * 1e-300 else float(eig[-1] / eig[0])


def identify_mimo_fir(records, taps: int, max_condition: float = MAX_CONDITION):
    """Least-squares MIMO FIR from one or more records (module docstring).

    Parameters
    ----------
    records : sequence of (u, y)
        Inputs (n, n_in) and outputs (n, n_out) of each record, in their units; all records
        with the same channel counts (a 1-D array is one channel).
    taps : int
        FIR length L (samples); each record needs at least 2 L samples.
    max_condition : float, optional
        Largest condition number of the scaled Gram matrix accepted.

    Returns
    -------
    taps : np.ndarray
        (n_out, n_in, L) FIR taps, output unit per input unit.
    condition : float
        The condition number of the scaled Gram matrix.

    Raises
    ------
    InputError
        If ``taps`` is not an integer >= 1, no record is given, a record's shapes or channel
        counts disagree, it is too short or not finite, or the problem is ill-conditioned
        (correlated or silent inputs).
    """
    records = _check(records, taps)
    gram, cross = _normal_equations(records, taps)
    cond = condition_number(gram)
    if not cond < max_condition:
        raise InputError(f"MIMO identification is ill-conditioned (condition number {cond:.3g}"
                         f" > {max_condition:.3g}): the input channels are correlated or an "
                         "input is never excited; drive them with uncorrelated signals")
    d = np.sqrt(np.diag(gram))
    scaled = linalg.cho_solve(linalg.cho_factor(gram / np.outer(d, d)), cross / d[:, None])
    w = scaled / d[:, None]                       # (n_in L, n_out)
    n_in, n_out = records[0][0].shape[1], records[0][1].shape[1]
    return np.ascontiguousarray(w.T.reshape(n_out, n_in, taps)), cond


def mimo_filter(taps: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Outputs of the MIMO FIR ``taps`` for inputs ``u``, from rest.

    Parameters
    ----------
    taps : np.ndarray
        (n_out, n_in, L) FIR taps.
    u : np.ndarray
        (n, n_in) inputs.

    Returns
    -------
    np.ndarray
        (n, n_out) outputs.
    """
    u = np.asarray(u, dtype=float)
    n = u.shape[0]
    return np.stack([sum(np.convolve(u[:, j], taps[i, j])[:n] for j in range(taps.shape[1]))
                     for i in range(taps.shape[0])], axis=1)


def identify_mimo_path(recordings, inputs, outputs, taps: int,
                       max_condition: float = MAX_CONDITION) -> MimoPath:
    """A :class:`MimoPath` from one or more recordings holding every channel of the path.

    The first 70 % of each record identifies, the last 30 % gives the held-out fit per output.

    Parameters
    ----------
    recordings : sequence of Recording
        The :class:`sysid.timeseries.Recording` objects, all at one sampling rate.
    inputs : sequence of str
        Input channel names.
    outputs : sequence of str
        Output channel names (distinct from the inputs).
    taps : int
        FIR length L (samples).
    max_condition : float, optional
        Largest condition number accepted (see :func:`identify_mimo_fir`).

    Returns
    -------
    MimoPath
        Taps (n_out, n_in, L), held-out fit per output (%), condition number, units of the
        first recording, and the recordings' paths.

    Raises
    ------
    InputError
        If the channels are not distinct, a recording lacks one or has another rate, or the
        identification refuses the records (:func:`identify_mimo_fir`).
    """
    inputs, outputs = tuple(inputs), tuple(outputs)
    if len(inputs) < 1 or len(outputs) < 1 or len(set(inputs) | set(outputs)) != len(
            inputs) + len(outputs):
        raise InputError("--input and --output must name distinct channels")
    fs = recordings[0].fs_hz
    parts = []
    for rec in recordings:
        missing = [c for c in (*inputs, *outputs) if c not in rec.channels]
        if missing:
            raise InputError(f"{rec.path}: has no channel {missing[0]!r}; every file needs all "
                             f"{len(inputs)} inputs and {len(outputs)} outputs")
        if abs(rec.fs_hz - fs) > 1e-9 * fs:
            raise InputError(f"{rec.path}: sampled at {rec.fs_hz:g} Hz, "
                             f"{recordings[0].path} at {fs:g} Hz")
        parts.append((np.column_stack([rec.channel(c) for c in inputs]),
                      np.column_stack([rec.channel(c) for c in outputs])))
    splits = [round(IDENTIFICATION_FRACTION * u.shape[0]) for u, _ in parts]
    w, cond = identify_mimo_fir([(u[:s], y[:s]) for (u, y), s in zip(parts, splits,
                                                                      strict=True)],
                                taps, max_condition)
    fits = []
    for i in range(len(outputs)):
        held = [(y[s:, i], mimo_filter(w[i:i + 1], u)[s:, 0])
                for (u, y), s in zip(parts, splits, strict=True)]
        fits.append(fit_percent(np.concatenate([h[0] for h in held]),
                                np.concatenate([h[1] for h in held])))
    units = {"inputs": {c: recordings[0].units.get(c, "") for c in inputs},
             "outputs": {c: recordings[0].units.get(c, "") for c in outputs}}
    return MimoPath(fs, inputs, outputs, w, tuple(fits), cond, KIND, units,
                    tuple({"path": rec.path} for rec in recordings))


def save_mimo_path(path: str | os.PathLike, model: MimoPath) -> Path:
    """Write ``model`` as a MIMO PATH.json (atomic; each recording hashed into ``data``).

    Parameters
    ----------
    path : str or os.PathLike
        The PATH.json to write.
    model : MimoPath
        The path model.

    Returns
    -------
    Path
        The written file.

    Raises
    ------
    InputError
        If the taps are not a finite (n_out, n_in, L) array.
    """
    taps = np.asarray(model.taps, dtype=float)
    if taps.ndim != 3 or not np.all(np.isfinite(taps)):
        raise InputError(f"{path}: MIMO taps must be a finite (n_out, n_in, L) array")
    data = [{"path": d["path"], "sha256": sha256_of_file(d["path"])
             if d.get("path") and Path(d["path"]).is_file() else d.get("sha256", "")}
            for d in model.data]
    return atomic_write_json(path, {
        "kind": KIND, "method": model.method, "fs_hz": float(model.fs_hz),
        "inputs": list(model.inputs), "outputs": list(model.outputs), "taps": taps,
        "taps_shape": list(taps.shape),
        "fit_percent": [float(f) if math.isfinite(f) else None for f in model.fit_percent],
        "condition_number": model.condition_number, "units": model.units, "data": data})


def load_mimo_path(path: str | os.PathLike) -> MimoPath:
    """Read a MIMO PATH.json; any problem is a one-line InputError naming the file.

    Parameters
    ----------
    path : str or os.PathLike
        The PATH.json (``kind`` ``"mimo-fir"``).

    Returns
    -------
    MimoPath
        The path model.

    Raises
    ------
    InputError
        If the file is unreadable, not of kind ``mimo-fir``, lacks a key, has taps that are not
        finite or not of shape (outputs, inputs, L), or a non-positive ``fs_hz``.
    """
    payload = read_json(path)
    if not isinstance(payload, dict) or payload.get("kind") != KIND:
        raise InputError(f"{path}: not a MIMO PATH.json (kind {KIND!r})")
    taps = payload_taps(payload, ("fs_hz", "inputs", "outputs", "taps"), str(path),
                        "nested lists of numbers")
    inputs, outputs = tuple(payload["inputs"]), tuple(payload["outputs"])
    if taps.shape[:2] != (len(outputs), len(inputs)) or taps.ndim != 3 or not np.all(
            np.isfinite(taps)):
        raise InputError(f"{path}: taps must be finite, of shape ({len(outputs)}, "
                         f"{len(inputs)}, L), got {taps.shape}")
    fs = payload["fs_hz"]
    if isinstance(fs, bool) or not isinstance(fs, int | float) or not (math.isfinite(fs)
                                                                       and fs > 0):
        raise InputError(f"{path}: fs_hz must be a positive number")
    return MimoPath(float(fs), inputs, outputs, taps, tuple(payload.get("fit_percent") or ()),
                    float(payload.get("condition_number") or math.nan),
                    str(payload.get("method", KIND)), payload.get("units") or {},
                    tuple(payload.get("data") or ()))
