"""The ``lqg-mc`` kind: multichannel LQG baseline (Kalman filter on all errors, LQR on all
commands) on an n_err x n_cmd S_hat, generalising :mod:`design.controllers.lqg`.

Plant model: the MIMO ERA realisation of S_hat (n_err, n_cmd, L) of
:mod:`design.controllers.lqg_mc_model` (its order rule is stated there).

Disturbance model. With target frequencies: one harmonic oscillator per (error channel, tone)
(two states, rotation by w_k = 2 pi f_k / fs), added to that error, so each error's tones have
their own amplitude and phase (heave and pitch alike). Without frequencies (broadband): the MIMO
ERA realisation of the primary path P (n_err, n_base, L) driven by white base inputs of the
reference's power on every base channel.

Kalman filter (current-estimator form, ``M`` the filter gain, ``L`` = A M the predictor gain):
measurement noise covariance I (n_err x n_err); oscillator process noise q = (1 / (tau fs))^2
per state (an estimator time constant of about tau, as in ``lqg``), plant states noise-free.
Broadband: process noise = reference power through the primary model, measurement noise 1 %
of the mean disturbance power per error (sum P^2 / n_err) times I.

LQR: cost sum |e|^2 + u^T R u, Q = C^T C on all errors, R = r I with the stated
normalisation r = rho min_k sigma_min(S_hat(f_k))^2: rho (``effort_weight``, default 1e-3)
times the squared gain of S_hat's WEAKEST direction at the targets (sigma_min, its smallest
singular value; one channel: |S_hat|^2, the ``lqg`` rule). The residual of every mode of every
tone is then at most about rho / (1 + rho). Broadband: the mean of sigma_min(S_hat)^2 over
0.5-25 Hz. The oscillators are damped to radius 1 - 1e-4 per sample for the LQR Riccati
equation only (as in ``lqg``: makes the model stabilisable).

Comfort weighting (``comfort_weighting`` = "Wk", ...): every error channel gets its own copy of
the digital weighting W (states x_w,i driven by C_i x, the modelled error i); the LQR cost is on
the weighted errors, Q = H^T H with H = [D_w C, C_w (block-diagonal)], r uses |W(f_k)|
sigma_min(S_hat(f_k)); the filter gain is that of the unweighted model (zero rows for the
weighting states), as in ``lqg``.

Checks (design and load): S_hat (design: the FIR taps; load: the plant part of the model) must
be regular at every target (condition number <= 100, as ``fxlms-mc``); the closed loop of the
controller with the plant model must have a spectral radius < 1; at design, also the loop with
the FIR S_hat itself (exactly realised), not only with its ERA model. An unstable or singular
design is refused with one line.

Runtime (per sample): innovations i_r = e_r - C_r x_p; x_f = x_p + sum_r M[:, r] i_r;
u_j = -K_j x_f, limited per actuator; x_p <- A x_f + B u (the limited u). Any error that is not
finite or beyond the error limit is a watchdog event (x_p shrunk, no measurement update).
``params`` (after the header) [8] n_err, [9] n_cmd, [10] n, then A (n x n), B (n x n_cmd),
C (n_err x n), M (n x n_err), K (n_cmd x n), each row-major.
``state`` [2 : 2+n] x_p, [2+n : 2+2n] x_f.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from design.controllers import lqg, mimo_rules, rules
from design.controllers import lqg_mc_model as model
from design.controllers.common import (
    P_NCMD,
    P_NERR,
    S_COUNT,
    clip,
    finite_array,
    finite_number,
    header_params,
    trip,
    weights_bad,
)
from design.controllers.fxlms_mc_kernel import errors_ok
from design.controllers.lqg import DEFAULT_EFFORT_WEIGHT, LQR_DAMPING, STABILITY_MARGIN, oscillators
from design.controllers.registry import ControllerKind, register_controller
from design.controllers.weighting import (
    check_weighting,
    gain_at,
    state_space,
    weighting_coefficients,
)
from seatbase.errors import InputError
from seatbase.kernel_cache import cached_kernel

CODE = 14  # kernel code of lqg-mc (params[0])

LQ_N = 10
LQ_A = 11
ST_XP = 2
BAND_HZ = np.linspace(0.5, 25.0, 50)


@cached_kernel()
def lqg_mc_kernel(state, params, errors, reference, frequency_hz, commands_out):
    """Multichannel LQG kernel (multichannel contract): commands_out <- the limited commands."""
    n_err = int(params[P_NERR])
    n_cmd = int(params[P_NCMD])
    n = int(params[LQ_N])
    b0 = LQ_A + n * n
    c0 = b0 + n * n_cmd
    m0 = c0 + n_err * n
    k0 = m0 + n * n_err
    xp = ST_XP
    xf = ST_XP + n
    state[S_COUNT] += 1.0
    ok = errors_ok(params, errors)
    if not ok:
        trip(state, params, xp, xp + n)
    for i in range(n):
        state[xf + i] = state[xp + i]
    if ok:
        for r in range(n_err):
            innovation = errors[r]
            for i in range(n):
                innovation -= params[c0 + r * n + i] * state[xp + i]
            for i in range(n):
                state[xf + i] += params[m0 + i * n_err + r] * innovation
    for j in range(n_cmd):
        u = 0.0
        for i in range(n):
            u -= params[k0 + j * n + i] * state[xf + i]
        commands_out[j] = clip(params, u)
    for i in range(n):
        acc = 0.0
        for j in range(n_cmd):
            acc += params[b0 + i * n_cmd + j] * commands_out[j]
        row = LQ_A + i * n
        for q in range(n):
            acc += params[row + q] * state[xf + q]
        state[xp + i] = acc
    if weights_bad(state, params, xp, xp + n):
        trip(state, params, xp, xf + n)
        for j in range(n_cmd):
            commands_out[j] = 0.0


# ----------------------------------------------------------------------------- loading
def _count(value, field: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise InputError(f"{field}: must be a positive integer, got {value!r}")
    return value


def _matrices(coefficients: dict, where: str) -> dict:
    """The named matrices, checked against error_count, command_count and the order n."""
    a = lqg.square_a(coefficients, where)
    n = a.shape[0]
    n_err = _count(coefficients.get("error_count"), f"{where}.error_count")
    n_cmd = _count(coefficients.get("command_count"), f"{where}.command_count")
    shapes = {"B": (n, n_cmd), "C": (n_err, n), "D": (n_err, n_cmd), "M": (n, n_err),
              "L": (n, n_err), "K": (n_cmd, n)}
    out = {"A": a}
    for key, shape in shapes.items():
        value = finite_array(coefficients.get(key), f"{where}.{key}", ndim=2)
        if value.shape != shape:
            raise InputError(f"{where}.{key}: shape {value.shape} disagrees with error_count, "
                             f"command_count = ({n_err}, {n_cmd}) and order {n} "
                             f"(expected {shape})")
        out[key] = value
    return out


def _check_model(coefficients: dict, mats: dict, fs_hz: float, where: str) -> float:
    """Conditioning of the plant model at the targets and the closed-loop radius."""
    n = mats["A"].shape[0]
    n_p = lqg.check_plant_order(coefficients, n, where)
    if np.any(mats["D"] != 0.0):
        raise InputError(f"{where}.D: must be 0 (the runtime loop is strictly causal)")
    lqg.check_predictor_gain(mats["L"], mats["A"], mats["M"], where)
    a_s, b_s, c_s = mats["A"][:n_p, :n_p], mats["B"][:n_p], mats["C"][:, :n_p]
    if coefficients.get("disturbance_model") == "tones":
        f = rules.check_frequencies(coefficients.get("frequencies_hz"), fs_hz,
                                    f"{where}.frequencies_hz")
        mimo_rules.check_response_conditioning(model.model_response(a_s, b_s, c_s, fs_hz, f),
                                                 f, f"{where}.A")
    elif coefficients.get("disturbance_model") != "broadband":
        raise InputError(f"{where}.disturbance_model: must be 'tones' or 'broadband', got "
                         f"{coefficients.get('disturbance_model')!r}")
    controller = model.controller_matrices(mats["A"], mats["B"], mats["C"], mats["M"], mats["K"])
    return lqg.check_loop_radius(model.loop_radius(a_s, b_s, c_s, controller), where)


def build(coefficients: dict, fs_hz: float, limits: dict, where: str):
    """Return (params, state, estimate (lo, hi)) for a ``lqg-mc`` controller; checks it."""
    mats = _matrices(coefficients, where)
    _check_model(coefficients, mats, fs_hz, where)
    check_weighting(coefficients.get("comfort_weighting"), f"{where}.comfort_weighting")
    n = mats["A"].shape[0]
    n_err, n_cmd = mats["C"].shape[0], mats["B"].shape[1]
    params = np.concatenate([header_params(CODE, fs_hz, limits),
                             [float(n_err), float(n_cmd), float(n)],
                             *(mats[key].ravel() for key in ("A", "B", "C", "M", "K"))])
    return params, np.zeros(2 + 2 * n), (ST_XP, ST_XP + n)


# ----------------------------------------------------------------------------- design
def _disturbance(taps, primary, f, fs, time_constant_s, reference_rms, weighting):
    """(A_d, A_d for the LQR, C_d, Q_d, R_v, the LQR's gain^2 rule value, mode)."""
    n_err = taps.shape[0]
    if f is not None:
        mimo_rules.check_conditioning(taps, fs, f, "secondary")
        sigma_min = np.array([np.linalg.svd(s, compute_uv=False)[-1]
                              for s in mimo_rules.response_matrix(taps, fs, f)])
        a_d = scipy.linalg.block_diag(*[oscillators(f, fs)] * n_err)
        a_d_lqr = scipy.linalg.block_diag(*[oscillators(f, fs, LQR_DAMPING)] * n_err)
        c_d = np.kron(np.eye(n_err), np.tile([1.0, 0.0], f.size))
        q_d = np.eye(a_d.shape[0]) * (1.0 / (time_constant_s * fs)) ** 2
        gain2 = float(np.min((sigma_min * gain_at(weighting, fs, f)) ** 2))
        return a_d, a_d_lqr, c_d, q_d, np.eye(n_err), gain2, "tones"
    if primary is None:
        raise InputError("primary: a broadband lqg-mc (no frequencies) needs the primary path")
    p_taps = mimo_rules.check_taps(getattr(primary, "taps", None), "primary")
    if p_taps.shape[0] != n_err:
        raise InputError(f"primary: has {p_taps.shape[0]} errors, the secondary path has "
                         f"{n_err}")
    a_d, b_d, c_d = model.era_mimo(p_taps)
    q_d = b_d @ b_d.T * reference_rms**2
    r_v = 0.01 * reference_rms**2 * float(np.sum(p_taps**2)) / n_err * np.eye(n_err)
    sigma_min = np.array([np.linalg.svd(s, compute_uv=False)[-1]
                          for s in mimo_rules.response_matrix(taps, fs, BAND_HZ)])
    gain2 = float(np.mean((sigma_min * gain_at(weighting, fs, BAND_HZ)) ** 2))
    return a_d, a_d, c_d, q_d, r_v, gain2, "broadband"


def _weighted_model(a, a_lqr, b, c, m, weighting):
    """The model augmented with one weighting per error channel (module docstring): (A, A for
    the LQR, B, the measured C, M, H of the LQR cost); unchanged without a weighting."""
    if weighting is None:
        return a, a_lqr, b, c, m, c
    a_w, b_w, c_w, d_w = state_space(weighting["sos"])
    n_err, n = c.shape
    eye = np.eye(n_err)
    big_a_w, big_b_w, big_c_w = np.kron(eye, a_w), np.kron(eye, b_w[:, None]), np.kron(eye, c_w)
    n_w = big_a_w.shape[0]

    def augment(top):
        return np.block([[top, np.zeros((n, n_w))], [big_b_w @ c, big_a_w]])

    return (augment(a), augment(a_lqr), np.vstack([b, np.zeros((n_w, b.shape[1]))]),
            np.hstack([c, np.zeros((n_err, n_w))]), np.vstack([m, np.zeros((n_w, n_err))]),
            np.hstack([d_w * c, big_c_w]))


def design_lqg_mc(secondary, primary=None, frequencies_hz=None, *,
                  time_constant_s: float = rules.DEFAULT_TIME_CONSTANT_S,
                  effort_weight: float = DEFAULT_EFFORT_WEIGHT, reference_rms: float = 1.0,
                  comfort_weighting: str | None = None) -> tuple[dict, dict]:
    """Return (coefficients, notes) of the multichannel LQG on ``secondary`` (taps (n_err,
    n_cmd, L)); rules in the module docstring. InputError (one line) if S_hat is singular at a
    target, the channel counts disagree or the designed loop is unstable."""
    fs = float(secondary.fs_hz)
    taps = mimo_rules.check_taps(getattr(secondary, "taps", None), "secondary")
    n_err, n_cmd, _ = taps.shape
    rho = finite_number(effort_weight, "effort_weight", positive=True)
    tau = finite_number(time_constant_s, "time_constant_s", positive=True)
    weighting = weighting_coefficients(comfort_weighting, fs)
    f = None if frequencies_hz is None else rules.check_frequencies(frequencies_hz, fs,
                                                                    "frequencies_hz")
    a_d, a_d_lqr, c_d, q_d, r_v, gain2, mode = _disturbance(taps, primary, f, fs, tau,
                                                            reference_rms, weighting)
    a_s, b_s, c_s = model.era_mimo(taps)
    n_p = a_s.shape[0]
    a = scipy.linalg.block_diag(a_s, a_d)
    a_lqr = scipy.linalg.block_diag(a_s, a_d_lqr)
    b = np.vstack([b_s, np.zeros((a_d.shape[0], n_cmd))])
    c = np.hstack([c_s, c_d])
    m = model.kalman_filter_gain(a, c, scipy.linalg.block_diag(np.zeros((n_p, n_p)), q_d), r_v)
    a, a_lqr, b, c, m, h = _weighted_model(a, a_lqr, b, c, m, weighting)
    r_u = rho * gain2
    k = model.lqr_gain(a_lqr, b, h.T @ h, r_u * np.eye(n_cmd))
    coefficients = {
        "disturbance_model": mode, "frequencies_hz": f, "plant_order": int(n_p),
        "error_count": int(n_err), "command_count": int(n_cmd),
        "A": a, "B": b, "C": c, "D": np.zeros((n_err, n_cmd)), "M": m, "L": a @ m, "K": k,
        "weights": {"lqr_r": r_u,
                    "lqr_q": "C^T C" if weighting is None else
                    "H^T H, H = [D_w C, C_w] (the weighted errors)",
                    "kalman_r": float(r_v[0, 0]),
                    "kalman_q_disturbance": float(q_d[0, 0]) if mode == "tones" else None},
        "comfort_weighting": weighting,
    }
    mats = {key: np.asarray(value) for key, value in coefficients.items()
            if key in ("A", "B", "C", "D", "M", "L", "K")}
    radius = _check_model(coefficients, mats, fs, "lqg-mc")
    fir_radius = model.loop_radius(*model.fir_realisation(taps),
                                   model.controller_matrices(a, b, c, m, k))
    if not fir_radius < STABILITY_MARGIN:
        raise InputError(f"lqg-mc: the designed loop is unstable on the FIR S_hat itself "
                         f"(spectral radius {fir_radius:.6g} >= 1: the ERA model is too coarse)")
    fit = model.impulse_of(a_s, b_s, c_s, taps.shape[2])
    err = float(np.linalg.norm(fit[:, :, 1:] - taps[:, :, 1:]) / np.linalg.norm(taps[:, :, 1:]))
    notes = {"plant_order": n_p, "era_relative_error": err, "closed_loop_radius": radius,
             "closed_loop_radius_fir": fir_radius, "effort_weight": rho,
             "rule": f"R = r I, r = rho min_k sigma_min(S_hat(f_k))^2, rho = effort_weight = "
                     f"{rho:g}; q = (1/(tau fs))^2, tau = {tau:g} s; order: 99.99 % of the "
                     "block-Hankel energy, <= 16 per command"}
    if f is not None:
        notes["condition_numbers"] = mimo_rules.check_conditioning(taps, fs, f, "secondary")
    return coefficients, notes


# ----------------------------------------------------------------------------- registry
@dataclass(frozen=True)
class LqgMcOptions(lqg.LqgOptionFields):
    """Design options of the multichannel LQG baseline (the fields of
    :class:`design.controllers.lqg.LqgOptionFields`, per base channel and applied to every
    error channel); ``effort_weight`` rho sets R = rho min sigma_min(S(f_k))^2 I."""


def benchmark_options(scenario, plant, base_rms_m_s2: float) -> LqgMcOptions:
    """The tones of a scenario's first segment (as ``lqg``); on a random base (a broadband or
    road scenario, whose targets are only where attenuation is reported) the broadband model
    from P."""
    options = lqg.benchmark_options(LqgMcOptions, scenario, plant, base_rms_m_s2)
    if scenario.random_base:
        return dataclasses.replace(options, frequencies_hz=None)
    return options


def design(secondary, primary, options: LqgMcOptions) -> tuple[dict, dict]:
    """Registry entry: :func:`design_lqg_mc` with ``options``."""
    return lqg.design_with_options(design_lqg_mc, secondary, primary, options)


KIND = register_controller(ControllerKind(
    name="lqg-mc", code=CODE, build=build, design=design, options=LqgMcOptions,
    kernel=lqg_mc_kernel, uses_reference=False, tracks_frequency=lambda options: False,
    default_weight_limit=lqg.default_weight_limit,
    benchmark_options=benchmark_options,
    coefficients_schema={"$ref": "#/$defs/lqg_mc"},
    description="multichannel LQG baseline: Kalman filter on all errors, LQR on all commands",
    channels="multi",
))
