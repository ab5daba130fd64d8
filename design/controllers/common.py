"""Flat-array layout shared by every controller kernel, the watchdog, and input checks.

Every controller keeps its constants in ``params`` and everything it changes in ``state`` (both
1-D float64). The C99 runtime in ``design/c`` mirrors these offsets exactly.

``params`` header (all kinds), slots 0-7
    [0] kind code (each kind's ``CODE``, see ``registry``), [1] layout
    version, [2] fs_hz, [3] command limit (|u| <= limit, the actuator limit, command unit),
    [4] error limit (|e| above it is a watchdog event), [5] weight limit (an adaptive weight,
    LQG state estimate or PI integrator whose magnitude exceeds it is a watchdog event),
    [6] watchdog shrink factor (on an event the weights are multiplied by it: 0 = reset,
    0 < s < 1 = leak), [7] reserved (0).
Multichannel kinds (``ControllerKind.channels == "multi"``) keep their channel counts at
    [8] n_err (errors in), [9] n_cmd (commands out), and those that read references
    (``uses_reference``) [10] n_ref.
``state`` header (all kinds), slots 0-1
    [0] watchdog events since the last reset, [1] samples processed since the last reset.

A watchdog event is one sample at which the controller found a non-finite input, an error
beyond the error limit, or a non-finite or oversized weight; the weights are then shrunk (or
reset) and that sample does not adapt. Non-finite numbers never reach the output: the command
is always finite and within the command limit.
"""

from __future__ import annotations

import math

import numpy as np

from seatbase.errors import InputError
from seatbase.kernel_cache import cached_kernel

LAYOUT_VERSION = 2

P_KIND, P_VERSION, P_FS, P_UMAX, P_EMAX, P_WMAX, P_SHRINK = 0, 1, 2, 3, 4, 5, 6
P_HEADER = 8
P_NERR, P_NCMD, P_NREF = 8, 9, 10
S_EVENTS, S_COUNT = 0, 1
S_HEADER = 2

TWO_PI = 6.283185307179586


def header_params(code: int, fs_hz: float, limits: dict) -> list[float]:
    """Return the eight header slots of ``params`` for kernel ``code`` and ``limits``."""
    return [
        float(code),
        float(LAYOUT_VERSION),
        float(fs_hz),
        float(limits["command_limit"]),
        float(limits["error_limit"]),
        float(limits["weight_limit"]),
        float(limits["watchdog_shrink"]),
        0.0,
    ]


@cached_kernel()
def error_ok(params, error):
    """True when the error is finite and within the error limit (NaN-safe)."""
    return abs(error) <= params[P_EMAX]


@cached_kernel()
def first_reference(reference):
    """The first channel of a reference row (n_ref,) (NaN when there is none): what a kind
    that reads one reference takes from the array interface."""
    if reference.size > 0:
        return reference[0]
    return math.nan


@cached_kernel()
def reference_inputs(state, params, error, reference):
    """Count one sample of a kernel driven by the reference accelerometer; return the
    reference (0 if it is not finite) and whether both it and the error are usable."""
    state[S_COUNT] += 1.0
    if abs(reference) < math.inf:
        return reference, error_ok(params, error)
    return 0.0, False


@cached_kernel()
def trip(state, params, lo, hi):
    """Count one watchdog event and shrink (or reset) state[lo:hi]; non-finite values -> 0."""
    state[S_EVENTS] += 1.0
    shrink = params[P_SHRINK]
    for i in range(lo, hi):
        w = state[i] * shrink
        if abs(w) < math.inf:
            state[i] = w
        else:
            state[i] = 0.0


@cached_kernel()
def weights_bad(state, params, lo, hi):
    """True when any of state[lo:hi] is non-finite or above the weight limit."""
    limit = params[P_WMAX]
    for i in range(lo, hi):
        if not abs(state[i]) <= limit:
            return True
    return False


@cached_kernel()
def clip(params, u):
    """Limit the command to +-command limit (a non-finite command becomes 0)."""
    limit = params[P_UMAX]
    if not abs(u) < math.inf:
        return 0.0
    if u > limit:
        return limit
    if u < -limit:
        return -limit
    return u


# ------------------------------------------------------------------ validation helpers
def finite_number(value, field: str, *, positive: bool = False, nonneg: bool = False) -> float:
    """Return ``value`` as a float or raise InputError naming ``field``."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise InputError(f"{field}: expected a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise InputError(f"{field}: must be finite, got {number}")
    if positive and not number > 0:
        raise InputError(f"{field}: must be > 0, got {number:g}")
    if nonneg and number < 0:
        raise InputError(f"{field}: must be >= 0, got {number:g}")
    return number


def finite_array(value, field: str, *, shape: tuple | None = None, ndim: int = 1) -> np.ndarray:
    """Return ``value`` as a finite float array of the given shape, or raise InputError."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{field}: expected numbers") from None
    if array.ndim != ndim:
        raise InputError(f"{field}: expected a {ndim}-D array, got shape {array.shape}")
    if shape is not None and array.shape != shape:
        raise InputError(f"{field}: expected shape {shape}, got {array.shape}")
    if array.size == 0:
        raise InputError(f"{field}: is empty")
    if not np.all(np.isfinite(array)):
        raise InputError(f"{field}: contains NaN or infinity")
    return array


def steps_and_leakage(coefficients: dict, count: int, where: str,
                      per: str) -> tuple[np.ndarray, np.ndarray]:
    """The narrow-band ``step_sizes`` (> 0) and ``leakage`` (in [0, 1)), ``count`` of each
    (one per ``per``: the targets' name in the message); InputError naming the field."""
    steps = finite_array(coefficients.get("step_sizes"), f"{where}.step_sizes")
    leak = finite_array(coefficients.get("leakage"), f"{where}.leakage")
    for name, arr in (("step_sizes", steps), ("leakage", leak)):
        if arr.size != count:
            raise InputError(f"{where}.{name}: has {arr.size} entries for {count} {per}")
    if np.any(steps <= 0):
        raise InputError(f"{where}.step_sizes: must be > 0")
    if np.any(leak < 0) or np.any(leak >= 1):
        raise InputError(f"{where}.leakage: must be in [0, 1)")
    return steps, leak


def check_limits(limits: dict, where: str = "limits") -> dict:
    """Validate the limits block (command, error, weight limits, watchdog shrink)."""
    out = {}
    for key in ("command_limit", "error_limit", "weight_limit"):
        if key not in limits:
            raise InputError(f"{where}.{key}: is missing")
        out[key] = finite_number(limits[key], f"{where}.{key}", positive=True)
    shrink = finite_number(limits.get("watchdog_shrink"), f"{where}.watchdog_shrink", nonneg=True)
    if shrink >= 1.0:
        raise InputError(f"{where}.watchdog_shrink: must be in [0, 1), got {shrink:g}")
    out["watchdog_shrink"] = shrink
    return out


def response_at(taps: np.ndarray, fs_hz: float, frequency_hz) -> np.ndarray:
    """Frequency response sum_k taps[k] exp(-j 2 pi f k / fs) of an FIR at ``frequency_hz``."""
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    k = np.arange(np.asarray(taps).size)
    return np.exp(-2j * np.pi * np.outer(f, k) / fs_hz) @ np.asarray(taps, dtype=float)
