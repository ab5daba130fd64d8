"""LQG baseline: steady-state Kalman filter + LQR on the identified S, with a disturbance model.

Plant model. The S_hat taps (taps[k] multiplies u(n-k)) are realised by ERA (Ho-Kalman): the
leading delay d (taps before the first one reaching 1 % of the peak; taps[0] is never used: the
loop is strictly causal) becomes a shift chain of d - 1 states, the rest a Hankel-SVD
realisation whose order keeps 99.99 % of the Hankel singular-value energy (at most 16 states,
reduced until stable). The same realisation of the primary taps serves as the broadband
disturbance shaping filter.

Disturbance model. With target frequencies: one harmonic oscillator per frequency (two states,
rotation by w_k = 2 pi f_k / fs, marginally stable) added to the error. Without frequencies
(broadband): the primary path's realisation driven by white noise of the reference's power.

Kalman filter (current-estimator form; ``M`` is the FILTER gain x(n|n) = x(n|n-1) + M (e(n) -
C x(n|n-1)); the predictor gain ``L`` = A M is what python-control's ``dlqe`` returns). Noise
rule: measurement noise variance 1; oscillator process noise q = (1 / (tau fs))^2 per state,
which gives the tone estimator a time constant of about tau (the FXLMS rule's tau), plant states
noise-free. Broadband: process noise = reference power through the primary model, measurement
noise 1 % of the disturbance power.

LQR (cost sum e^2 + r u^2, so Q = C^T C on the error). Rule: r = rho min_k |S_hat(f_k)|^2 with
rho the ``effort_weight`` (default 1e-3; broadband: the mean of |S_hat|^2 over 0.5-25 Hz),
which keeps the cost scale-free and limits the steady-state residual of each tone to about
rho / (1 + rho): the same penalty on command power as the narrow-band FXLMS's
(:mod:`design.controllers.effort`). The oscillators are
uncontrollable, so the LQR Riccati equation is solved on the model with the oscillators damped
to radius 1 - 1e-4 per sample (a 10 s time constant at 1 kHz), which makes it stabilisable.

Comfort weighting (``comfort_weighting`` = "Wk", ...): the model is augmented with the states
x_w of the digital ISO 2631-1 weighting W (:func:`design.controllers.weighting.state_space`)
driven by the modelled error, x_w(n+1) = A_w x_w + B_w C x, and the LQR cost is on its output,
the weighted error e_w = C_w x_w + D_w C x: cost sum e_w^2 + r u^2, Q = h^T h with
h = [D_w C, C_w]. The Kalman filter measures the raw error and is the one of the unweighted
model (C and M extended by zeros): the weighting's states are not corrected by the innovation,
they run on the filtered estimate of the error, C x(n|n) (a DARE on the augmented model, whose
weighting states are unobservable and noise-free, is numerically ill-posed).
The r rule is applied to the weighted path: r = rho min_k |W(f_k) S_hat(f_k)|^2
(broadband: the mean of |W S_hat|^2 over 0.5-25 Hz). The runtime kernel is unchanged (a larger
n). The weighting's states come last, after the plant and disturbance states.

Runtime (per sample): innovation i = e - C x_p; x_f = x_p + M i; u = -K x_f, limited;
x_p <- A x_f + B u (the limited u, so the estimator knows what was applied).
Kind-specific ``params``: [8] n, [9 : 9+n^2] A (row-major), then B (n), C (n), M (n), K (n).
Kind-specific ``state``: [2 : 2+n] x_p, [2+n : 2+2n] x_f (work space).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from design.controllers import rules
from design.controllers.common import (
    S_COUNT,
    clip,
    error_ok,
    finite_array,
    finite_number,
    first_reference,
    header_params,
    trip,
    weights_bad,
)
from design.controllers.registry import ControllerKind, DesignOptions, register_controller
from design.controllers.weighting import (
    check_weighting,
    gain_at,
    state_space,
    weighting_coefficients,
)
from seatbase.errors import InputError
from seatbase.kernel_cache import cached_kernel

CODE = 4  # kernel code of lqg (params[0])

LQ_N = 8
LQ_A = 9
ST_XP = 2
ERA_MAX_ORDER = 16
ERA_ENERGY = 0.9999
LQR_DAMPING = 1.0 - 1e-4
DEFAULT_EFFORT_WEIGHT = 1e-3
STABILITY_MARGIN = 1.0 - 1e-9


@cached_kernel()
def lqg_kernel(state, params, errors, reference, frequency_hz, commands_out):
    """LQG: the kernel (array interface, the (1, 1) case)."""
    commands_out[0] = lqg_sample(state, params, errors[0], first_reference(reference),
                                frequency_hz)


@cached_kernel()
def lqg_sample(state, params, error, reference, frequency_hz):
    """One sample of LQG: one error in, the limited command out."""
    n = int(params[LQ_N])
    a0 = LQ_A
    b0 = a0 + n * n
    c0 = b0 + n
    m0 = c0 + n
    k0 = m0 + n
    xp = ST_XP
    xf = ST_XP + n
    state[S_COUNT] += 1.0
    ok = error_ok(params, error)
    if not ok:
        trip(state, params, xp, xp + n)
    innovation = 0.0
    if ok:
        innovation = error
        for i in range(n):
            innovation -= params[c0 + i] * state[xp + i]
    u = 0.0
    for i in range(n):
        state[xf + i] = state[xp + i] + params[m0 + i] * innovation
        u -= params[k0 + i] * state[xf + i]
    u = clip(params, u)
    for i in range(n):
        acc = params[b0 + i] * u
        row = a0 + i * n
        for j in range(n):
            acc += params[row + j] * state[xf + j]
        state[xp + i] = acc
    if weights_bad(state, params, xp, xp + n):
        trip(state, params, xp, xf + n)
        return 0.0
    return u


# ------------------------------------------------------------------ model building
def leading_delay(taps: np.ndarray) -> int:
    """Index of the first tap reaching 1 % of the peak magnitude (at least 1)."""
    taps = np.asarray(taps, dtype=float)
    first = int(np.argmax(np.abs(taps) >= 0.01 * np.max(np.abs(taps))))
    return max(first, 1)


def era_realisation(taps: np.ndarray, max_order: int = ERA_MAX_ORDER):
    """Return (A, B, C) with y(n) = sum_{k>=1} C A^(k-1) B u(n-k) ~ sum_{k>=1} taps[k] u(n-k)."""
    taps = np.asarray(taps, dtype=float)
    d = leading_delay(taps)
    h = taps[d:]
    rows = max(min(h.size // 2, 100), 2)
    if h.size < 2 * rows + 1:
        h = np.concatenate([h, np.zeros(2 * rows + 1 - h.size)])
    h0 = scipy.linalg.hankel(h[:rows], h[rows - 1 : 2 * rows - 1])
    h1 = scipy.linalg.hankel(h[1 : rows + 1], h[rows : 2 * rows])
    u, s, vt = np.linalg.svd(h0)
    energy = np.cumsum(s**2) / np.sum(s**2)
    order = int(min(max_order, np.searchsorted(energy, ERA_ENERGY) + 1, s.size))
    while order >= 1:
        root = np.sqrt(s[:order])
        a = (u[:, :order].T @ h1 @ vt[:order].T) / np.outer(root, root)
        b = root * vt[:order, 0]
        c = u[0, :order] * root
        if np.max(np.abs(np.linalg.eigvals(a))) < 1.0:
            break
        order -= 1
    if order < 1:
        raise InputError("secondary.taps: no stable low-order realisation found")
    chain = d - 1
    n = chain + order
    big_a = np.zeros((n, n))
    big_b = np.zeros(n)
    big_c = np.zeros(n)
    if chain:
        big_b[0] = 1.0
        for i in range(1, chain):
            big_a[i, i - 1] = 1.0
        big_a[chain:, chain - 1] = b
    else:
        big_b[chain:] = b
    big_a[chain:, chain:] = a
    big_c[chain:] = c
    return big_a, big_b, big_c


def impulse_of(a: np.ndarray, b: np.ndarray, c: np.ndarray, length: int) -> np.ndarray:
    """taps of the realisation: taps[0] = 0, taps[k] = C A^(k-1) B."""
    out = np.zeros(length)
    x = b.copy()
    for k in range(1, length):
        out[k] = c @ x
        x = a @ x
    return out


def oscillators(frequencies_hz: np.ndarray, fs_hz: float, radius: float = 1.0) -> np.ndarray:
    """Block-diagonal rotation matrices (radius ``radius``), one 2x2 block per frequency."""
    blocks = []
    for f in frequencies_hz:
        w = 2.0 * math.pi * f / fs_hz
        blocks.append(radius * np.array([[math.cos(w), -math.sin(w)], [math.sin(w), math.cos(w)]]))
    return scipy.linalg.block_diag(*blocks)


def kalman_filter_gain(a, c, q, r):
    """Steady-state filter gain M (x(n|n) = x(n|n-1) + M innovation) and predictor P."""
    p = scipy.linalg.solve_discrete_are(a.T, c.reshape(-1, 1), q, np.array([[r]]))
    m = p @ c / (c @ p @ c + r)
    return m, p


def lqr_gain(a, b, q, r):
    """Steady-state LQR gain K (u = -K x) for cost sum x'Qx + r u^2."""
    p = scipy.linalg.solve_discrete_are(a, b.reshape(-1, 1), q, np.array([[r]]))
    return (b @ p @ a) / (r + b @ p @ b)


def closed_loop_radius(coefficients: dict) -> float:
    """Spectral radius of the identified plant model in closed loop with the LQG controller."""
    a = np.asarray(coefficients["A"], dtype=float)
    b = np.asarray(coefficients["B"], dtype=float)
    c = np.asarray(coefficients["C"], dtype=float)
    m = np.asarray(coefficients["M"], dtype=float)
    k = np.asarray(coefficients["K"], dtype=float)
    n_p = int(coefficients["plant_order"])
    n = a.shape[0]
    a_s, b_s, c_s = a[:n_p, :n_p], b[:n_p], c[:n_p]
    i_mc = np.eye(n) - np.outer(m, c)
    a_c = a @ i_mc - np.outer(b, k @ i_mc)
    b_c = a @ m - b * (k @ m)
    c_c = -(k @ i_mc)
    d_c = -(k @ m)
    top = np.hstack([a_s + d_c * np.outer(b_s, c_s), np.outer(b_s, c_c)])
    bottom = np.hstack([np.outer(b_c, c_s), a_c])
    return float(np.max(np.abs(np.linalg.eigvals(np.vstack([top, bottom])))))


def square_a(coefficients: dict, where: str) -> np.ndarray:
    """The coefficients' state matrix A, checked finite and square."""
    a = finite_array(coefficients.get("A"), f"{where}.A", ndim=2)
    if a.shape != (a.shape[0], a.shape[0]):
        raise InputError(f"{where}.A: must be square, got shape {a.shape}")
    return a


def check_plant_order(coefficients: dict, n: int, where: str) -> int:
    """The coefficients' ``plant_order``, an integer in 1..n (n the model order)."""
    n_p = coefficients.get("plant_order")
    if isinstance(n_p, bool) or not isinstance(n_p, int) or not 0 < n_p <= n:
        raise InputError(f"{where}.plant_order: must be an integer in 1..{n}, got {n_p!r}")
    return n_p


def check_predictor_gain(l_gain: np.ndarray, a: np.ndarray, m_gain: np.ndarray,
                         where: str) -> None:
    """InputError unless the predictor gain L is A M (to 1e-9 of L's scale)."""
    if np.max(np.abs(l_gain - a @ m_gain)) > 1e-9 * (1 + np.max(np.abs(l_gain))):
        raise InputError(f"{where}.L: is not A M (the predictor form of the filter gain M)")


def check_loop_radius(radius: float, where: str) -> float:
    """InputError unless the closed loop's spectral radius is below 1 (``STABILITY_MARGIN``)."""
    if not radius < STABILITY_MARGIN:
        raise InputError(f"{where}: the LQG closed loop is unstable (spectral radius "
                         f"{radius:.6g} >= 1)")
    return radius


def build(coefficients: dict, fs_hz: float, limits: dict, where: str):
    """Return (params, state, estimate (lo, hi)) for a ``lqg`` controller; checks stability."""
    a = square_a(coefficients, where)
    n = a.shape[0]
    vectors = {}
    for key in ("B", "C", "D", "M", "K", "L"):
        shape = (1,) if key == "D" else (n,)
        vectors[key] = finite_array(coefficients.get(key), f"{where}.{key}", shape=shape)
    if vectors["D"][0] != 0.0:
        raise InputError(f"{where}.D: must be 0 (the runtime loop is strictly causal)")
    check_plant_order(coefficients, n, where)
    check_predictor_gain(vectors["L"], a, vectors["M"], where)
    check_loop_radius(closed_loop_radius(coefficients), where)
    check_weighting(coefficients.get("comfort_weighting"), f"{where}.comfort_weighting")
    params = np.concatenate(
        [
            header_params(CODE, fs_hz, limits),
            [float(n)],
            a.ravel(),
            vectors["B"],
            vectors["C"],
            vectors["M"],
            vectors["K"],
        ]
    )
    return params, np.zeros(2 + 2 * n), (ST_XP, ST_XP + n)


def design_lqg(
    secondary,
    primary=None,
    frequencies_hz=None,
    *,
    time_constant_s: float = rules.DEFAULT_TIME_CONSTANT_S,
    effort_weight: float = DEFAULT_EFFORT_WEIGHT,
    reference_rms: float = 1.0,
    comfort_weighting: str | None = None,
) -> tuple[dict, dict]:
    """Return (coefficients, notes) of the LQG baseline (rules in the module docstring);
    with ``comfort_weighting`` the cost is on the weighted error (augmented model)."""
    fs = float(secondary.fs_hz)
    taps = np.asarray(secondary.taps, dtype=float)
    rho = finite_number(effort_weight, "effort_weight", positive=True)
    weighting = weighting_coefficients(comfort_weighting, fs)
    a_s, b_s, c_s = era_realisation(taps)
    n_p = a_s.shape[0]
    if frequencies_hz is not None:
        f = rules.check_frequencies(frequencies_hz, fs, "frequencies_hz")
        gains = rules.check_gain(taps, fs, f, "frequencies_hz")
        a_d = oscillators(f, fs)
        a_d_lqr = oscillators(f, fs, LQR_DAMPING)
        c_d = np.tile([1.0, 0.0], f.size)
        q_d = np.eye(2 * f.size) * (1.0 / (time_constant_s * fs)) ** 2
        r_v = 1.0
        r_u = rho * float(np.min(gains * gain_at(weighting, fs, f))) ** 2
        mode = "tones"
    else:
        if primary is None:
            raise InputError("primary: a broadband lqg (no frequencies) needs --primary")
        a_d, b_d, c_d = era_realisation(np.asarray(primary.taps, dtype=float))
        a_d_lqr = a_d
        q_d = np.outer(b_d, b_d) * reference_rms**2
        r_v = 0.01 * reference_rms**2 * float(np.sum(np.asarray(primary.taps) ** 2))
        band = np.linspace(0.5, 25.0, 50)
        r_u = rho * float(np.mean((rules.secondary_gain(taps, fs, band)
                                   * gain_at(weighting, fs, band)) ** 2))
        mode = "broadband"
    a = scipy.linalg.block_diag(a_s, a_d)
    a_lqr = scipy.linalg.block_diag(a_s, a_d_lqr)
    b = np.concatenate([b_s, np.zeros(a_d.shape[0])])
    c = np.concatenate([c_s, c_d])
    q = scipy.linalg.block_diag(np.zeros((n_p, n_p)), q_d)
    m, _ = kalman_filter_gain(a, c, q, r_v)
    a, a_lqr, b, c, m, h = _weighted_model(a, a_lqr, b, c, m, weighting)
    k = lqr_gain(a_lqr, b, np.outer(h, h), r_u)
    coefficients = {
        "disturbance_model": mode,
        "frequencies_hz": None if frequencies_hz is None else f,
        "plant_order": int(n_p),
        "A": a,
        "B": b,
        "C": c,
        "D": [0.0],
        "M": m,
        "L": a @ m,
        "K": k,
        "weights": {"lqr_r": r_u,
                    "lqr_q": "C^T C" if weighting is None else
                    "h^T h, h = [D_w C, C_w] (the weighted error)",
                    "kalman_r": r_v,
                    "kalman_q_disturbance": float(q_d[0, 0]) if mode == "tones" else None},
        "comfort_weighting": weighting,
    }
    radius = closed_loop_radius(coefficients)
    if not radius < STABILITY_MARGIN:
        raise InputError(f"lqg: the designed closed loop is unstable (radius {radius:.6g})")
    fit = impulse_of(a_s, b_s, c_s, taps.size)
    err = float(np.linalg.norm(fit[1:] - taps[1:]) / np.linalg.norm(taps[1:]))
    notes = {"plant_order": n_p, "era_relative_error": err, "closed_loop_radius": radius,
             "effort_weight": rho,
             "rule": f"r = rho min|S(f_k)|^2, rho = effort_weight = {rho:g}; "
                     f"q = (1/(tau fs))^2, tau = {time_constant_s:g} s"}
    return coefficients, notes


def _weighted_model(a, a_lqr, b, c, m, weighting):
    """The model augmented with the weighting's states (module docstring): (A, A for the LQR,
    B, the measured C, the filter gain M, h of the LQR cost); unchanged without one."""
    if weighting is None:
        return a, a_lqr, b, c, m, c
    a_w, b_w, c_w, d_w = state_space(weighting["sos"])
    n, n_w = a.shape[0], a_w.shape[0]

    def augment(top):
        return np.block([[top, np.zeros((n, n_w))], [np.outer(b_w, c), a_w]])

    return (augment(a), augment(a_lqr), np.concatenate([b, np.zeros(n_w)]),
            np.concatenate([c, np.zeros(n_w)]), np.concatenate([m, np.zeros(n_w)]),
            np.concatenate([d_w * c, c_w]))


# ----------------------------------------------------------------------------- registry
@dataclass(frozen=True)
class LqgOptionFields(DesignOptions):
    """The design options the LQG baselines (``lqg``, ``lqg-mc``) share.

    Attributes
    ----------
    frequencies_hz : tones of the disturbance model (None: a broadband model from P).
    time_constant_s : sets the oscillators' process noise, q = (1 / (tau fs))^2 (s).
    effort_weight : rho > 0, the weight of command power in the LQR's r (the kind's rule).
    reference_rms : base r.m.s. (m/s^2, per base channel) of the broadband disturbance model.
    comfort_weighting : None (cost on the raw error) or an ISO 2631-1 weighting name of
        :mod:`sysid.iso2631` ("Wk", "We", "Wd", ...): cost on the weighted error(s).
    """

    frequencies_hz: tuple[float, ...] | None = None
    time_constant_s: float = rules.DEFAULT_TIME_CONSTANT_S
    effort_weight: float = DEFAULT_EFFORT_WEIGHT
    reference_rms: float = 1.0
    comfort_weighting: str | None = None


@dataclass(frozen=True)
class LqgOptions(LqgOptionFields):
    """Design options of the LQG baseline (the fields of :class:`LqgOptionFields`);
    ``effort_weight`` rho sets r = rho min|S(f_k)|^2 (:mod:`design.controllers.effort`)."""


def design_with_options(design_function, secondary, primary, options: LqgOptionFields):
    """``design_function`` (:func:`design_lqg` or ``design_lqg_mc``) with ``options``."""
    return design_function(secondary, primary, options.frequencies_hz,
                           time_constant_s=options.time_constant_s,
                           effort_weight=options.effort_weight,
                           reference_rms=options.reference_rms,
                           comfort_weighting=options.comfort_weighting)


def design(secondary, primary, options: LqgOptions) -> tuple[dict, dict]:
    """Registry entry: :func:`design_lqg` with ``options``."""
    return design_with_options(design_lqg, secondary, primary, options)


def default_weight_limit(coefficients: dict, options: LqgOptionFields) -> float:
    """Watchdog bound of the state estimates: 1e3 (error limit + command limit)."""
    return 1e3 * (options.error_limit + options.command_limit)


def benchmark_options(options_type, scenario, plant, base_rms_m_s2: float):
    """The tones of a scenario's first segment, at the plant's command limit."""
    return options_type(command_limit=float(plant.command_limit),
                        frequencies_hz=tuple(scenario.segments[0].frequencies_hz))


KIND = register_controller(ControllerKind(
    name="lqg", code=CODE, build=build, design=design, options=LqgOptions, kernel=lqg_kernel,
    uses_reference=False, tracks_frequency=lambda options: False,
    default_weight_limit=default_weight_limit,
    benchmark_options=lambda *args: benchmark_options(LqgOptions, *args),
    coefficients_schema={"$ref": "#/$defs/lqg"},
    description="LQG baseline: Kalman filter on an ERA model of S with tone oscillators",
))
