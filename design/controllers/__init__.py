"""Controllers of the active seat: narrow-band, on-line and broadband FXLMS, LQG and FF+PI.

``design_controller(kind, secondary, primary=None, ...)`` designs a controller from identified
paths (``sysid.paths.PathModel`` or any object with ``taps``, ``fs_hz``, ``input``, ``output``)
by the documented default rules, and returns a :class:`Controller` whose ``kernel`` (numba)
runs one sample: ``kernel(state, params, error, reference, frequency_hz) -> command``.
Layouts of ``params`` and ``state`` are in ``common`` (header) and in each kind's module.
"""

from __future__ import annotations

import datetime as _dt
from importlib import metadata as _metadata

import numpy as np

from design.controllers import broadband, ffpi, fxlms, lqg, online, rules
from design.controllers.controller import KINDS, Controller, plain
from design.controllers.kernel import controller_kernel
from fitting.errors import InputError

__all__ = ["KINDS", "SCHEMA_VERSION", "Controller", "controller_kernel", "design_controller"]

SCHEMA_VERSION = 1
DEFAULT_ERROR_LIMIT = 100.0


def tool_version() -> str:
    """The installed activeseat version."""
    try:
        return _metadata.version("activeseat")
    except _metadata.PackageNotFoundError:
        return "unknown"


def design_controller(
    kind: str,
    secondary,
    primary=None,
    frequencies_hz=None,
    harmonics=None,
    step_size=None,
    force_limit_n: float = 1116.0,
    *,
    fundamental_hz: float | None = None,
    time_constant_s: float = rules.DEFAULT_TIME_CONSTANT_S,
    leakage: float = 1e-6,
    error_limit: float = DEFAULT_ERROR_LIMIT,
    weight_limit: float | None = None,
    watchdog_shrink: float = 0.0,
    aux_noise_error_rms: float = 0.02,
    noise_seed: int = 1,
    online_overrides: dict | None = None,
    filter_taps: int = 128,
    reference_rms: float = 1.0,
    lqg_rho: float = lqg.DEFAULT_RHO,
    ffpi_settings: str = "rule",
    units: dict | None = None,
    provenance: dict | None = None,
) -> Controller:
    """Design a controller of ``kind`` on the identified ``secondary`` (and ``primary``) path.

    ``frequencies_hz`` fixed target frequencies, or ``harmonics`` of a measured fundamental
    (``frequency_hz`` at run time; ``fundamental_hz`` a nominal one used for checks and until a
    measurement arrives). ``step_size`` None for the default rule (``rules``), a number or one
    per frequency (absolute steps, checked against eq. 7.21) or a thesis table name.
    ``force_limit_n`` the command limit (in the command unit). ``units`` may give
    ``command``, ``error`` and ``reference`` units. Raises InputError on bad input.
    """
    if kind not in KINDS:
        raise InputError(f"controller: unknown controller {kind!r} (one of {', '.join(KINDS)})")
    taps = np.asarray(getattr(secondary, "taps", []), dtype=float).ravel()
    if taps.size == 0:
        raise InputError("secondary: the path has no taps")
    fs = float(secondary.fs_hz)
    if primary is not None and float(primary.fs_hz) != fs:
        raise InputError(f"primary: fs_hz {primary.fs_hz} differs from the secondary's {fs}")
    if not force_limit_n > 0:
        raise InputError(f"limits_force_n: must be > 0, got {force_limit_n}")
    if kind in ("fxlms", "fxlms-online"):
        coefficients, notes = fxlms.design_narrowband(
            secondary, frequencies_hz, harmonics, step_size,
            fundamental_hz=fundamental_hz, time_constant_s=time_constant_s, leakage=leakage,
        )
        if kind == "fxlms-online":
            block = online.default_online_block(taps, aux_noise_error_rms, noise_seed)
            block.update(online_overrides or {})
            coefficients["online"] = block
        default_wmax = 10.0 * force_limit_n
    elif kind == "fxlms-broadband":
        if frequencies_hz is not None or harmonics is not None:
            raise InputError("frequencies_hz: fxlms-broadband takes no target frequencies")
        coefficients, notes = broadband.design_broadband(
            secondary, step_size, filter_taps=filter_taps, reference_rms=reference_rms,
            leakage=leakage,
        )
        default_wmax = 10.0 * force_limit_n / reference_rms
    elif kind == "lqg":
        if harmonics is not None:
            raise InputError("harmonics: lqg needs fixed --frequencies")
        if step_size is not None:
            raise InputError("step_size: lqg has no step size")
        coefficients, notes = lqg.design_lqg(
            secondary, primary, frequencies_hz, time_constant_s=time_constant_s, rho=lqg_rho,
            reference_rms=reference_rms,
        )
        default_wmax = 1e3 * (error_limit + force_limit_n)
    else:
        if harmonics is not None or step_size is not None:
            raise InputError("ffpi: takes --frequencies only (no harmonics, no step size)")
        coefficients, notes = ffpi.design_ffpi(
            secondary, primary, frequencies_hz, settings=ffpi_settings
        )
        ki = coefficients["pi"]["ki"]
        default_wmax = max(1e3 * force_limit_n, 1e3 * error_limit,
                           10.0 * force_limit_n / ki if ki > 0 else 0.0)
    units = units or {}
    uses_reference = kind in ("fxlms-broadband", "ffpi")
    uses_frequency = coefficients.get("mode") == "harmonics"
    document = {
        "schema_version": SCHEMA_VERSION,
        "format": "activeseat-controller",
        "controller": kind,
        "fs_hz": fs,
        "inputs": {
            "error": {"name": str(getattr(secondary, "output", "error")),
                      "unit": units.get("error", "m/s^2")},
            "reference": {"used": uses_reference,
                          "name": str(getattr(primary, "input", "base_accel")),
                          "unit": units.get("reference", "m/s^2")},
            "frequency_hz": {"used": uses_frequency, "name": "fundamental", "unit": "Hz"},
        },
        "output": {"name": str(getattr(secondary, "input", "command")),
                   "unit": units.get("command", "N")},
        "limits": {
            "command_limit": float(force_limit_n),
            "error_limit": float(error_limit),
            "weight_limit": float(weight_limit if weight_limit is not None else default_wmax),
            "watchdog_shrink": float(watchdog_shrink),
        },
        "coefficients": coefficients,
        "design": notes,
        "provenance": {
            "tool": "activeseat",
            "tool_version": tool_version(),
            "created_utc": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "inputs": [],
            "secondary_data_sha256": str(getattr(secondary, "sha256", "")),
            **(provenance or {}),
        },
    }
    return Controller(plain(document))
