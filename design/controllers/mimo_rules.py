"""Rules of the multichannel narrow-band FXLMS: conditioning, step rule, stability, optimum.

Notation at one target tone f (phasors, e^{j 2 pi f t}): S(f) the n_err x n_cmd secondary
response (``taps[i, j, k]`` multiplies command j k samples before error i), S_hat(f) the model's,
D the primary disturbance at the errors, V the commands (one complex weight per actuator, the
two real weights w_s, w_c of a sin/cos pair: V = w_c - j w_s), E = D + S V the errors. With
unit sin/cos references the kernel's mean update is (the 1/2 is the mean of sin^2)

    V <- V - (mu / 2) F^H E,   F = S_hat P,

where P is the step rule's preconditioner (below); mode m of the weight error then decays as
(1 - mu lambda_m) with lambda_m the eigenvalues of (1/2) P S_hat^H S (``lambda_eff`` here), so
the loop converges when every Re(lambda_m) > 0 and mu < 2 Re(lambda_m) / |lambda_m|^2 (slow
adaptation; the delay of S lowers the true bound). With S_hat = S, P = I and one channel this is
the single-channel rule: lambda = |S|^2 / 2.

Step rules (``step_rule``)
    "newton" (default): P = (S_hat^H S_hat + delta I)^-1, delta = ``regularization`` x
    trace(S_hat^H S_hat) (+ a floor), mu = alpha = 2 / (tau fs). With S_hat = S every mode whose
    eigenvalue sigma_m^2 of S^H S is large against delta converges at the chosen time constant
    tau (its lambda_eff = sigma_m^2 / (2 (sigma_m^2 + delta)) ~ 1/2); a weak mode (sigma_m^2 <~
    delta) is slowed instead of being driven with a gain 1 / sigma_m^2. The trade-off: the
    weak mode (e.g. pitch, which needs opposite commands at the two actuators) is cancelled as
    fast as the strong one, at the cost of a large gain along the weak direction, where errors
    of S_hat weigh most; delta (default 1 % of the trace) bounds that gain and the condition
    limit refuses an S_hat on which it would not help.
    "normalised": P = I / (trace(S_hat^H S_hat) + floor), mu = alpha: the single-channel rule
    with |S_hat|^2 replaced by the trace (>= the largest eigenvalue, so it is always stable);
    the strong mode converges at about tau, mode m at tau trace / sigma_m^2 (slow for a weak
    mode: the condition number squared times slower).
    "absolute": P = I, mu = the given ``step_size`` (checked against the bound above).
On line, the traces are max(trace of the current S_hat, trace of the off-line S0), as in the
single-channel kernel (the step never exceeds the off-line rule when a noisy estimate dips).

Conditioning: an S_hat whose condition number sigma_max / sigma_min at a target exceeds
``MAX_CONDITION`` (100: the weak direction then needs 100 times the command per unit of error,
and a 1 % error of S_hat rotates it by about as much as it is worth) is refused with one line,
as is a target where S_hat has fewer errors than commands (S_hat^H S_hat singular).
"""

from __future__ import annotations

import numpy as np

from seatbase.errors import InputError

MAX_CONDITION = 100.0
DEFAULT_REGULARIZATION = 0.01


def check_taps(taps, field: str = "secondary_taps") -> np.ndarray:
    """Return S (n_err, n_cmd, L) as a finite float array, or raise InputError naming it."""
    try:
        s = np.asarray(taps, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{field}: expected an (n_err, n_cmd, L) array of numbers") from None
    if s.ndim != 3 or min(s.shape) == 0:
        raise InputError(f"{field}: expected an (n_err, n_cmd, L) array, got shape {s.shape}")
    if not np.all(np.isfinite(s)):
        raise InputError(f"{field}: contains NaN or infinity")
    return s


def declared_taps(coefficients: dict, where: str) -> np.ndarray:
    """A document's ``secondary_taps`` checked against its declared ``error_count``,
    ``command_count`` and ``secondary_tap_count`` (InputError naming the field)."""
    taps = check_taps(coefficients.get("secondary_taps"), f"{where}.secondary_taps")
    declared = (coefficients.get("error_count"), coefficients.get("command_count"),
                coefficients.get("secondary_tap_count"))
    if declared != taps.shape:
        raise InputError(f"{where}.secondary_taps: shape {taps.shape} disagrees with error_count,"
                         f" command_count, secondary_tap_count = {declared}")
    return taps


def response_matrix(taps: np.ndarray, fs_hz: float, frequencies_hz) -> np.ndarray:
    """S(f) = sum_k taps[:, :, k] exp(-j 2 pi f k / fs): (n_f, n_err, n_cmd) complex."""
    f = np.atleast_1d(np.asarray(frequencies_hz, dtype=float))
    k = np.arange(np.shape(taps)[-1])
    phasors = np.exp(-2j * np.pi * np.outer(f, k) / fs_hz)
    return np.einsum("fk,ijk->fij", phasors, np.asarray(taps, dtype=float))


def check_conditioning(taps: np.ndarray, fs_hz: float, frequencies_hz,
                       field: str = "secondary_taps") -> np.ndarray:
    """Condition numbers of S_hat at the targets; InputError if singular or beyond the limit."""
    return check_response_conditioning(response_matrix(taps, fs_hz, frequencies_hz),
                                       frequencies_hz, field)


def check_response_conditioning(responses: np.ndarray, frequencies_hz,
                                field: str = "secondary_taps") -> np.ndarray:
    """:func:`check_conditioning` on given responses S_hat(f) (n_f, n_err, n_cmd), e.g. those
    of a state-space model."""
    n_err, n_cmd = np.shape(responses)[1:]
    if n_err < n_cmd:
        raise InputError(f"{field}: {n_err} errors for {n_cmd} commands: S_hat^H S_hat is "
                         "singular at every frequency (give at least as many errors)")
    out = []
    for f, s in zip(np.atleast_1d(frequencies_hz), responses, strict=True):
        sigma = np.linalg.svd(s, compute_uv=False)
        condition = sigma[0] / sigma[-1] if sigma[-1] > 0 else np.inf
        if not condition <= MAX_CONDITION:
            raise InputError(f"{field}: S_hat is singular at {float(f):g} Hz (condition number "
                             f"{condition:.3g} > {MAX_CONDITION:g})")
        out.append(condition)
    return np.array(out)


def preconditioner(shat: np.ndarray, rule: str, regularization: float, floor: float,
                   trace_floor: float = 0.0) -> np.ndarray:
    """P (n_cmd x n_cmd) of ``rule`` at one tone from S_hat(f) (see the module docstring)."""
    gram = shat.conj().T @ shat
    trace = max(float(np.real(np.trace(gram))), trace_floor)
    eye = np.eye(gram.shape[0])
    if rule == "newton":
        return np.linalg.inv(gram + (regularization * trace + floor) * eye)
    if rule == "normalised":
        return eye / (trace + floor)
    return eye


def effective_eigenvalues(shat_f: np.ndarray, s_f: np.ndarray, rule: str,
                          regularization: float, floor: float) -> np.ndarray:
    """lambda_eff: eigenvalues of (1/2) P S_hat^H S at one tone (mode m decays as 1 - mu l_m)."""
    p = preconditioner(shat_f, rule, regularization, floor)
    return np.linalg.eigvals(0.5 * p @ shat_f.conj().T @ s_f)


def stability_report(shat_taps, s_taps, fs_hz: float, frequencies_hz, steps, rule: str,
                     regularization: float = DEFAULT_REGULARIZATION,
                     floor: float = 0.0) -> dict:
    """Per target: eigenvalues of S_hat^H S, lambda_eff, the bound on mu and the mode time
    constants (s) at the given steps. ``stable`` is False when a Re(lambda_eff) <= 0 or a step
    is at or above its bound 2 Re(lambda) / |lambda|^2."""
    shat_f = response_matrix(shat_taps, fs_hz, frequencies_hz)
    s_f = response_matrix(s_taps, fs_hz, frequencies_hz)
    report = {"frequencies_hz": [], "eig_shat_h_s": [], "lambda_eff": [], "step_bound": [],
              "mode_time_constants_s": [], "stable": True}
    for f, sh, s, mu in zip(np.atleast_1d(frequencies_hz), shat_f, s_f, np.atleast_1d(steps),
                            strict=True):
        lam = effective_eigenvalues(sh, s, rule, regularization, floor)
        bound = float(np.min(np.where(lam.real > 0, 2 * lam.real / np.abs(lam) ** 2, 0.0)))
        decay = np.abs(1.0 - mu * lam)
        with np.errstate(divide="ignore"):
            tau = np.where(decay < 1.0, -1.0 / (fs_hz * np.log(decay)), np.inf)
        report["frequencies_hz"].append(float(f))
        report["eig_shat_h_s"].append(np.linalg.eigvals(sh.conj().T @ s))
        report["lambda_eff"].append(lam)
        report["step_bound"].append(bound)
        report["mode_time_constants_s"].append(tau)
        if not (np.all(lam.real > 0) and mu < bound):
            report["stable"] = False
    return report


def check_stability(shat_taps, s_taps, fs_hz, frequencies_hz, steps, rule, regularization,
                    floor, field: str = "step_size") -> dict:
    """:func:`stability_report`, raising InputError (one line) at the first unstable target."""
    report = stability_report(shat_taps, s_taps, fs_hz, frequencies_hz, steps, rule,
                              regularization, floor)
    for f, lam, bound, mu in zip(report["frequencies_hz"], report["lambda_eff"],
                                 report["step_bound"], np.atleast_1d(steps), strict=True):
        if not np.all(lam.real > 0):
            raise InputError(f"{field}: at {f:g} Hz an eigenvalue of S_hat^H S has a real part "
                             f"<= 0 ({lam[np.argmin(lam.real)]:.3g}): the loop diverges")
        if not mu < bound:
            raise InputError(f"{field}: {mu:g} at {f:g} Hz is above the stability bound "
                             f"2 Re(lambda)/|lambda|^2 = {bound:.3g}")
    return report


def predicted_residual(s_taps, p_taps, fs_hz: float, frequencies_hz, base_phasors) -> dict:
    """The least-squares optimum at each tone: the residual the errors keep when the commands
    minimise sum_i |E_i|^2 (zero when S is square and regular).

    Parameters
    ----------
    s_taps : S (n_err, n_cmd, L); p_taps : P (n_err, n_base, Lp).
    base_phasors : (n_f, n_base) complex amplitudes of the base inputs at each tone.

    Returns
    -------
    dict of (n_f, n_err) arrays: ``primary`` |D| and ``residual`` |E_opt| (error unit), and
    ``attenuation_db`` = 20 log10(|D| / |E_opt|) per error (inf where cancelled exactly), plus
    ``commands`` (n_f, n_cmd) the optimal complex command amplitudes.
    """
    s_f = response_matrix(check_taps(s_taps), fs_hz, frequencies_hz)
    p_f = response_matrix(check_taps(p_taps, "primary_taps"), fs_hz, frequencies_hz)
    b = np.asarray(base_phasors, dtype=complex).reshape(len(s_f), -1)
    d = np.einsum("fib,fb->fi", p_f, b)
    v = np.stack([-np.linalg.lstsq(s, di, rcond=None)[0] for s, di in zip(s_f, d, strict=True)])
    e = d + np.einsum("fij,fj->fi", s_f, v)
    with np.errstate(divide="ignore"):
        attenuation = 20.0 * np.log10(np.abs(d) / np.abs(e))
    return {"primary": np.abs(d), "residual": np.abs(e), "attenuation_db": attenuation,
            "commands": v}
