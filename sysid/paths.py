"""Identified path models (primary P, secondary S): the PATH.json file and its Python form.

PATH.json keys: ``kind`` ("fir" or "modal"), ``method`` (how it was identified), ``fs_hz``,
``input``, ``output`` (channel names), ``taps`` (the discrete FIR equivalent, always present;
taps[0] multiplies the current input sample), ``modes`` (modal only: ``frequency_hz``,
``damping``, ``gain`` lists of equal length; the continuous model is
sum_k gain_k w_k^2 / (s^2 + 2 damping_k w_k s + w_k^2) e^{-s delay_s} with w_k = 2 pi f_k,
sampled through a zero-order hold), ``delay_s``, ``fit_percent`` (held-out output fit,
100 (1 - ||y - y_hat|| / ||y - mean y||)) and ``data`` (``path``, ``sha256`` of the recording).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fitting.errors import InputError
from fitting.files import atomic_write_json, read_json, sha256_of_file

KINDS = ("fir", "modal")
MODE_KEYS = ("frequency_hz", "damping", "gain")


@dataclass(frozen=True)
class PathModel:
    """One identified path; see the module docstring for the meaning of each field."""

    kind: str
    fs_hz: float
    input: str
    output: str
    taps: np.ndarray
    modes: dict[str, list[float]] | None = None
    delay_s: float = 0.0
    fit_percent: float = float("nan")
    sha256: str = ""
    method: str = ""
    data_path: str = ""


def validate_path_model(model: PathModel, where: str = "path model") -> None:
    """Raise InputError unless the model is usable (finite taps, positive rate, sane modes)."""
    if model.kind not in KINDS:
        raise InputError(f"{where}: kind {model.kind!r} is not one of {', '.join(KINDS)}")
    fs_ok = isinstance(model.fs_hz, int | float) and math.isfinite(model.fs_hz)
    if not (fs_ok and model.fs_hz > 0):
        raise InputError(f"{where}: fs_hz must be a positive number, got {model.fs_hz!r}")
    taps = np.asarray(model.taps)
    if taps.ndim != 1 or taps.size == 0 or not np.all(np.isfinite(taps)):
        raise InputError(f"{where}: taps must be a non-empty list of finite numbers")
    if not np.any(taps):
        raise InputError(f"{where}: taps are all zero")
    if not (isinstance(model.delay_s, int | float) and math.isfinite(model.delay_s)) or (
        model.delay_s < 0
    ):
        raise InputError(f"{where}: delay_s must be a finite number >= 0, got {model.delay_s!r}")
    if model.kind == "modal":
        modes = model.modes
        if not isinstance(modes, dict) or any(k not in modes for k in MODE_KEYS):
            raise InputError(f"{where}: modal model needs modes with frequency_hz, damping, gain")
        try:
            f, z, g = (np.asarray(modes[k], dtype=float).ravel() for k in MODE_KEYS)
        except (TypeError, ValueError):
            raise InputError(f"{where}: modes must hold lists of numbers") from None
        if not (f.size == z.size == g.size >= 1):
            raise InputError(f"{where}: modes lists must have equal non-zero lengths")
        if not (np.all(np.isfinite(f)) and np.all(f > 0)):
            raise InputError(f"{where}: modes.frequency_hz must be finite and positive")
        if not (np.all(np.isfinite(z)) and np.all(z > 0)):
            raise InputError(f"{where}: modes.damping must be finite and positive")
        if not np.all(np.isfinite(g)):
            raise InputError(f"{where}: modes.gain must be finite")


def save_path(
    path: str | os.PathLike, model: PathModel, data_path: str | os.PathLike | None = None
) -> Path:
    """Validate and write ``model`` as PATH.json (atomic); ``data_path`` is hashed into ``data``."""
    validate_path_model(model, str(path))
    source = str(data_path) if data_path is not None else model.data_path
    digest = sha256_of_file(source) if source and Path(source).is_file() else model.sha256
    payload = {
        "kind": model.kind,
        "method": model.method or model.kind,
        "fs_hz": float(model.fs_hz),
        "input": model.input,
        "output": model.output,
        "taps": np.asarray(model.taps, dtype=float),
        "fit_percent": float(model.fit_percent) if math.isfinite(model.fit_percent) else None,
        "delay_s": float(model.delay_s),
        "data": {"path": source, "sha256": digest},
    }
    if model.kind == "modal":
        payload["modes"] = {k: [float(v) for v in model.modes[k]] for k in MODE_KEYS}
    return atomic_write_json(path, payload)


def load_path(path: str | os.PathLike) -> PathModel:
    """Read and validate a PATH.json; any problem is an InputError naming the file."""
    name = str(path)
    payload = read_json(path)
    if not isinstance(payload, dict):
        raise InputError(f"{name}: expected a JSON object")
    for key in ("kind", "fs_hz", "input", "output", "taps"):
        if key not in payload:
            raise InputError(f"{name}: key {key!r} is missing")
    try:
        taps = np.asarray(payload["taps"], dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name}: taps must be a list of numbers") from None
    data = payload.get("data") or {}
    delay = payload.get("delay_s", 0.0)
    fit = payload.get("fit_percent")
    model = PathModel(
        kind=payload["kind"],
        fs_hz=payload["fs_hz"],
        input=str(payload["input"]),
        output=str(payload["output"]),
        taps=taps,
        modes=payload.get("modes"),
        delay_s=delay if isinstance(delay, int | float) else math.nan,
        fit_percent=float(fit) if isinstance(fit, int | float) else float("nan"),
        sha256=str(data.get("sha256", "")),
        method=str(payload.get("method", payload["kind"])),
        data_path=str(data.get("path", "")),
    )
    validate_path_model(model, name)
    return model
