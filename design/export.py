"""CONTROLLER.json (the canonical, versioned controller file), its checks, C header and .mat.

``write_controller(path, controller)`` validates and writes the document atomically;
``load_controller(path)`` reads it back and refuses, with a one-line InputError naming the
field, a file that is truncated or not JSON, has another ``schema_version``, misses a field,
holds NaN or infinity anywhere, has mismatched shapes (tap counts, matrix sizes), an unstable
LQG closed loop or an unstable lead-lag. ``c_header(controller)`` and ``mat_dict(controller)``
carry the same numbers (the flat ``params`` / initial ``state`` the kernels and the C runtime
use, and the named coefficients) as a C99 header and a MATLAB .mat file.
"""

from __future__ import annotations

import io
import json
import math
import os
import re
from pathlib import Path

import jsonschema
import numpy as np
import scipy.io

from design.controllers import (
    CONTROLLER_KINDS,
    SCHEMA_VERSION,
    Controller,
    controller_kind,
    design_controller,
    kinds,
    plain,
)
from design.controllers.common import LAYOUT_VERSION
from design.controllers.schema_gen import SCHEMA_PATH, with_kinds
from seatbase.errors import InputError
from seatbase.files import (
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_text,
    read_json,
    sha256_of_file,
)

FORMATS = ("c-header", "mat")


def schema() -> dict:
    """The JSON Schema of CONTROLLER.json for the registered controller kinds.

    The shipped file (``SCHEMA_PATH``, generated from the registry by
    :mod:`design.controllers.schema_gen`) holds the built-in kinds; a kind registered elsewhere
    (a plug-in, a script) is added from the registry, validated by its own
    ``coefficients_schema`` and options.
    """
    document = json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))
    return with_kinds(document, (CONTROLLER_KINDS[name] for name in kinds()))


def _field(path) -> str:
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def _non_finite(value, path=()):
    """Return the path of the first non-finite number in ``value``, or None."""
    if isinstance(value, float) and not math.isfinite(value):
        return path
    if isinstance(value, dict):
        for key, item in value.items():
            found = _non_finite(item, (*path, key))
            if found is not None:
                return found
    if isinstance(value, list):
        for index, item in enumerate(value):
            found = _non_finite(item, (*path, index))
            if found is not None:
                return found
    return None


def validate_document(document, where: str = "controller") -> None:
    """Raise InputError (one line, naming the field) unless the document passes the schema."""
    if not isinstance(document, dict):
        raise InputError(f"{where}: expected a JSON object")
    version = document.get("schema_version")
    if version is None:
        raise InputError(f"{where}: schema_version: is missing")
    if version != SCHEMA_VERSION:
        raise InputError(
            f"{where}: schema_version: {version!r} is not supported (this tool reads "
            f"{SCHEMA_VERSION})"
        )
    bad = _non_finite(document)
    if bad is not None:
        raise InputError(f"{where}: {_field(bad)}: NaN or infinity is not allowed")
    validator = jsonschema.Draft202012Validator(schema())
    errors = sorted(validator.iter_errors(document), key=lambda e: (len(e.absolute_path), e.path))
    if errors:
        error = jsonschema.exceptions.best_match(errors)
        message = error.message.replace("\n", " ")
        if len(message) > 160:
            message = message[:157] + "..."
        raise InputError(f"{where}: {_field(error.absolute_path)}: {message}")


def design_from_files(kind: str, secondary_path, primary_path=None, **options) -> Controller:
    """Design a ``kind`` controller from PATH.json files (``sysid.paths``).

    The command, error and reference units come from the recordings the paths were identified
    on (when they can be read), the provenance holds each file's path and sha256, and
    ``options`` go to :func:`design.controllers.design_controller`.
    """
    from sysid.paths import load_path

    inputs = [{"role": "secondary", "path": str(secondary_path),
               "sha256": sha256_of_file(secondary_path)}]
    if primary_path:
        inputs.append({"role": "primary", "path": str(primary_path),
                       "sha256": sha256_of_file(primary_path)})
    if controller_kind(kind).channels == "multi":
        return _design_multichannel(kind, secondary_path, primary_path, inputs, options)
    secondary = load_path(secondary_path)
    primary = load_path(primary_path) if primary_path else None
    recorded = _recorded_units(secondary)
    units = {}
    if recorded.get(secondary.input):
        units["command"] = recorded[secondary.input]
    if recorded.get(secondary.output):
        units["error"] = recorded[secondary.output]
    if primary is not None and _recorded_units(primary).get(primary.input):
        units["reference"] = _recorded_units(primary)[primary.input]
    controller = design_controller(kind, secondary, primary, units=units,
                                   provenance={"inputs": inputs}, **options)
    document = controller.config
    document["design"]["secondary_phase_uncertainty"] = secondary_phase_uncertainty(
        secondary, _target_frequencies(document["coefficients"]))
    return Controller(document)


def _design_multichannel(kind: str, secondary_path, primary_path, inputs: list,
                         options: dict) -> Controller:
    """A multichannel kind from MIMO PATH.json files (:func:`sysid.mimo.load_mimo_path`)."""
    from sysid.mimo import load_mimo_path

    secondary = load_mimo_path(secondary_path)
    primary = load_mimo_path(primary_path) if primary_path else None
    controller = design_controller(kind, secondary, primary, provenance={"inputs": inputs},
                                   **options)
    document = controller.config
    document["design"]["secondary_phase_uncertainty"] = {
        "available": False, "reason": "a multichannel S_hat (the per-path phase uncertainty "
        "is not computed; see the conditioning in the design notes)"}
    return Controller(document)


PHASE_LIMIT_DEG = 90.0          # FXLMS converges while |phase(S / S_hat)| < 90 deg at a tone
PHASE_MARGIN_WARNING_DEG = 30.0


def _target_frequencies(coefficients: dict) -> list[float]:
    """The controller's target frequencies (Hz), when it has fixed or nominal ones."""
    if coefficients.get("frequencies_hz") is not None:
        return [float(f) for f in np.atleast_1d(coefficients["frequencies_hz"])]
    if coefficients.get("design_frequency_hz") is not None:
        return [float(coefficients["design_frequency_hz"])]
    if coefficients.get("harmonics") is not None and coefficients.get("fundamental_hz"):
        return [float(h) * float(coefficients["fundamental_hz"])
                for h in coefficients["harmonics"]]
    return []


def secondary_phase_uncertainty(secondary, frequencies_hz: list[float]) -> dict:
    """The 95 % phase uncertainty of S_hat at each target, from the coherence of the
    identification recording (``sysid.spectra.phase_confidence_deg``), and the margin it leaves
    to the 90 deg FXLMS limit. ``available`` is False (with the reason) when the recording
    cannot be read or the controller has no fixed targets."""
    from sysid.lab_files import read_measurement
    from sysid.spectra import phase_confidence_deg

    source = getattr(secondary, "data_path", "")
    if not frequencies_hz:
        return {"available": False, "reason": "no fixed target frequencies"}
    if not source or not Path(source).is_file():
        return {"available": False, "reason": f"identification recording {source!r} not found"}
    try:
        recording = read_measurement(source, [secondary.input, secondary.output])
        result = phase_confidence_deg(recording.channel(secondary.input),
                                      recording.channel(secondary.output), recording.fs_hz,
                                      frequencies_hz)
    except InputError as error:
        return {"available": False, "reason": str(error)}
    margins = [PHASE_LIMIT_DEG - u for u in result["phase_uncertainty_deg"]]
    return {"available": True, **result, "margin_to_90_deg": margins,
            "warning": min(margins) < PHASE_MARGIN_WARNING_DEG}


def _recorded_units(model) -> dict:
    """Units of a path's channels from its recording (empty if it cannot be read)."""
    from sysid.timeseries import read_recording

    source = getattr(model, "data_path", "")
    if not source or not Path(source).is_file():
        return {}
    try:
        units = read_recording(source).units
    except InputError:
        return {}
    return {k: v for k, v in units.items() if v}


def load_controller(path: str | os.PathLike) -> Controller:
    """Read, validate and build the controller of a CONTROLLER.json; InputError if it fails."""
    name = str(path)
    document = read_json(path)
    validate_document(document, name)
    return Controller(document, name)


def controller_from_document(document: dict, where: str = "controller") -> Controller:
    """Validate ``document`` (a CONTROLLER.json object) and build its controller."""
    document = plain(document)
    validate_document(document, where)
    return Controller(document, where)


def write_controller(path: str | os.PathLike, controller: Controller) -> Path:
    """Validate the controller's document (schema and a rebuild) and write it atomically."""
    document = controller.config
    controller_from_document(document, str(path))
    return atomic_write_json(path, document)


# ------------------------------------------------------------------------------ C header
def _c_number(x: float) -> str:
    if math.isnan(x):
        return "NAN"
    if math.isinf(x):
        raise InputError("export: refusing to write infinity to a C header")
    text = repr(float(x))
    return text if ("." in text or "e" in text or "n" in text) else text + ".0"


def _c_array(name: str, values) -> str:
    values = np.asarray(values, dtype=float).ravel()
    body = ",\n".join(
        "    " + ", ".join(_c_number(v) for v in values[i : i + 4])
        for i in range(0, values.size, 4)
    )
    return f"static const double {name}[{values.size}] = {{\n{body}\n}};\n"


def _c_name(text: str) -> str:
    return re.sub(r"[^0-9A-Za-z]+", "_", text).strip("_").upper()


def named_arrays(controller: Controller) -> dict[str, np.ndarray]:
    """The named coefficient arrays (numbers only) of the controller, flattened."""
    out: dict[str, np.ndarray] = {}

    def walk(prefix: str, value):
        if isinstance(value, dict):
            for key, item in value.items():
                walk(f"{prefix}_{key}" if prefix else key, item)
            return
        if isinstance(value, bool) or value is None or isinstance(value, str):
            return
        array = np.asarray(value, dtype=float)
        out[prefix] = array

    walk("", controller.config["coefficients"])
    return out


def _channels_comment(controller: Controller) -> str:
    names = {key: ", ".join(v).replace("*/", "") for key, v in controller.channel_names.items()}
    return f"/* errors: {names['errors']}; commands: {names['commands']} */"


def c_header(controller: Controller) -> str:
    """Return a C99 header with the controller's flat arrays and named coefficients."""
    doc = controller.config
    guard = "ACTIVESEAT_CONTROLLER_H"
    lines = [
        "/* activeseat controller coefficients, generated from CONTROLLER.json: do not edit.",
        f" * controller: {doc['controller']}, schema_version {doc['schema_version']},"
        f" tool {doc['provenance'].get('tool_version', '')}",
        f" * command: {doc['output']['name']} [{doc['output']['unit']}],"
        f" error: {doc['inputs']['error']['name']} [{doc['inputs']['error']['unit']}]",
        " * AS_PARAMS and AS_STATE_INIT are the flat arrays of design/controllers (layouts in",
        " * their docstrings); design/c/activeseat_runtime.c runs them. */",
        f"#ifndef {guard}",
        f"#define {guard}",
        "#include <math.h>",
        "",
        f"#define AS_CONTROLLER \"{doc['controller']}\"",
        f"#define AS_KIND {int(controller.params[0])}",
        f"#define AS_LAYOUT_VERSION {LAYOUT_VERSION}",
        f"#define AS_SCHEMA_VERSION {doc['schema_version']}",
        f"#define AS_FS_HZ {_c_number(controller.fs_hz)}",
        f"#define AS_COMMAND_LIMIT {_c_number(doc['limits']['command_limit'])}",
        f"#define AS_ERROR_LIMIT {_c_number(doc['limits']['error_limit'])}",
        f"#define AS_WEIGHT_LIMIT {_c_number(doc['limits']['weight_limit'])}",
        f"#define AS_WATCHDOG_SHRINK {_c_number(doc['limits']['watchdog_shrink'])}",
        f"#define AS_N_ERR {controller.channel_counts[0]}",
        f"#define AS_N_CMD {controller.channel_counts[1]}",
        f"#define AS_N_REF {controller.reference_count}",
        *([_channels_comment(controller)] if controller.multichannel else []),
        f"#define AS_PARAMS_LEN {controller.params.size}",
        f"#define AS_STATE_LEN {controller.initial_state.size}",
        "",
        _c_array("AS_PARAMS", controller.params),
        _c_array("AS_STATE_INIT", controller.initial_state),
    ]
    for name, values in named_arrays(controller).items():
        cname = "AS_COEF_" + _c_name(name)
        lines.append(f"#define {cname}_LEN {values.size}")
        lines.append(_c_array(cname, values))
    lines.append(f"#endif /* {guard} */")
    return "\n".join(lines) + "\n"


def mat_dict(controller: Controller) -> dict:
    """Return the variables of the .mat export (flat arrays, limits and named coefficients)."""
    doc = controller.config
    out = {
        "controller": doc["controller"],
        "schema_version": float(doc["schema_version"]),
        "fs_hz": float(controller.fs_hz),
        "params": controller.params.copy(),
        "state_init": controller.initial_state.copy(),
        "limits": {k: float(v) for k, v in doc["limits"].items()},
        "command_unit": doc["output"]["unit"],
        "error_unit": doc["inputs"]["error"]["unit"],
    }
    for name, values in named_arrays(controller).items():
        out["coef_" + re.sub(r"[^0-9A-Za-z_]", "_", name)] = values
    return out


def export(controller: Controller, fmt: str, path: str | os.PathLike) -> Path:
    """Write the controller as ``fmt`` ("c-header" or "mat") to ``path`` atomically."""
    if fmt == "c-header":
        return atomic_write_text(path, c_header(controller))
    if fmt == "mat":
        buffer = io.BytesIO()
        scipy.io.savemat(buffer, mat_dict(controller), long_field_names=True)
        return atomic_write_bytes(path, buffer.getvalue())
    raise InputError(f"--format: must be one of {', '.join(FORMATS)}, got {fmt!r}")
