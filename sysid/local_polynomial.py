"""Leakage-free FRF of random excitation with its noise variance: the local polynomial method.

Pintelon, Schoukens, Vandersteen and Barbe, "Estimation of nonparametric noise and FRF models
for multivariable systems - Part I: theory", Mechanical Systems and Signal Processing 24
(2010), for one input and several outputs. With U(k), Y(k) the DFTs of the whole record
(X(k) = sum_t x(t) e^(-j 2 pi k t / N) / sqrt(N)) the output at the 2n + 1 lines k + r,
r = -n..n, around line k is

    Y(k + r) = G(k + r) U(k + r) + T(k + r) + V(k + r),

with the FRF G and the transient (leakage) term T (from the initial and final states) smooth in
frequency and approximated by polynomials of degree R in r. Linear least squares on the
window gives G(k) (the constant term of G), T(k) and the residual E. The noise variance per
line is sigma_V^2 = ||E||^2 / q, q = 2n + 1 - 2 (R + 1) degrees of freedom, and
var G(k) = sigma_V^2(k) [(K^H K)^-1]_00 (K the window's regression matrix). Because the noise
spectrum is smooth but the single-line estimate has only q degrees of freedom (and the
residual is inflated where a resonance is sharper than the window), sigma_V^2 is replaced by
its running median over ``SMOOTH_WINDOWS`` windows, divided by the median of chi^2(2q) / 2q
(the median of an unbiased variance estimate of q complex degrees of freedom).

Unlike a Welch H1 no window is applied to the data, so a lightly damped resonance is not
smeared (the transient term removes the leakage of the aperiodic record), and no segment
length has to be chosen.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage, stats

from seatbase.errors import InputError

DEGREE = 2
HALF_WIDTH = 6
SMOOTH_WINDOWS = 4


def lpm_frf(u, y, fs_hz: float, degree: int = DEGREE, half_width: int = HALF_WIDTH):
    """FRF, its variance and the output noise variance by the local polynomial method.

    Parameters
    ----------
    u : (N,) array
        Input (any unit).
    y : (n_out, N) array
        Outputs.
    fs_hz : float
        Sampling rate, Hz.
    degree : int
        Polynomial degree R of G and T over the window.
    half_width : int
        n: the window is the 2n + 1 lines centred on each line.

    Returns
    -------
    f_hz : (n_f,) array
        Line frequencies k fs / N, Hz (k = n .. N/2 - n - 1, DC and the window's edge lines
        left out).
    g : (n_out, n_f) complex array
        FRF, output unit per input unit.
    variance : (n_out, n_f) array
        E|G_hat - G|^2 of each value.
    noise_variance : (n_out, n_f) array
        Output noise variance per line, E|V(k)|^2, in output unit^2 (DFT scaled as above).
    input_power : (n_f,) array
        |U(k)|^2 (input unit^2).
    """
    u = np.asarray(u, float)
    y = np.atleast_2d(np.asarray(y, float))
    q = 2 * half_width + 1 - 2 * (degree + 1)
    if q < 1:
        raise InputError(f"local polynomial method: 2 x {half_width} + 1 lines cannot hold"
                         f" degree {degree} (no degree of freedom left)")
    n = u.size
    lines = np.arange(max(half_width, 1), n // 2 - half_width)
    if lines.size < 8:
        raise InputError(f"record of {n} samples is too short for the local polynomial method")
    scale = 1 / np.sqrt(n)
    uk = np.fft.rfft(u) * scale
    yk = np.fft.rfft(y, axis=-1) * scale
    r = np.arange(-half_width, half_width + 1)
    powers = (r[:, None] / half_width) ** np.arange(degree + 1)[None, :]
    window = lines[:, None] + r[None, :]
    uw = uk[window]
    kmat = np.concatenate([uw[:, :, None] * powers[None], np.broadcast_to(
        powers[None], (lines.size, *powers.shape)).astype(complex)], axis=2)
    qmat, rmat = np.linalg.qr(kmat)
    eye = np.broadcast_to(np.eye(rmat.shape[-1]), rmat.shape)
    rinv = np.linalg.solve(rmat, eye)
    k00 = np.sum(np.abs(rinv[:, 0, :]) ** 2, axis=-1)
    g, noise = [], []
    for yo in yk:
        yw = yo[window]
        coef = np.einsum("lij,li->lj", qmat.conj(), yw)
        theta = np.einsum("lij,lj->li", rinv, coef)
        resid = yw - np.einsum("lij,lj->li", qmat, coef)
        sigma2 = np.sum(np.abs(resid) ** 2, axis=1) / q
        size = SMOOTH_WINDOWS * (2 * half_width + 1) + 1
        smooth = ndimage.median_filter(sigma2, size=size, mode="nearest")
        smooth /= stats.chi2.median(2 * q) / (2 * q)
        g.append(theta[:, 0])
        noise.append(np.maximum(smooth, np.finfo(float).tiny))
    noise = np.array(noise)
    f_hz = lines * fs_hz / n
    return f_hz, np.array(g), noise * k00[None, :], noise, np.abs(uk[lines]) ** 2
