"""Controllers of the active seat: narrow-band, on-line and broadband FXLMS, LQG and FF+PI.

Each kind is one module that registers a :class:`~design.controllers.registry.ControllerKind`
(``fxlms``, ``online``, ``broadband``, ``lqg``, ``ffpi``, and the multichannel ``fxlms-mc``,
``fxlms-mc-online``, ``fxlms-broadband-mc``, ``lqg-mc``; see CONTRIBUTING.md to add one).
``design_controller(kind, secondary, primary=None, options=None, **option_values)`` designs a
controller from identified paths (``sysid.paths.PathModel`` or any object with ``taps``,
``fs_hz``, ``input``, ``output``) by the kind's default rules and returns a
:class:`Controller` whose ``kernel`` (numba) runs one sample, the same interface for every
kind: ``kernel(state, params, errors, reference, frequency_hz, commands_out)`` (a
single-channel kind is the (1, 1) case). Layouts of ``params`` and ``state`` are in
``common`` (header) and in each kind's module.
"""

from __future__ import annotations

import datetime as _dt
from importlib import metadata as _metadata

import numpy as np

from design.controllers import (  # registers the kinds
    broadband,
    broadband_mc,
    ffpi,
    fxlms,
    fxlms_mc,
    lqg,
    lqg_mc,
    online,
    online_mc,
)
from design.controllers.common import finite_number
from design.controllers.controller import Controller, plain
from design.controllers.controller_dispatch import controller_kernel
from design.controllers.registry import (
    CONTROLLER_KINDS,
    ControllerKind,
    DesignOptions,
    controller_kind,
    make_options,
    options_document,
    register_controller,
)
from seatbase.errors import InputError

__all__ = ["CONTROLLER_KINDS", "SCHEMA_VERSION", "Controller", "ControllerKind",
           "DesignOptions", "broadband", "broadband_mc", "controller_kernel",
           "design_controller", "ffpi", "fxlms", "fxlms_mc", "kinds", "lqg", "lqg_mc",
           "make_options", "online", "online_mc", "register_controller"]

SCHEMA_VERSION = 1


def kinds() -> tuple[str, ...]:
    """Names of the registered controller kinds, in the order of their codes."""
    return tuple(sorted(CONTROLLER_KINDS, key=lambda name: CONTROLLER_KINDS[name].code))


def tool_version() -> str:
    """The installed activeseat version."""
    try:
        return _metadata.version("activeseat")
    except _metadata.PackageNotFoundError:
        return "unknown"


def design_controller(kind: str, secondary, primary=None, options=None, *,
                      units: dict | None = None, provenance: dict | None = None,
                      **option_values) -> Controller:
    """Design a controller of ``kind`` on the identified ``secondary`` (and ``primary``) path.

    Parameters
    ----------
    kind : a registered controller kind (:func:`kinds`).
    secondary, primary : identified paths (S: command -> error sensor, P: base -> error).
    options : the kind's options dataclass; or give its fields as keywords
        (``frequencies_hz=[6.0]``, ``command_limit=2232.0``, ...; a keyword that is None is
        the same as not given).
    units : ``command``, ``error`` and ``reference`` units for CONTROLLER.json.
    provenance : extra provenance fields (e.g. ``inputs``: the files designed from).

    Returns
    -------
    Controller, whose document holds the options in ``design.options``. Raises InputError on
    bad input (unknown option, frequency above Nyquist, no gain at a target, ...).
    """
    spec = controller_kind(kind)
    if options is None:
        given = {k: v for k, v in option_values.items() if v is not None}
        options = make_options(spec, given, "options")
    elif option_values:
        raise InputError("options: give an options object or option keywords, not both")
    elif not isinstance(options, spec.options):
        raise InputError(f"options: {kind} takes {spec.options.__name__}, "
                         f"got {type(options).__name__}")
    taps = np.asarray(getattr(secondary, "taps", []), dtype=float).ravel()
    if taps.size == 0:
        raise InputError("secondary: the path has no taps")
    fs = float(secondary.fs_hz)
    if primary is not None and float(primary.fs_hz) != fs:
        raise InputError(f"primary: fs_hz {primary.fs_hz} differs from the secondary's {fs}")
    finite_number(options.command_limit, "command_limit", positive=True)
    coefficients, notes = spec.design(secondary, primary, options)
    weight_limit = options.weight_limit
    if weight_limit is None:
        weight_limit = spec.default_weight_limit(coefficients, options)
    units = units or {}
    document = {
        "schema_version": SCHEMA_VERSION,
        "format": "activeseat-controller",
        "controller": kind,
        "fs_hz": fs,
        "inputs": {
            "error": {"name": str(getattr(secondary, "output", "error")),
                      "unit": units.get("error", "m/s^2")},
            "reference": {"used": spec.uses_reference,
                          "name": str(getattr(primary, "input", "base_accel")),
                          "unit": units.get("reference", "m/s^2")},
            "frequency_hz": {"used": bool(spec.tracks_frequency(options)),
                             "name": "fundamental", "unit": "Hz"},
        },
        "output": {"name": str(getattr(secondary, "input", "command")),
                   "unit": units.get("command", "N")},
        "limits": {
            "command_limit": float(options.command_limit),
            "error_limit": float(options.error_limit),
            "weight_limit": float(weight_limit),
            "watchdog_shrink": float(options.watchdog_shrink),
        },
        "coefficients": coefficients,
        "design": {**notes, "options": options_document(options)},
        "provenance": {
            "tool": "activeseat",
            "tool_version": tool_version(),
            "created_utc": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "inputs": [],
            "secondary_data_sha256": str(getattr(secondary, "sha256", "")),
            **(provenance or {}),
        },
    }
    if spec.channels == "multi":
        document["channels"] = channels_block(secondary, primary)
    return Controller(plain(document))


def channels_block(secondary, primary=None) -> dict:
    """The ``channels`` block of a multichannel CONTROLLER.json: error and command names (from
    the path's ``outputs``/``inputs`` when it has them, else error_0.., command_0..) and the
    reference names (the primary path's inputs, when given)."""
    n_err, n_cmd = np.shape(secondary.taps)[:2]
    errors = tuple(getattr(secondary, "outputs", ()) or ())
    commands = tuple(getattr(secondary, "inputs", ()) or ())
    block = {"errors": list(errors) if len(errors) == n_err else
             [f"error_{i}" for i in range(n_err)],
             "commands": list(commands) if len(commands) == n_cmd else
             [f"command_{j}" for j in range(n_cmd)]}
    if primary is not None and getattr(primary, "inputs", None):
        block["references"] = list(primary.inputs)
    return block
