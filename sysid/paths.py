"""Identified path models (primary P, secondary S): the PATH.json file and its Python form.

PATH.json keys: ``kind`` ("fir" or "modal"), ``method`` (how it was identified), ``fs_hz``,
``input``, ``output`` (channel names), ``taps`` (the discrete FIR equivalent, always present;
taps[0] multiplies the current input sample), ``modes`` (modal only: ``frequency_hz``,
``damping``, ``gain`` lists of equal length; the continuous model is
sum_k gain_k w_k^2 / (s^2 + 2 damping_k w_k s + w_k^2) e^{-s delay_s} with w_k = 2 pi f_k,
sampled through a zero-order hold), ``delay_s``, ``fit_percent`` (held-out output fit,
100 (1 - ||y - y_hat|| / ||y - mean y||)) and ``data`` (``path``, ``sha256`` of the recording).

Keys added by the modal identification of lightly damped structures (``sysid.modal_frf``;
readers that do not know them keep working): ``model_form`` ("pole-residue": the continuous
model is then sum_k r_k / (s - lambda_k) + conj, plus residual terms, see ``sysid.modal_frf``,
and ``gain`` is each mode's term at s = 0), ``outputs`` (all outputs fitted with common poles;
``output``, ``taps``, ``gain`` and ``fit_percent`` are those of the first), ``taps_by_output``,
``units`` (``input``, ``outputs`` name -> unit, ``gain`` of ``output``), ``band_hz``,
``estimation`` (FRF estimator and settings; ``refinement``: which refinement was kept,
``frequency-ml`` or ``output-error``, and both candidates' validation scores), and in
``modes``: ``frequency_std_hz``, ``damping_std``, ``gain_std`` (standard uncertainties; also
written by ``modal-oe``), ``gain_by_output``, ``gain_std_by_output``, ``residue_re_by_output``,
``residue_im_by_output`` (name -> list per mode), ``residual_high_by_output`` and
``residual_low_by_output`` (name -> number).

``validation`` (every method; per output, ``sysid.path_validation``): ``fit_percent`` on the
held-out data, ``whiteness`` and ``input_residual`` (statistic, 99 % limit, passed), the
``noise_model`` the residual was prewhitened with, ``tests_passed`` (the names of the residual
tests that passed) and ``passed`` (both did).

``nonlinear_distortion`` (a record of multisine realisations, ``sysid.bla``): the distortion
level of the BLA of ``output`` over the design's band (``sysid.bla.distortion_summary``: the
nonlinear std over |BLA| in dB, median and max, its test against the noise, the detection
lines), with ``grid``, ``realisations``, ``periods_used`` and, for several outputs,
``by_output``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from seatbase.errors import InputError
from seatbase.files import atomic_write_json, read_json, sha256_of_file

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
    outputs: tuple[str, ...] = ()
    units: dict = field(default_factory=dict)
    band_hz: tuple[float, float] | None = None
    estimation: dict = field(default_factory=dict)
    validation: list = field(default_factory=list)
    taps_by_output: dict = field(default_factory=dict)
    model_form: str = ""
    nonlinear_distortion: dict = field(default_factory=dict)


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
        for key in ("frequency_std_hz", "damping_std", "gain_std"):
            if key in modes:
                try:
                    extra = np.asarray(modes[key], dtype=float).ravel()
                except (TypeError, ValueError):
                    raise InputError(f"{where}: modes.{key} must be a list of numbers") from None
                if extra.size != f.size or not np.all(np.isfinite(extra) & (extra >= 0)):
                    raise InputError(f"{where}: modes.{key} must hold {f.size} finite numbers"
                                     " >= 0")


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
        payload["modes"].update({k: v for k, v in model.modes.items() if k not in MODE_KEYS})
    optional = {"model_form": model.model_form, "outputs": list(model.outputs),
                "taps_by_output": model.taps_by_output, "units": model.units,
                "band_hz": list(model.band_hz) if model.band_hz else None,
                "estimation": model.estimation, "validation": model.validation,
                "nonlinear_distortion": model.nonlinear_distortion}
    payload.update({k: v for k, v in optional.items() if v})
    return atomic_write_json(path, payload)


def payload_taps(payload: dict, keys: tuple[str, ...], name: str, described: str) -> np.ndarray:
    """The taps of a PATH.json ``payload`` (file ``name``) as floats, once every one of ``keys``
    is found; InputError (one line) naming the missing key, or saying taps must be
    ``described``."""
    for key in keys:
        if key not in payload:
            raise InputError(f"{name}: key {key!r} is missing")
    try:
        return np.asarray(payload["taps"], dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name}: taps must be {described}") from None


def load_path(path: str | os.PathLike) -> PathModel:
    """Read and validate a PATH.json; any problem is an InputError naming the file."""
    name = str(path)
    payload = read_json(path)
    if not isinstance(payload, dict):
        raise InputError(f"{name}: expected a JSON object")
    if payload.get("kind") == "mimo-fir":
        raise InputError(f"{name}: a MIMO PATH.json (read it with sysid.mimo.load_mimo_path)")
    taps = payload_taps(payload, ("kind", "fs_hz", "input", "output", "taps"), name,
                        "a list of numbers")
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
        outputs=tuple(payload.get("outputs") or (str(payload["output"]),)),
        units=payload.get("units") or {},
        band_hz=tuple(payload["band_hz"]) if payload.get("band_hz") else None,
        estimation=payload.get("estimation") or {},
        validation=payload.get("validation") or [],
        taps_by_output=payload.get("taps_by_output") or {},
        model_form=str(payload.get("model_form", "")),
        nonlinear_distortion=payload.get("nonlinear_distortion") or {},
    )
    validate_path_model(model, name)
    return model
