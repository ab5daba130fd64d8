"""State-space pieces of the multichannel LQG (``lqg-mc``): MIMO ERA, gains, closed-loop radii.

MIMO realisation of S_hat (n_err, n_cmd, L) (``taps[i, j, k]`` multiplies command j k samples
before error i): the common leading delay d (the first tap index at which any path reaches 1 %
of the largest |tap| of all paths, at least 1; tap 0 is never used, the loop is strictly causal)
becomes one shift chain of d - 1 states per command; the rest, the block Markov parameters
Y_k = taps[:, :, d + k], is realised by Ho-Kalman / ERA on the block Hankel matrix (R block rows
and columns, R = min(floor((L - d) / 2), 60)). Order rule: the smallest order keeping 99.99 % of
the Hankel singular-value energy, at most ``ERA_MAX_ORDER_PER_COMMAND`` (16) per command,
reduced one by one until the realisation is stable.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from seatbase.errors import InputError

ERA_ENERGY = 0.9999
ERA_MAX_ORDER_PER_COMMAND = 16
ERA_MAX_BLOCK_ROWS = 60


def leading_delay_mimo(taps: np.ndarray) -> int:
    """The first tap index at which any path reaches 1 % of the overall peak |tap| (>= 1)."""
    peak_per_tap = np.max(np.abs(taps), axis=(0, 1))
    first = int(np.argmax(peak_per_tap >= 0.01 * np.max(peak_per_tap)))
    return max(first, 1)


def _block_hankel(h: np.ndarray, rows: int, shift: int) -> np.ndarray:
    """Block Hankel matrix [Y_{r + c + shift}] (rows x rows blocks of n_out x n_in)."""
    return np.block([[h[:, :, r + c + shift] for c in range(rows)] for r in range(rows)])


def era_mimo(taps: np.ndarray, max_order: int | None = None):
    """Return (A, B (n, n_in), C (n_out, n)) with
    y(n) = sum_{k>=1} C A^(k-1) B u(n-k) ~ sum_{k>=1} taps[:, :, k] u(n-k) (module docstring)."""
    taps = np.asarray(taps, dtype=float)
    n_out, n_in, _ = taps.shape
    if not np.any(taps[:, :, 1:]):
        raise InputError("secondary.taps: all taps after tap 0 are zero")
    d = leading_delay_mimo(taps)
    h = taps[:, :, d:]
    rows = max(min(h.shape[2] // 2, ERA_MAX_BLOCK_ROWS), 2)
    if h.shape[2] < 2 * rows:
        h = np.concatenate([h, np.zeros((n_out, n_in, 2 * rows - h.shape[2]))], axis=2)
    h0 = _block_hankel(h, rows, 0)
    h1 = _block_hankel(h, rows, 1)
    u, s, vt = np.linalg.svd(h0)
    energy = np.cumsum(s**2) / np.sum(s**2)
    limit = ERA_MAX_ORDER_PER_COMMAND * n_in if max_order is None else max_order
    order = int(min(limit, np.searchsorted(energy, ERA_ENERGY) + 1, np.count_nonzero(s)))
    while order >= 1:
        root = np.sqrt(s[:order])
        a = (u[:, :order].T @ h1 @ vt[:order].T) / np.outer(root, root)
        if np.max(np.abs(np.linalg.eigvals(a))) < 1.0:
            break
        order -= 1
    if order < 1:
        raise InputError("secondary.taps: no stable low-order realisation found")
    b = root[:, None] * vt[:order, :n_in]
    c = u[:n_out, :order] * root
    chain = d - 1
    n = n_in * chain + order
    big_a = np.zeros((n, n))
    big_b = np.zeros((n, n_in))
    big_c = np.zeros((n_out, n))
    for j in range(n_in):
        if chain:
            big_b[j * chain, j] = 1.0
            for i in range(1, chain):
                big_a[j * chain + i, j * chain + i - 1] = 1.0
            big_a[n_in * chain:, j * chain + chain - 1] = b[:, j]
        else:
            big_b[:, j] = b[:, j]
    big_a[n_in * chain:, n_in * chain:] = a
    big_c[:, n_in * chain:] = c
    return big_a, big_b, big_c


def impulse_of(a: np.ndarray, b: np.ndarray, c: np.ndarray, length: int) -> np.ndarray:
    """taps (n_out, n_in, length) of a realisation: taps[:, :, 0] = 0, taps[:, :, k] =
    C A^(k-1) B."""
    out = np.zeros((c.shape[0], b.shape[1], length))
    x = b.copy()
    for k in range(1, length):
        out[:, :, k] = c @ x
        x = a @ x
    return out


def model_response(a, b, c, fs_hz: float, frequencies_hz) -> np.ndarray:
    """C (z I - A)^-1 B at z = exp(j 2 pi f / fs): (n_f, n_out, n_in) complex."""
    eye = np.eye(a.shape[0])
    return np.stack([c @ np.linalg.solve(np.exp(2j * np.pi * f / fs_hz) * eye - a, b)
                     for f in np.atleast_1d(frequencies_hz)])


def kalman_filter_gain(a, c, q, r):
    """Steady-state FILTER gain M (n x n_err): x(n|n) = x(n|n-1) + M (e - C x(n|n-1))."""
    p = scipy.linalg.solve_discrete_are(a.T, c.T, q, r)
    return np.linalg.solve(c @ p @ c.T + r, c @ p).T


def lqr_gain(a, b, q, r):
    """Steady-state LQR gain K (n_cmd x n), u = -K x, for the cost sum x'Qx + u'Ru."""
    p = scipy.linalg.solve_discrete_are(a, b, q, r)
    return np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)


def controller_matrices(a, b, c, m, k):
    """(A_c, B_c, C_c, D_c) of the LQG controller as a system from the errors to the commands:
    x_f = (I - M C) x_p + M e, u = -K x_f, x_p <- A x_f + B u."""
    i_mc = np.eye(a.shape[0]) - m @ c
    return a @ i_mc - b @ k @ i_mc, a @ m - b @ k @ m, -k @ i_mc, -k @ m


def loop_radius(a_s, b_s, c_s, controller) -> float:
    """Spectral radius of the plant (A_s, B_s, C_s) in closed loop with the ``controller``
    matrices (disturbances removed)."""
    a_c, b_c, c_c, d_c = controller
    top = np.hstack([a_s + b_s @ d_c @ c_s, b_s @ c_c])
    bottom = np.hstack([b_c @ c_s, a_c])
    return float(np.max(np.abs(np.linalg.eigvals(np.vstack([top, bottom])))))


def fir_realisation(taps: np.ndarray):
    """An exact realisation of the FIR (n_out, n_in, L) taps[:, :, 1:]: one shift register of
    L - 1 states per input."""
    n_out, n_in, length = taps.shape
    lag = length - 1
    a = np.zeros((n_in * lag, n_in * lag))
    b = np.zeros((n_in * lag, n_in))
    c = np.zeros((n_out, n_in * lag))
    for j in range(n_in):
        b[j * lag, j] = 1.0
        for i in range(1, lag):
            a[j * lag + i, j * lag + i - 1] = 1.0
        c[:, j * lag:(j + 1) * lag] = taps[:, j, 1:]
    return a, b, c
