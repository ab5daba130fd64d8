"""The effort weight: one penalty on command power, read by each controller kind in its terms.

Every kind that takes the option ``effort_weight`` minimises

    J = E[e^2] + beta E[u^2],   beta = rho min_k |S_hat(f_k)|^2,

with rho the dimensionless ``effort_weight`` and S_hat(f_k) the secondary path at the target
frequencies (error unit per command unit), so that rho means the same on every plant and in
every command unit: at a tone where |S_hat| is the smallest the optimum W = -S* D /
(|S|^2 + beta) leaves rho / (1 + rho) of the disturbance (20 log10((1 + rho) / rho) dB of
attenuation) and 1 / (1 + rho) of the unweighted command amplitude.

- LQG (:mod:`design.controllers.lqg`): the LQR cost sum e^2 + r u^2 with r = beta.
- Narrow-band FXLMS (:mod:`design.controllers.fxlms`): the leaky update
  w <- (1 - gamma) w - mu x' e is the stochastic-gradient step (mu/2 on J) of J: with unit
  sin/cos references E[u^2] = |w|^2 / 2, so grad J = 2 E[x' e] + beta w and the leakage of
  sub-controller m is gamma_m = mu_m beta / 2 (mu_m its absolute step; with the normalised
  rule mu_m = alpha / |S_hat(f_m)|^2 at the design frequency). The leakage is fixed at
  design: a tracked frequency that moves far from the design frequency keeps the leakage of
  the design frequency.
"""

from __future__ import annotations

import numpy as np

from design.controllers import rules
from seatbase.errors import InputError


def command_power_weight(effort_weight: float, gains) -> float:
    """beta = rho min_k |S_hat(f_k)|^2 (error unit^2 per command unit^2) for rho >= 0."""
    rho = effort_weight
    if isinstance(rho, bool) or not isinstance(rho, int | float) or not (
            np.isfinite(rho) and rho >= 0.0):
        raise InputError(f"effort_weight: must be a finite number >= 0, got {effort_weight!r}")
    return float(rho) * float(np.min(np.asarray(gains, dtype=float))) ** 2


def effort_leakage(effort_weight: float, absolute_steps, gains) -> tuple[np.ndarray, float]:
    """(leakage gamma_m = mu_m beta / 2 per sub-controller, beta) of a narrow-band FXLMS
    with absolute steps ``absolute_steps`` and |S_hat| ``gains`` at its targets."""
    beta = command_power_weight(effort_weight, gains)
    leak = 0.5 * np.asarray(absolute_steps, dtype=float) * beta
    if np.any(leak >= 1.0):
        raise InputError(f"effort_weight: {effort_weight:g} gives a leakage of "
                         f"{np.max(leak):.3g} per sample (must be < 1): use a smaller weight")
    return leak, beta


def narrowband_leakage(leakage: float, default_leakage: float, effort_weight, steps,
                       normalised: bool, design_f, taps, fs_hz: float):
    """(leakage per sub-controller, design notes) of a narrow-band design: the ``leakage``
    option when ``effort_weight`` is None, else the effort weight's (:func:`effort_leakage`;
    ``leakage`` must then be left at ``default_leakage``)."""
    if effort_weight is None:
        return np.full(np.asarray(steps).size, float(leakage)), {}
    if leakage != default_leakage:
        raise InputError("effort_weight: sets the leakage; give one of leakage and "
                         "effort_weight, not both")
    if design_f is None:
        raise InputError("effort_weight: needs the design frequencies (frequencies_hz, or "
                         "harmonics with a fundamental_hz)")
    gains = rules.secondary_gain(taps, fs_hz, design_f)
    absolute = steps / gains**2 if normalised else steps
    leak, beta = effort_leakage(effort_weight, absolute, gains)
    return leak, {"effort_weight": float(effort_weight), "command_power_weight": beta,
                  "effort_rule": "leakage = mu beta / 2, beta = effort_weight "
                                 "min|S_hat(f_k)|^2 (cost E[e^2] + beta E[u^2])"}
