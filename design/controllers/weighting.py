"""Comfort weighting inside a controller: an ISO 2631-1 weighting as a run-time IIR filter.

A controller with a ``comfort_weighting`` carries the digital weighting of
:mod:`sysid.iso2631` (``name``, e.g. "Wk"; ``sos``, its second-order sections at the
controller's rate, scipy layout [b0, b1, b2, 1, a1, a2]) in its coefficients, so that
CONTROLLER.json records which weighting the design minimises and the C runtime can run it.

Flat layout (any kernel that weights a signal): in ``params``, [p0] the number of sections K,
then 5 values per section (b0, b1, b2, a1, a2); in ``state``, 2 values per section and per
filtered signal (the transposed direct form II delays z1, z2, as scipy's ``sosfilt``):

    y = b0 x + z1,   z1 <- b1 x - a1 y + z2,   z2 <- b2 x - a2 y,

section after section. K = 0 passes the signal through unchanged (not a single operation).

Narrow-band controllers take per-tone weights instead (:func:`tone_steps`): the cost
sum_k |W(f_k)|^2 |e_k|^2, the weighted error's power at the tones, has the raw gradient times
|W(f_k)|^2, so each tone's step is multiplied by its weight squared (``tone_weights`` |W(f_k)|
of the analog weighting at the design frequencies, written to the coefficients).
"""

from __future__ import annotations

import numpy as np
import scipy.signal

from design.controllers import rules
from design.controllers.common import finite_array
from seatbase.errors import InputError
from seatbase.kernel_cache import cached_kernel
from sysid import iso2631

SECTION_PARAMS = 5
SECTION_STATE = 2


def weighting_coefficients(name: str | None, fs_hz: float) -> dict | None:
    """The ``comfort_weighting`` block of a design at ``fs_hz`` (None: no weighting)."""
    if name is None:
        return None
    iso2631.check_name(name)
    return {"name": name, "sos": iso2631.sos(name, fs_hz)}


def check_weighting(value, where: str) -> np.ndarray:
    """The sections (K x 6) of a ``comfort_weighting`` block (None: 0 sections); InputError
    for an unknown name, a bad shape, a0 != 1 or an unstable section."""
    if value is None:
        return np.zeros((0, 6))
    if not isinstance(value, dict) or set(value) != {"name", "sos"}:
        raise InputError(f"{where}: expected null or a table with name and sos")
    iso2631.check_name(value["name"])
    sos = finite_array(value["sos"], f"{where}.sos", ndim=2)
    if sos.shape[1] != 6:
        raise InputError(f"{where}.sos: expected rows of 6 (b0 b1 b2 a0 a1 a2), got {sos.shape}")
    if np.any(sos[:, 3] != 1.0):
        raise InputError(f"{where}.sos: every section must have a0 = 1")
    for i, row in enumerate(sos):
        if np.any(np.abs(np.roots(row[3:])) >= 1.0):
            raise InputError(f"{where}.sos[{i}]: the section is unstable (pole on or outside "
                             "the unit circle)")
    return sos


def weighting_params(sos: np.ndarray) -> list[float]:
    """The params slots of the weighting: K, then b0, b1, b2, a1, a2 per section."""
    out = [float(sos.shape[0])]
    for row in sos:
        out += [float(row[0]), float(row[1]), float(row[2]), float(row[4]), float(row[5])]
    return out


def gain_at(value: dict | None, fs_hz: float, frequency_hz) -> np.ndarray:
    """|W(f)| of the digital weighting block ``value`` at ``frequency_hz`` (1 without one)."""
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    if value is None:
        return np.ones(f.size)
    return np.abs(iso2631.digital_response(value["name"], fs_hz, f))


@cached_kernel()
def sos_step(params, p0, state, s0, x):
    """Filter one sample ``x`` through the sections at params[p0:] with delays at state[s0:]."""
    count = int(params[p0])
    y = x
    for i in range(count):
        p = p0 + 1 + SECTION_PARAMS * i
        s = s0 + SECTION_STATE * i
        u = y
        y = params[p] * u + state[s]
        state[s] = params[p + 1] * u - params[p + 3] * y + state[s + 1]
        state[s + 1] = params[p + 2] * u - params[p + 4] * y
    return y


def state_space(sos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(A, B, C, D) of the digital weighting ``sos`` as a cascade of its sections (two states
    each, section i's output drives section i + 1): y(n) = C x(n) + D e(n),
    x(n+1) = A x(n) + B e(n)."""
    a = np.zeros((0, 0))
    b = np.zeros(0)
    c = np.zeros(0)
    d = 1.0
    for row in np.asarray(sos, dtype=float):
        a_i, b_i, c_i, d_i = scipy.signal.tf2ss(row[:3], row[3:])
        b_i, c_i, d_i = np.ravel(b_i), np.ravel(c_i), float(np.ravel(d_i)[0])
        # the section's input is the cascade's output so far: C x + D e
        a = np.block([[a, np.zeros((a.shape[0], 2))], [np.outer(b_i, c), a_i]])
        b = np.concatenate([b, b_i * d])
        c = np.concatenate([d_i * c, c_i])
        d = d_i * d
    return a, b, c, d


def tone_steps(name: str | None, steps: np.ndarray, normalised: bool, frequencies_hz, taps,
               fs_hz: float, rule: str) -> tuple[np.ndarray, np.ndarray | None, str]:
    """(steps, tone weights |W(f_k)| or None, rule text) of a narrow-band design with the
    per-tone weights of weighting ``name`` (None: unchanged); absolute steps are checked
    against eq. 7.21 again."""
    if name is None:
        return steps, None, rule
    if frequencies_hz is None:
        raise InputError("comfort_weighting: needs the design frequencies (frequencies_hz, "
                         "or harmonics with fundamental_hz)")
    weights = iso2631.weighting_gain(name, frequencies_hz)
    steps = steps * weights**2
    if not normalised:
        steps = rules.check_narrowband_steps(steps, taps, fs_hz, frequencies_hz, "step_size")
    return steps, weights, f"{rule}; times |{name}(f_k)|^2 (comfort weighting)"
