"""Broadband FIR FXLMS on the measured reference (thesis section 7.3, eq. 7.23-7.26).

The reference x(n) (base acceleration) drives an adaptive FIR W of Lw taps; the filtered
reference x'(n) = sum_k S_hat[k] x(n-k) drives the update (error convention e = d + S u):

    w_k <- (1 - gamma) w_k - mu(n) e(n) x'(n-k),   u(n) = sum_k w_k x(n-k),

with mu(n) = mu (absolute) or mu_bar / (Lw P_x'(n) + floor), P_x'(n) = lambda P_x'(n-1) +
(1 - lambda) x'(n)^2 (normalised, the default; eq. 7.21 bound mu_bar < 2).

Comfort weighting (``comfort_weighting`` = "Wk", ...; :mod:`design.controllers.weighting`):
the digital ISO 2631-1 weighting W filters both the error and the filtered reference,
e_w = W e and x'_w = W x' = (W S_hat) x, and the update uses them in place of e and x',
so the weights descend the mean square of the WEIGHTED error (the filtered-x gradient of
E[e_w^2] with e_w = W d + (W S) u); the normalisation uses the power of x'_w. The same filter
(its own delays) runs on both signals; without a weighting nothing changes.

Kind-specific ``params``: [8] Lw, [9] Ls (S_hat taps), [10] normalised (0/1), [11] mu or mu_bar,
[12] 1 - gamma, [13] lambda, [14] floor, [15 : 15+Ls] S_hat taps, [15+Ls] K (weighting
sections, 0 for none) and 5 K section coefficients.
Kind-specific ``state``: [2] x ring index, [3] x' ring index, [4] P_x', [5 : 5+Lw] weights,
then the x ring (length Nx = max(Lw, Ls)), the x' ring (length Lw, the weighted x'), newest
at its index, then the weighting's delays on the error (2 K) and on x' (2 K). On a watchdog
sample (non-finite reference or bad error) the error's weighting does not advance.
A non-finite reference is a watchdog event (0 is pushed instead).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from design.controllers import rules
from design.controllers.common import (
    clip,
    finite_array,
    finite_number,
    first_reference,
    header_params,
    reference_inputs,
    trip,
    weights_bad,
)
from design.controllers.registry import ControllerKind, DesignOptions, register_controller
from design.controllers.weighting import (
    SECTION_STATE,
    check_weighting,
    sos_step,
    weighting_coefficients,
    weighting_params,
)
from seatbase.errors import InputError
from seatbase.kernel_cache import cached_kernel
from sysid import iso2631

CODE = 3  # kernel code of fxlms-broadband (params[0])

BB_LW, BB_LS, BB_NORM, BB_MU, BB_KEEP, BB_LAMBDA, BB_FLOOR, BB_TAPS = 8, 9, 10, 11, 12, 13, 14, 15
ST_PX, ST_PF, ST_POW, ST_W = 2, 3, 4, 5


@cached_kernel()
def broadband_kernel(state, params, errors, reference, frequency_hz, commands_out):
    """Broadband FXLMS: the kernel (array interface, the (1, 1) case)."""
    commands_out[0] = broadband_sample(state, params, errors[0], first_reference(reference),
                                      frequency_hz)


@cached_kernel()
def broadband_sample(state, params, error, reference, frequency_hz):
    """One sample of the broadband FXLMS: one error in, the limited command out."""
    lw = int(params[BB_LW])
    ls = int(params[BB_LS])
    nx = max(lw, ls)
    x_ring = ST_W + lw
    f_ring = x_ring + nx
    w0 = BB_TAPS + ls
    e_delays = f_ring + lw
    f_delays = e_delays + SECTION_STATE * int(params[w0])
    x, ok = reference_inputs(state, params, error, reference)
    if not ok:
        trip(state, params, ST_W, ST_W + lw)
    px = int(state[ST_PX]) + 1
    if px >= nx:
        px = 0
    state[ST_PX] = px
    state[x_ring + px] = x
    xf = 0.0
    j = px
    for k in range(ls):
        xf += params[BB_TAPS + k] * state[x_ring + j]
        j -= 1
        if j < 0:
            j = nx - 1
    xf = sos_step(params, w0, state, f_delays, xf)
    pf = int(state[ST_PF]) + 1
    if pf >= lw:
        pf = 0
    state[ST_PF] = pf
    state[f_ring + pf] = xf
    lam = params[BB_LAMBDA]
    state[ST_POW] = lam * state[ST_POW] + (1.0 - lam) * xf * xf
    if ok:
        mu = params[BB_MU]
        if params[BB_NORM] != 0.0:
            mu = mu / (lw * state[ST_POW] + params[BB_FLOOR])
        g = mu * sos_step(params, w0, state, e_delays, error)
        keep = params[BB_KEEP]
        j = pf
        for k in range(lw):
            state[ST_W + k] = keep * state[ST_W + k] - g * state[f_ring + j]
            j -= 1
            if j < 0:
                j = lw - 1
    y = 0.0
    j = px
    for k in range(lw):
        y += state[ST_W + k] * state[x_ring + j]
        j -= 1
        if j < 0:
            j = nx - 1
    if weights_bad(state, params, ST_W, ST_W + lw):
        trip(state, params, ST_W, ST_W + lw)
        return 0.0
    return clip(params, y)


def step_settings(coefficients: dict, where: str) -> tuple[bool, float, float, float, float]:
    """The broadband kinds' checked step block: (step_normalized, step_size, leakage,
    power_forgetting, normalization_floor); InputError naming the field."""
    normalised = coefficients.get("step_normalized")
    if not isinstance(normalised, bool):
        raise InputError(f"{where}.step_normalized: must be true or false")
    mu = finite_number(coefficients.get("step_size"), f"{where}.step_size", positive=True)
    if normalised and mu >= 2.0:
        raise InputError(f"{where}.step_size: normalised step {mu:g} is not below 2 (eq. 7.21)")
    leak = finite_number(coefficients.get("leakage"), f"{where}.leakage", nonneg=True)
    lam = finite_number(coefficients.get("power_forgetting"), f"{where}.power_forgetting",
                        nonneg=True)
    floor = finite_number(coefficients.get("normalization_floor"),
                          f"{where}.normalization_floor", positive=True)
    if leak >= 1.0 or lam >= 1.0:
        raise InputError(f"{where}: leakage and power_forgetting must be below 1")
    return normalised, mu, leak, lam, floor


def build(coefficients: dict, fs_hz: float, limits: dict, where: str):
    """Return (params, state, weights (lo, hi)) for a ``fxlms-broadband`` controller."""
    lw = coefficients.get("filter_taps")
    if isinstance(lw, bool) or not isinstance(lw, int) or lw < 1:
        raise InputError(f"{where}.filter_taps: must be a positive integer, got {lw!r}")
    taps = finite_array(coefficients.get("secondary_taps"), f"{where}.secondary_taps")
    declared = coefficients.get("secondary_tap_count")
    if declared is not None and declared != taps.size:
        raise InputError(
            f"{where}.secondary_taps: has {taps.size} taps, secondary_tap_count says {declared}"
        )
    normalised, mu, leak, lam, floor = step_settings(coefficients, where)
    sos = check_weighting(coefficients.get("comfort_weighting"), f"{where}.comfort_weighting")
    params = np.array(
        header_params(CODE, fs_hz, limits)
        + [float(lw), float(taps.size), 1.0 if normalised else 0.0, mu, 1.0 - leak, lam, floor]
        + [float(t) for t in taps] + weighting_params(sos)
    )
    state = np.zeros(ST_W + lw + max(lw, taps.size) + lw + 2 * SECTION_STATE * sos.shape[0])
    state[ST_PX] = -1.0
    state[ST_PF] = -1.0
    return params, state, (ST_W, ST_W + lw)


def design_broadband(
    secondary,
    step_size=None,
    *,
    filter_taps: int = 128,
    reference_rms: float = 1.0,
    mu_bar: float = 0.01,
    leakage: float = 1e-6,
    comfort_weighting: str | None = None,
) -> tuple[dict, dict]:
    """Return (coefficients, notes) of a broadband FXLMS on ``secondary``'s taps.

    Default: normalised step mu_bar = 0.01 (eq. 7.21: mu_bar < 2). An absolute ``step_size``
    is checked against 2 / (Lw P_x') with P_x' = reference_rms^2 sum(S_hat^2) (with a
    ``comfort_weighting``, of the weighted S_hat, W S_hat, whose filtered reference it uses).
    """
    taps = np.asarray(secondary.taps, dtype=float)
    if taps.size == 0:
        raise InputError("secondary: the path has no taps")
    if step_size is None:
        normalised, mu, rule = True, float(mu_bar), f"normalised LMS, mu_bar = {mu_bar:g}"
    else:
        if isinstance(step_size, str) or np.size(step_size) != 1:
            raise InputError("step_size: the broadband controller takes one number")
        mu = float(np.ravel(step_size)[0])
        weighted = taps
        if comfort_weighting is not None:
            weighted = iso2631.weight(taps, float(secondary.fs_hz), comfort_weighting)
        bound = rules.broadband_bound(filter_taps, weighted, reference_rms)
        if not 0 < mu < bound:
            raise InputError(
                f"step_size: {mu:g} is outside the eq. 7.21 stability bound (0, {bound:.3g}) "
                f"for {filter_taps} taps and reference r.m.s. {reference_rms:g}"
            )
        normalised, rule = False, "absolute step size given by the user"
    energy = float(np.sum(taps**2))
    coefficients = {
        "filter_taps": int(filter_taps),
        "step_normalized": normalised,
        "step_size": mu,
        "leakage": float(leakage),
        "power_forgetting": 0.999,
        "normalization_floor": 1e-6 * filter_taps * energy * reference_rms**2,
        "secondary_tap_count": int(taps.size),
        "secondary_taps": taps,
        "comfort_weighting": weighting_coefficients(comfort_weighting, float(secondary.fs_hz)),
    }
    notes = {"step_rule": rule}
    if comfort_weighting is not None:
        notes["objective"] = f"mean square of the {comfort_weighting}-weighted error"
    return coefficients, notes


# ----------------------------------------------------------------------------- registry
@dataclass(frozen=True)
class BroadbandOptions(DesignOptions):
    """Design options of the broadband FXLMS (an FIR on the reference accelerometer).

    Attributes
    ----------
    step_size : None (normalised, ``mu_bar``) or one absolute step (checked against eq. 7.21).
    filter_taps : control filter length.
    reference_rms : expected r.m.s. of the reference (m/s^2), for the bound and the limits.
    mu_bar : normalised step of the default rule (eq. 7.21: mu_bar < 2).
    leakage : weight leakage per sample.
    comfort_weighting : None (minimise the raw error) or an ISO 2631-1 weighting name of
        :mod:`sysid.iso2631` ("Wk" vertical, "We" rotational, "Wd" horizontal, ...): minimise
        the weighted error (the filter on the error and on the filtered reference).
    """

    step_size: float | None = None
    filter_taps: int = 128
    reference_rms: float = 1.0
    mu_bar: float = 0.01
    leakage: float = 1e-6
    comfort_weighting: str | None = None


def design(secondary, primary, options: BroadbandOptions) -> tuple[dict, dict]:
    """Registry entry: :func:`design_broadband` with ``options``."""
    return design_broadband(secondary, options.step_size, filter_taps=options.filter_taps,
                            reference_rms=options.reference_rms, mu_bar=options.mu_bar,
                            leakage=options.leakage, comfort_weighting=options.comfort_weighting)


KIND = register_controller(ControllerKind(
    name="fxlms-broadband", code=CODE, build=build, design=design, options=BroadbandOptions,
    kernel=broadband_kernel, uses_reference=True, tracks_frequency=lambda options: False,
    default_weight_limit=lambda coefficients, options: (10.0 * options.command_limit
                                                        / options.reference_rms),
    benchmark_options=lambda scenario, plant, base_rms_m_s2: BroadbandOptions(
        command_limit=float(plant.command_limit), reference_rms=base_rms_m_s2),
    coefficients_schema={"$ref": "#/$defs/broadband"},
    description="broadband FXLMS: an adaptive FIR on the base accelerometer",
))
