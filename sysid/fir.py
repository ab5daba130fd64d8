"""FIR path identification: plain least squares and kernel-regularised least squares.

Model y(n) = sum_j w_j u(n-j) + e(n), fitted on the samples n >= taps-1 (full input history).
Regularised: w ~ N(0, K), e ~ N(0, s2) (stable-spline prior, Pillonetto & De Nicolao):
  TC kernel K_ij = c lambda^max(i,j) (factored in closed form, see ``_tc_scales``).
The hyper-parameters (c, lambda, s2) maximise the marginal likelihood of y (computed
with L x L matrices only, by the Woodbury identity on a square-root factor of K), found by
scipy.optimize; the estimate then solves
  minimise ||y - Phi F z||^2 + s2 ||z||^2,   w = F z,   K = F F^T
with cvxpy + Clarabel (equal to the posterior mean).
"""

from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from scipy import linalg, optimize

from seatbase.errors import InputError
from sysid.timeseries import check_record


def regressor(u: np.ndarray, taps: int) -> np.ndarray:
    """Rows [u(n), u(n-1), ..., u(n-taps+1)] for n = taps-1 .. N-1.

    Parameters
    ----------
    u : np.ndarray
        Input record (N samples).
    taps : int
        Number of FIR taps L.

    Returns
    -------
    np.ndarray
        (N - L + 1, L) regressor matrix Phi (a strided view, not a copy).
    """
    u = np.asarray(u, float)
    return np.lib.stride_tricks.sliding_window_view(u, taps)[:, ::-1]


def fit_percent(y: np.ndarray, y_hat: np.ndarray) -> float:
    """Output fit, 100 (1 - ||y - y_hat|| / ||y - mean y||) in percent.

    Parameters
    ----------
    y : np.ndarray
        Measured output.
    y_hat : np.ndarray
        Predicted output, same length and unit.

    Returns
    -------
    float
        The fit in percent (100 is perfect; it can be negative).
    """
    y = np.asarray(y, float)
    return float(100 * (1 - np.linalg.norm(y - y_hat) / np.linalg.norm(y - y.mean())))


def tc_kernel(taps: int, c: float, lam: float) -> np.ndarray:
    """TC (tuned/correlated) stable-spline prior covariance K_ij = c lambda^max(i,j).

    Parameters
    ----------
    taps : int
        Number of FIR taps L.
    c : float
        Scale c (> 0), in the square of the tap unit.
    lam : float
        Decay lambda per tap, 0 < lambda < 1.

    Returns
    -------
    np.ndarray
        (L, L) covariance matrix K.
    """
    i = np.arange(taps)
    return c * lam ** np.maximum.outer(i, i)


def _tc_scales(taps: int, c: float, lam: float) -> np.ndarray:
    """d with K = U diag(d^2) U^T, U the upper-triangular matrix of ones (closed form).

    TC is the covariance of a Wiener process at the times lam^i, hence
    w_i = sum_{k>=i} d_k z_k with d_k^2 = c (lam^k - lam^(k+1)) and d_(L-1)^2 = c lam^(L-1).
    """
    powers = lam ** np.arange(taps)
    d2 = c * (powers - np.r_[powers[1:], 0.0])
    return np.sqrt(np.clip(d2, 0.0, None))


@dataclass(frozen=True)
class FirResult:
    """FIR estimate: ``taps``; for the regularised fit also the TC hyper-parameters."""

    taps: np.ndarray
    regularized: bool
    hyper: dict | None = None


def _unpack(theta):
    return np.exp(theta[0]), 1 / (1 + np.exp(-theta[1])), np.exp(theta[2])


def _neg_log_marginal(theta, gram_u, phi_y_u, yy, n):
    """-log p(y | c, lambda, s2) up to a constant, with L x L matrices only."""
    c, lam, s2 = _unpack(theta)
    d = _tc_scales(gram_u.shape[0], c, lam)
    a = s2 * np.eye(d.size) + d[:, None] * gram_u * d[None, :]
    try:
        chol = linalg.cho_factor(a)
    except linalg.LinAlgError:
        return 1e300
    b = d * phi_y_u
    quad = (yy - b @ linalg.cho_solve(chol, b)) / s2
    # log det(s2 I_n + Phi K Phi^T) = (n - L) log s2 + log det(s2 I_L + F^T Phi^T Phi F)
    logdet = (n - d.size) * np.log(s2) + 2 * np.sum(np.log(np.diag(chol[0])))
    return 0.5 * (quad + logdet)


def fit_fir(u: np.ndarray, y: np.ndarray, taps: int, regularized: bool = False) -> FirResult:
    """Identify an FIR of ``taps`` taps from input ``u`` to output ``y`` (module docstring).

    Parameters
    ----------
    u : np.ndarray
        Input record.
    y : np.ndarray
        Output record, same length.
    taps : int
        Number of FIR taps L (the record needs at least 2 L samples).
    regularized : bool, optional
        TC-regularised least squares (hyper-parameters by marginal likelihood) instead of plain
        least squares.

    Returns
    -------
    FirResult
        The taps (output unit per input unit; ``taps[0]`` multiplies u(n)) and, when
        regularised, ``hyper``: ``kernel``, ``c``, ``lambda``, ``noise_variance``.

    Raises
    ------
    InputError
        If the record is unusable (:func:`sysid.timeseries.check_record`) or the regularised
        solve fails.
    """
    u, y = check_record(u, y, taps)
    phi = regressor(u, taps)
    target = y[taps - 1 :]
    w_ls, *_ = np.linalg.lstsq(phi, target, rcond=None)
    if not regularized:
        return FirResult(w_ls, False)
    # Phi U: cumulative sums along the columns (independent of the hyper-parameters)
    phi_u = np.cumsum(phi, axis=1)
    gram_u = phi_u.T @ phi_u
    phi_y_u = phi_u.T @ target
    yy = float(target @ target)
    n = target.size
    s2_0 = max(float(np.mean((target - phi @ w_ls) ** 2)), 1e-12 * yy / n + 1e-300)
    c0 = max(float(np.max(w_ls**2)), 1e-12)
    best = None
    for lam0 in (0.8, 0.95, 0.99):
        theta0 = [np.log(c0), np.log(lam0 / (1 - lam0)), np.log(s2_0)]
        res = optimize.minimize(
            _neg_log_marginal, theta0, args=(gram_u, phi_y_u, yy, n), method="L-BFGS-B"
        )
        if best is None or res.fun < best.fun:
            best = res
    c, lam, s2 = _unpack(best.x)
    d = _tc_scales(taps, c, lam)
    # posterior mean: minimise ||y - Phi U diag(d) z||^2 + s2 ||z||^2, w = U diag(d) z
    z = cp.Variable(taps)
    scale = 1.0 / np.sqrt(s2)
    objective = cp.sum_squares(scale * (phi_u * d) @ z - scale * target) + cp.sum_squares(z)
    problem = cp.Problem(cp.Minimize(objective))
    problem.solve(solver=cp.CLARABEL)
    if z.value is None or problem.status not in ("optimal", "optimal_inaccurate"):
        raise InputError(f"regularised FIR: solver status {problem.status}")
    w = np.cumsum((d * z.value)[::-1])[::-1]
    hyper = {"kernel": "tc", "c": float(c), "lambda": float(lam), "noise_variance": float(s2)}
    return FirResult(w, True, hyper)


def identify_fir(u: np.ndarray, y: np.ndarray, taps: int, regularized: bool = False) -> np.ndarray:
    """Return the FIR taps (taps[0] multiplies u(n)); TC-regularised when ``regularized``.

    Parameters
    ----------
    u : np.ndarray
        Input record.
    y : np.ndarray
        Output record, same length.
    taps : int
        Number of FIR taps.
    regularized : bool, optional
        TC-regularised least squares (see :func:`fit_fir`).

    Returns
    -------
    np.ndarray
        (taps,) FIR taps, output unit per input unit.

    Raises
    ------
    InputError
        As :func:`fit_fir`.
    """
    return fit_fir(u, y, taps, regularized).taps
