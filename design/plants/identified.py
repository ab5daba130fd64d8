"""The ``identified`` plant: a user's seat from its identified paths (PLANT.toml).

A PLANT.toml names the identified paths (PATH.json of ``activeseat identify``; paths relative to
the TOML file)::

    kind = "identified"
    secondary = "S.json"        # command -> error sensor (FIR or modal: its taps are used)
    primary = "P.json"          # base (reference) accelerometer -> error sensor
    command_limit = 2232.0      # in S's input unit
    sensor_noise_rms = 0.003    # m/s^2 at the error sensor (default: from P's residual)
    secondary_true = "S2.json"  # optional: the loop runs on this path, designs use `secondary`

The plant is linear: error = P base + S_true command + white sensor noise, with one sensor,
``error``. The designs (and the benchmark) use ``secondary`` and ``primary`` as the model, so
nothing is identified again. A loop reads the error at sample n and the command it computes
acts from then on, so a path's first tap (the response within the sample it is applied, zero
for a sampled system with converter delay) is applied one sample late: the simulated taps are
``[0, h0 + h1, h2, ...]``. Without ``sensor_noise_rms`` the noise is the r.m.s. residual of P
on its own recording (``data.path`` of P.json), y - P base.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np

from design.noise import gaussian_pair
from design.plants.base import Plant, PlantKind, register_plant
from seatbase.errors import InputError
from seatbase.files import read_text
from seatbase.kernel_cache import cached_kernel

CODE = 3
KEYS = {"kind", "secondary", "primary", "command_limit", "sensor_noise_rms", "secondary_true",
        "description"}
# pstate: [0] ring position, [1:3] noise generator, then the base ring (Lp), command ring (Ls).
# pparams: [0] Lp, [1] Ls, [2] noise r.m.s., then the simulated taps of P (Lp), S (Ls).
ST_POS, ST_RNG, ST_RINGS = 0, 1, 3
PR_LP, PR_LS, PR_NOISE, PR_TAPS = 0, 1, 2, 3


@cached_kernel()
def identified_kernel(pstate, pparams, base_accel_m_s2, command, outputs_out):
    """Advance the identified plant one sample; ``outputs_out[0]`` = error at n+1.

    error = P base + S_true command (the simulated taps, see the module docstring) plus white
    noise of r.m.s. ``pparams[PR_NOISE]`` (m/s^2).

    Parameters
    ----------
    pstate : np.ndarray
        Flat float64 plant state (mutated in place).
    pparams : np.ndarray
        Flat float64 plant constants.
    base_accel_m_s2 : float
        Base acceleration of sample n (m/s^2), held over [n, n+1).
    command : float
        Command of sample n (the plant's command unit), held over [n, n+1).
    outputs_out : np.ndarray
        Receives the sensor values sampled at n+1.
    """
    lp = int(pparams[PR_LP])
    ls = int(pparams[PR_LS])
    pos = int(pstate[ST_POS])
    pstate[ST_RINGS + pos % lp] = base_accel_m_s2
    pstate[ST_RINGS + lp + pos % ls] = command
    y = 0.0
    # taps[j] multiplies the input j samples before the one being read out (n + 1)
    for j in range(1, lp):
        y += pparams[PR_TAPS + j] * pstate[ST_RINGS + (pos + 1 - j) % lp]
    for j in range(1, ls):
        y += pparams[PR_TAPS + lp + j] * pstate[ST_RINGS + lp + (pos + 1 - j) % ls]
    pstate[ST_POS] = float(pos + 1)
    noise = pparams[PR_NOISE]
    if noise > 0.0:
        g, _ = gaussian_pair(pstate, ST_RNG)
        y += noise * g
    outputs_out[0] = y


def simulated_taps(taps: np.ndarray) -> np.ndarray:
    """The taps the plant realises: ``[0, h0 + h1, h2, ...]`` (see the module docstring).

    Parameters
    ----------
    taps : np.ndarray
        An identified path's FIR taps h (output unit per input unit).

    Returns
    -------
    np.ndarray
        (max(len(h), 2),) taps applied one sample late.
    """
    h = np.asarray(taps, dtype=float)
    out = np.zeros(max(h.size, 2))
    out[1] = h[0] + (h[1] if h.size > 1 else 0.0)
    out[2:h.size] = h[2:]
    return out


def _path(raw: dict, key: str, folder: Path, where: str):
    from sysid.paths import load_path

    if not isinstance(raw.get(key), str):
        raise InputError(f"{where}: {key}: expected a PATH.json file name")
    path = (folder / raw[key]).resolve()
    if not path.is_file():
        raise InputError(f"{where}: {key}: {path} not found")
    return load_path(path)


def residual_rms(primary) -> float:
    """R.m.s. of y - P base on P's own recording (InputError if it cannot be read).

    Parameters
    ----------
    primary : PathModel
        The identified primary path (its ``data_path``, ``input``, ``output`` and ``taps``).

    Returns
    -------
    float
        The residual's r.m.s. in P's output unit (m/s^2).

    Raises
    ------
    InputError
        If the recording is not named, missing or unreadable, or lacks P's channels.
    """
    from sysid.lab_files import read_measurement

    source = primary.data_path
    if not source or not Path(source).is_file():
        raise InputError(f"sensor_noise_rms: not given, and P's recording {source!r} is not "
                         "readable to estimate it")
    recording = read_measurement(source, [primary.input, primary.output])
    x = recording.channel(primary.input)
    y = recording.channel(primary.output)
    fitted = np.convolve(x, np.asarray(primary.taps, dtype=float))[: x.size]
    return float(np.sqrt(np.mean((y - fitted) ** 2)))


def _number(raw: dict, key: str, where: str) -> float:
    value = raw[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(f"{where}: {key}: expected a finite number, got {value!r}")
    return float(value)


def read_plant_file(file: str | Path) -> dict:
    """The checked contents of a PLANT.toml.

    Parameters
    ----------
    file : str or Path
        The PLANT.toml (format in the module docstring; paths relative to it).

    Returns
    -------
    dict
        ``secondary``, ``primary``, ``secondary_true`` (PathModel objects; ``secondary_true``
        is ``secondary`` when not given), ``command_limit`` (S's input unit),
        ``sensor_noise_rms`` (m/s^2; from P's residual when not given) and ``description``.

    Raises
    ------
    InputError
        If the file is not valid TOML, has an unknown key, a ``kind`` other than
        ``"identified"``, misses ``secondary``, ``primary`` or ``command_limit``, names a
        PATH.json that is missing or unreadable, mixes sampling rates, has a non-positive
        command limit, a negative or non-numeric noise level, or the noise cannot be estimated.
    """
    path = Path(file)
    where = str(path)
    try:
        raw = tomllib.loads(read_text(path))
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"{where}: not valid TOML ({error})") from None
    unknown = sorted(set(raw) - KEYS)
    if unknown:
        raise InputError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(sorted(KEYS))})")
    if raw.get("kind") != "identified":
        raise InputError(f"{where}: kind: must be \"identified\", got {raw.get('kind')!r}")
    for key in ("secondary", "primary", "command_limit"):
        if key not in raw:
            raise InputError(f"{where}: {key}: is missing")
    folder = path.resolve().parent
    out = {"secondary": _path(raw, "secondary", folder, where),
           "primary": _path(raw, "primary", folder, where)}
    out["secondary_true"] = (_path(raw, "secondary_true", folder, where)
                             if "secondary_true" in raw else out["secondary"])
    fs = float(out["secondary"].fs_hz)
    for key in ("primary", "secondary_true"):
        if float(out[key].fs_hz) != fs:
            raise InputError(f"{where}: {key}: sampled at {out[key].fs_hz:g} Hz, secondary at "
                             f"{fs:g} Hz (the rates must agree)")
    out["command_limit"] = _number(raw, "command_limit", where)
    if out["command_limit"] <= 0:
        raise InputError(f"{where}: command_limit: must be > 0")
    if "sensor_noise_rms" in raw:
        out["sensor_noise_rms"] = _number(raw, "sensor_noise_rms", where)
        if out["sensor_noise_rms"] < 0:
            raise InputError(f"{where}: sensor_noise_rms: must be >= 0")
    else:
        out["sensor_noise_rms"] = residual_rms(out["primary"])
    out["description"] = str(raw.get("description", f"identified from {path.name}"))
    return out


def identified_plant(file: str | Path) -> Plant:
    """Build the identified plant of a PLANT.toml (see the module docstring).

    Parameters
    ----------
    file : str or Path
        The PLANT.toml.

    Returns
    -------
    Plant
        The plant: one sensor ``error``, the command unit S's input unit, ``design_paths`` the
        file's S and P, ``true_secondary_taps`` the simulated taps of ``secondary_true``.

    Raises
    ------
    InputError
        As :func:`read_plant_file`.
    """
    spec = read_plant_file(file)
    p_taps = simulated_taps(spec["primary"].taps)
    s_taps = simulated_taps(spec["secondary_true"].taps)
    params = np.concatenate([[p_taps.size, s_taps.size, spec["sensor_noise_rms"]], p_taps,
                             s_taps])
    secondary = spec["secondary"]
    return Plant(
        name="identified",
        code=CODE,
        fs_hz=float(secondary.fs_hz),
        sensor_names=("error",),
        command_unit=str(secondary.units.get(secondary.input, "")),
        command_limit=spec["command_limit"],
        kernel=identified_kernel,
        params=params,
        initial_state=np.zeros(ST_RINGS + p_taps.size + s_taps.size),
        identification_command_rms=1.0,
        sensor_noise_rms=spec["sensor_noise_rms"],
        noise_state_index=ST_RNG,
        design_paths=(replace(secondary, output="error"), replace(spec["primary"],
                                                                  output="error")),
        true_secondary_taps=s_taps,
        description={"file": str(Path(file).resolve()), "description": spec["description"],
                     "secondary_true_differs": spec["secondary_true"] is not secondary},
    )


KIND = register_plant(PlantKind("identified", identified_plant,
                                "a user's seat from identified S and P (PLANT.toml)"))
