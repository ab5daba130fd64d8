"""Step-size, weight and bound rules for the adaptive controllers, from the identified S_hat.

Narrow-band FXLMS (section 7.7). With unit sin/cos references each filtered reference has power
|S_hat(f)|^2 / 2 and, with S_hat = S, both eigenvalues of the 2x2 filtered-reference correlation
equal |S_hat(f)|^2 / 2, so a sub-controller's weight error decays like
(1 - mu |S_hat(f)|^2 / 2)^n. The default rule picks a convergence time constant tau (s):

    mu_k = alpha / |S_hat(f_k)|^2,   alpha = 2 / (tau fs)

and the kernel applies it on-line as mu_k(n) = alpha / (x'_k0(n)^2 + x'_k1(n)^2 + floor)
(the instantaneous filtered-reference power equals |S_hat(f_k)|^2 in steady state), so the rule
keeps holding when the tracked frequency moves or S_hat is updated on line. The eq. 7.21 bound
with L = 2 weights and P_x' = |S_hat|^2 / 2 is mu < 2 / |S_hat(f)|^2, i.e. alpha < 2: the rule
is inside it whenever tau fs > 1.

Broadband FXLMS (FIR of Lw taps on the measured reference): normalised step
mu(n) = mu_bar / (Lw P_x'(n) + floor), eq. 7.21 bound mu_bar < 2; an absolute step mu is checked
against 2 / (Lw P_x') with P_x' = reference_rms^2 sum(S_hat^2) (white reference).

On-line rule (the cancellation's time constant on a plant that runs the thesis-level on-line
identification, :func:`rig_online_time_constant_s`): the thesis's rig step sizes (section 8.2,
Tables 8.1-8.3) are absolute steps in the rig's signal scaling, whose reference amplitude A is
not given (eq. 7.37-7.38; A^2 multiplies the rate, eq. 7.46). All of them are in the SAME
scaling, though, so their ratios are known: a step mu_k at f_k on path p converges with time
constant tau_k = 2 / (mu_k A^2 |S_p(f_k)|^2 fs), and relative to the off-line 6 Hz step of
section 8.2 on path 1 (5e-3, the run the validated twin is calibrated on) A drops out:

    tau_k = tau_off mu_anchor |S_1(6 Hz)|^2 / (mu_k |S_p(f_k)|^2),

with tau_off the workbench's off-line rule (:data:`DEFAULT_TIME_CONSTANT_S`, which stands for
that anchor step). The rule is the geometric mean of tau_k over every on-line cancellation step
of the rig (section 8.2 both paths, Table 8.1 on-line, Tables 8.2 and 8.3: 23 steps), each on
the path it was used on, one time constant for every tone (the thesis retuned its steps per
tone and per switch; a fixed rule does not). It needs |S_p| of the rig: on the validated twin
the value is derived from its identified paths (:func:`design.plants.twin_validation.
derive_online_time_constant_s`) and shipped in ``rig_twin.toml``.

The thesis's own step sizes (Tables 7.1, 8.1-8.3 and section 8.2) are available by name; they
were tuned for the thesis's rig and signal scaling, so they are checked against the bound of
the S_hat at hand like any other absolute step.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pandas as pd

from design.controllers.common import response_at
from seatbase.errors import InputError
from seatbase.shipped import dataset_path

DEFAULT_TIME_CONSTANT_S = 0.25
# The rig's on-line cancellation steps and the path each was used on (thesis 8.2-8.4), and the
# off-line step that stands for the workbench's off-line rule (section 8.2, path 1, 6 Hz)
RIG_ONLINE_TABLES = {"section-8.2-sp1-online": 1, "section-8.2-sp2-online": 2,
                     "table-8.1-online": 1, "table-8.2": 1, "table-8.3": 2}
RIG_ANCHOR = ("section-8.2-sp1-offline", 6.0, 1)
NO_GAIN_FRACTION = 1e-3

THESIS_STEP_SIZES_CSV = "thesis_step_sizes.csv"


@functools.cache
def thesis_step_sizes() -> dict[str, dict[float, float]]:
    """The thesis's step sizes by table name and frequency (Hz), from the shipped
    ``datasets/thesis_step_sizes.csv`` (Tables 7.1, 8.1-8.3 and sections 7.8.1, 8.2)."""
    table = pd.read_csv(dataset_path(THESIS_STEP_SIZES_CSV))
    out: dict[str, dict[float, float]] = {}
    for row in table.itertuples(index=False):
        out.setdefault(str(row.name), {})[float(row.frequency_hz)] = float(row.step_size)
    return out


def alpha_for_time_constant(time_constant_s: float, fs_hz: float) -> float:
    """Return alpha = 2 / (tau fs), the normalised narrow-band step for time constant tau."""
    if not time_constant_s * fs_hz > 1.0:
        raise InputError(f"time_constant_s: must exceed one sample, got {time_constant_s:g}")
    return 2.0 / (time_constant_s * fs_hz)


def rig_online_time_constant_s(gain2, offline_time_constant_s: float = DEFAULT_TIME_CONSTANT_S
                                ) -> float:
    """The on-line rule's time constant (s) from the rig's step sizes (see module).

    Parameters
    ----------
    gain2 : callable (path, frequency_hz) -> |S_path(f)|^2 of the rig's secondary path
        ``path`` (1: seat pan, 2: dummy shoulder), in any one scaling.
    offline_time_constant_s : the time constant that stands for the anchor step.
    """
    table, anchor_f, anchor_path = RIG_ANCHOR
    anchor = thesis_step_sizes()[table][anchor_f] * gain2(anchor_path, anchor_f)
    logs = [math.log(offline_time_constant_s * anchor / (mu * gain2(path, f)))
            for name, path in RIG_ONLINE_TABLES.items()
            for f, mu in thesis_step_sizes()[name].items()]
    return math.exp(sum(logs) / len(logs))


def secondary_gain(taps: np.ndarray, fs_hz: float, frequencies_hz) -> np.ndarray:
    """Return |S_hat(f)| at each frequency."""
    return np.abs(response_at(taps, fs_hz, frequencies_hz))


def check_frequencies(frequencies_hz, fs_hz: float, field: str = "frequencies_hz") -> np.ndarray:
    """Return the frequencies as an array; InputError if empty, non-positive or >= Nyquist."""
    f = np.atleast_1d(np.asarray(frequencies_hz, dtype=float))
    if f.ndim != 1 or f.size == 0:
        raise InputError(f"{field}: give at least one frequency")
    if not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise InputError(f"{field}: frequencies must be finite and > 0 Hz")
    nyquist = 0.5 * fs_hz
    if np.any(f >= nyquist):
        bad = float(f[f >= nyquist][0])
        raise InputError(f"{field}: {bad:g} Hz is at or above the Nyquist rate {nyquist:g} Hz")
    return f


def check_gain(taps: np.ndarray, fs_hz: float, frequencies_hz, field: str = "frequencies_hz"):
    """InputError if |S_hat| at a target frequency is below 1e-3 of its peak (no gain there)."""
    grid = np.linspace(0.0, 0.5 * fs_hz, 2049)
    peak = float(np.max(secondary_gain(taps, fs_hz, grid)))
    gains = secondary_gain(taps, fs_hz, frequencies_hz)
    for f, g in zip(np.atleast_1d(frequencies_hz), gains, strict=True):
        if not g > NO_GAIN_FRACTION * peak:
            raise InputError(
                f"{field}: the secondary path has no gain at {f:g} Hz "
                f"(|S_hat| = {g:.3g}, below {NO_GAIN_FRACTION:g} of its peak {peak:.3g})"
            )
    return gains


def narrowband_bound(taps: np.ndarray, fs_hz: float, frequencies_hz) -> np.ndarray:
    """Eq. 7.21 bound on the absolute step of each two-weight sub-controller: 2 / |S_hat(f)|^2."""
    return 2.0 / secondary_gain(taps, fs_hz, frequencies_hz) ** 2


def narrowband_default_steps(
    taps: np.ndarray, fs_hz: float, frequencies_hz, time_constant_s: float
) -> np.ndarray:
    """The rule mu_k = alpha / |S_hat(f_k)|^2 (absolute steps at the design frequencies)."""
    alpha = alpha_for_time_constant(time_constant_s, fs_hz)
    return alpha / secondary_gain(taps, fs_hz, frequencies_hz) ** 2


def check_narrowband_steps(
    steps, taps: np.ndarray, fs_hz: float, frequencies_hz, field: str = "step_size"
) -> np.ndarray:
    """Return the absolute steps (one per frequency); InputError if any is <= 0 or above 7.21."""
    f = np.atleast_1d(np.asarray(frequencies_hz, dtype=float))
    mu = np.atleast_1d(np.asarray(steps, dtype=float))
    if mu.size == 1:
        mu = np.full(f.size, float(mu[0]))
    if mu.size != f.size:
        raise InputError(f"{field}: give one step size or one per frequency ({f.size})")
    if not np.all(np.isfinite(mu)) or np.any(mu <= 0):
        raise InputError(f"{field}: step sizes must be finite and > 0")
    bound = narrowband_bound(taps, fs_hz, f)
    for fk, mk, bk in zip(f, mu, bound, strict=True):
        if mk >= bk:
            raise InputError(
                f"{field}: {mk:g} at {fk:g} Hz is above the eq. 7.21 stability bound "
                f"2/|S_hat|^2 = {bk:.3g}"
            )
    return mu


def thesis_steps(table: str, frequencies_hz) -> np.ndarray:
    """Return the thesis's step size for each frequency from table ``table`` (see module)."""
    tables = thesis_step_sizes()
    if table not in tables:
        names = ", ".join(tables)
        raise InputError(f"step_size: unknown thesis table {table!r} (one of {names})")
    entries = tables[table]
    out = []
    for f in np.atleast_1d(frequencies_hz):
        if float(f) not in entries:
            raise InputError(f"step_size: {table} has no step size for {float(f):g} Hz")
        out.append(entries[float(f)])
    return np.array(out)


def broadband_bound(filter_taps: int, taps: np.ndarray, reference_rms: float) -> float:
    """Eq. 7.21 bound 2 / (Lw P_x') for an absolute broadband step, white reference."""
    power = reference_rms**2 * float(np.sum(np.asarray(taps) ** 2))
    return 2.0 / (filter_taps * power)
