"""Multichannel broadband FXLMS (``fxlms-broadband-mc``): one FIR per (actuator, reference).

References x_r(n) (r < n_ref: the base accelerometers) drive FIRs W_jr of Lw taps,
u_j(n) = sum_r sum_k w_jrk x_r(n-k); the filtered references x'_ijr(n) = sum_k S_hat_ij[k]
x_r(n-k) drive the update from ALL errors (error convention e = d + S u):

    w_jrk <- (1 - gamma) w_jrk - mu(n) sum_i e_i(n) x'_ijr(n-k),

with mu(n) = mu (absolute) or, normalised (default), mu_bar / (Lw P(n) + floor),
P(n) = lambda P(n-1) + (1 - lambda) sum_ijr x'_ijr(n)^2. Lw P is the trace of the
filtered-reference correlation of the whole weight vector (it bounds its largest eigenvalue),
so mu_bar < 2 keeps the update stable (the trace bound of eq. 7.21, generalised). A non-finite
reference or error is a watchdog event (0 is pushed for the reference); commands are clipped
per actuator.

``params`` (after the header) [8] n_err, [9] n_cmd, [10] n_ref, [11] Lw, [12] Ls,
[13] normalised (0/1), [14] mu or mu_bar, [15] 1 - gamma, [16] lambda, [17] floor, then at 18 the
S_hat taps, path (i, j) at 18 + (i n_cmd + j) Ls.
``state`` [2] x ring index, [3] x' ring index, [4] P, [5 : 5 + n_cmd n_ref Lw] weights, (j, r)
at 5 + (j n_ref + r) Lw; then the reference rings (n_ref of Nx = max(Lw, Ls)), then the
filtered-reference rings ((i, j, r) at ((i n_cmd + j) n_ref + r) Lw, length Lw each).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from design.controllers import broadband, mimo_rules
from design.controllers.common import (
    P_NCMD,
    P_NERR,
    S_COUNT,
    clip,
    finite_number,
    header_params,
    trip,
    weights_bad,
)
from design.controllers.fxlms_mc_kernel import errors_ok
from design.controllers.registry import ControllerKind, DesignOptions, register_controller
from seatbase.errors import InputError
from seatbase.kernel_cache import cached_kernel

CODE = 13  # kernel code of fxlms-broadband-mc (params[0])

BM_NREF, BM_LW, BM_LS, BM_NORM, BM_MU, BM_KEEP, BM_LAMBDA, BM_FLOOR, BM_TAPS = range(10, 19)
ST_PX, ST_PF, ST_POW, ST_W = 2, 3, 4, 5


@cached_kernel()
def broadband_mc_kernel(state, params, errors, reference, frequency_hz, commands_out):
    """Multichannel broadband FXLMS (multichannel contract): commands_out <- the commands."""
    n_err = int(params[P_NERR])
    n_cmd = int(params[P_NCMD])
    n_ref = int(params[BM_NREF])
    lw = int(params[BM_LW])
    ls = int(params[BM_LS])
    nx = max(lw, ls)
    x_ring = ST_W + n_cmd * n_ref * lw
    f_ring = x_ring + n_ref * nx
    state[S_COUNT] += 1.0
    ok = errors_ok(params, errors)
    px = int(state[ST_PX]) + 1
    if px >= nx:
        px = 0
    state[ST_PX] = px
    for r in range(n_ref):
        x = reference[r]
        if not abs(x) < math.inf:
            x = 0.0
            ok = False
        state[x_ring + r * nx + px] = x
    if not ok:
        trip(state, params, ST_W, x_ring)
    pf = int(state[ST_PF]) + 1
    if pf >= lw:
        pf = 0
    state[ST_PF] = pf
    power = 0.0
    for i in range(n_err):
        for j in range(n_cmd):
            t0 = BM_TAPS + (i * n_cmd + j) * ls
            for r in range(n_ref):
                xf = 0.0
                m = px
                for k in range(ls):
                    xf += params[t0 + k] * state[x_ring + r * nx + m]
                    m -= 1
                    if m < 0:
                        m = nx - 1
                state[f_ring + ((i * n_cmd + j) * n_ref + r) * lw + pf] = xf
                power += xf * xf
    lam = params[BM_LAMBDA]
    state[ST_POW] = lam * state[ST_POW] + (1.0 - lam) * power
    if ok:
        _update(state, params, errors, n_err, n_cmd, n_ref, lw, f_ring, pf)
    for j in range(n_cmd):
        y = 0.0
        for r in range(n_ref):
            w0 = ST_W + (j * n_ref + r) * lw
            m = px
            for k in range(lw):
                y += state[w0 + k] * state[x_ring + r * nx + m]
                m -= 1
                if m < 0:
                    m = nx - 1
        commands_out[j] = y
    if weights_bad(state, params, ST_W, x_ring):
        trip(state, params, ST_W, x_ring)
        for j in range(n_cmd):
            commands_out[j] = 0.0
        return
    for j in range(n_cmd):
        commands_out[j] = clip(params, commands_out[j])


@cached_kernel()
def _update(state, params, errors, n_err, n_cmd, n_ref, lw, f_ring, pf):
    """w_jrk <- keep w_jrk - mu sum_i e_i x'_ijr(n-k)."""
    mu = params[BM_MU]
    if params[BM_NORM] != 0.0:
        mu = mu / (lw * state[ST_POW] + params[BM_FLOOR])
    keep = params[BM_KEEP]
    for j in range(n_cmd):
        for r in range(n_ref):
            w0 = ST_W + (j * n_ref + r) * lw
            m = pf
            for k in range(lw):
                g = 0.0
                for i in range(n_err):
                    g += errors[i] * state[f_ring + ((i * n_cmd + j) * n_ref + r) * lw + m]
                state[w0 + k] = keep * state[w0 + k] - mu * g
                m -= 1
                if m < 0:
                    m = lw - 1


def _count(value, field: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise InputError(f"{field}: must be a positive integer, got {value!r}")
    return value


def build(coefficients: dict, fs_hz: float, limits: dict, where: str):
    """Return (params, state, weights (lo, hi)) for a ``fxlms-broadband-mc`` controller."""
    lw = _count(coefficients.get("filter_taps"), f"{where}.filter_taps")
    n_ref = _count(coefficients.get("reference_count"), f"{where}.reference_count")
    taps = mimo_rules.declared_taps(coefficients, where)
    normalised, mu, leak, lam, floor = broadband.step_settings(coefficients, where)
    n_err, n_cmd, ls = taps.shape
    params = np.array(header_params(CODE, fs_hz, limits)
                      + [float(n_err), float(n_cmd), float(n_ref), float(lw), float(ls),
                         1.0 if normalised else 0.0, mu, 1.0 - leak, lam, floor]
                      + [float(t) for t in taps.ravel()])
    state = np.zeros(ST_W + n_cmd * n_ref * lw + n_ref * max(lw, ls) + n_err * n_cmd * n_ref * lw)
    state[ST_PX] = -1.0
    state[ST_PF] = -1.0
    return params, state, (ST_W, ST_W + n_cmd * n_ref * lw)


@dataclass(frozen=True)
class BroadbandMcOptions(DesignOptions):
    """Design options of the multichannel broadband FXLMS.

    Attributes
    ----------
    reference_count : number of reference channels (None: the primary path's inputs, else 1).
    step_size : None (normalised, ``mu_bar``) or one absolute step (checked against the trace
        bound 2 / (Lw sum_ijr P_x'_ijr) with white references of ``reference_rms``).
    filter_taps : Lw, the length of each control FIR.
    reference_rms : expected r.m.s. of each reference (m/s^2), for the bound and the limits.
    mu_bar : normalised step of the default rule (< 2).
    leakage : weight leakage per sample.
    """

    reference_count: int | None = None
    step_size: float | None = None
    filter_taps: int = 128
    reference_rms: float = 1.0
    mu_bar: float = 0.01
    leakage: float = 1e-6


def design(secondary, primary, options: BroadbandMcOptions) -> tuple[dict, dict]:
    """Return (coefficients, notes) of a ``fxlms-broadband-mc`` on ``secondary``'s taps."""
    taps = mimo_rules.check_taps(getattr(secondary, "taps", None), "secondary")
    n_ref = options.reference_count
    if n_ref is None:
        n_ref = int(np.shape(primary.taps)[1]) if primary is not None else 1
    lw = _count(options.filter_taps, "filter_taps")
    n_ref = _count(n_ref, "reference_count")
    energy = float(np.sum(taps**2)) * n_ref * options.reference_rms**2  # sum_ijr P_x'_ijr
    if options.step_size is None:
        normalised, mu = True, finite_number(options.mu_bar, "mu_bar", positive=True)
        rule = f"normalised by the trace: mu = mu_bar / (Lw P + floor), mu_bar = {mu:g}"
    else:
        mu = finite_number(options.step_size, "step_size", positive=True)
        bound = 2.0 / (lw * energy)
        if not mu < bound:
            raise InputError(f"step_size: {mu:g} is above the trace bound 2 / (Lw sum P_x') = "
                             f"{bound:.3g} for {lw} taps and reference r.m.s. "
                             f"{options.reference_rms:g}")
        normalised, rule = False, "absolute step size given by the user"
    coefficients = {
        "filter_taps": lw,
        "reference_count": n_ref,
        "step_normalized": normalised,
        "step_size": mu,
        "leakage": float(options.leakage),
        "power_forgetting": 0.999,
        "normalization_floor": 1e-6 * lw * energy,
        "error_count": int(taps.shape[0]),
        "command_count": int(taps.shape[1]),
        "secondary_tap_count": int(taps.shape[2]),
        "secondary_taps": taps,
    }
    return coefficients, {"step_rule": rule}


KIND = register_controller(ControllerKind(
    name="fxlms-broadband-mc", code=CODE, build=build, design=design,
    options=BroadbandMcOptions, kernel=broadband_mc_kernel, uses_reference=True,
    tracks_frequency=lambda options: False,
    default_weight_limit=lambda coefficients, options: (10.0 * options.command_limit
                                                        / options.reference_rms),
    benchmark_options=lambda scenario, plant, base_rms_m_s2: BroadbandMcOptions(
        command_limit=float(plant.command_limit), reference_rms=base_rms_m_s2),
    coefficients_schema={"$ref": "#/$defs/broadband_mc"},
    description="multichannel broadband FXLMS: an FIR per (actuator, reference accelerometer)",
    channels="multi",
))
