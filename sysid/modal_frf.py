"""Modal identification of lightly damped structures from measured FRFs, common poles.

Model of output o (pole-residue form, lambda_k = -z_k w_k + j w_k sqrt(1 - z_k^2),
w_k = 2 pi f_k)::

    H_o(jw) = sum_k [ r_ok / (jw - lambda_k) + conj(r_ok) / (jw - conj(lambda_k)) ]
              + high_o + low_o / (jw)^2

The poles are common to every output; the complex residues r_ok and the real residual terms
(``high``: modes above the band, ``low``: modes below it) belong to each output. Steps:

1. starting poles from the LSCF stabilisation diagram (``sysid.lscf``), chosen automatically
   or the ``modes`` most stable ones;
2. residues and residual terms by weighted linear least squares with the poles fixed (LSFD);
3. refinement of everything by CasADi/IPOPT (exact derivatives) on the FRF error weighted by
   the inverse noise variance of each value, sum_ok |H_o(f_k) - H_ok|^2 / var H_ok, with bounds:
   f_k inside the band, 1e-5 <= z_k <= ``lscf.MAX_DAMPING`` (stable, under-damped poles; the
   bound is far above the damping of a seat with an occupant, zeta 0.05-0.4). With the FRF's
   noise variances this is the frequency-domain maximum-likelihood estimate (Pintelon and
   Schoukens 2012, chapter 9) for Gaussian FRF errors;
4. standard uncertainties from the weighted Jacobian J of the optimum (Gauss-Newton Fisher
   information), cov = s^2 (J^T J)^-1 with s^2 the cost per degree of freedom, and those of
   the static gains -2 Re(r / lambda) to first order; a mode whose residues are below 3
   standard uncertainties at every output, or whose damping is, is not determined by the data
   (spurious, or one of a pair that splits one resonance): the least significant such mode is
   dropped and the rest refined again, until every mode is determined.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from seatbase.errors import InputError
from sysid import lscf
from sysid.frf import MeasuredFrf

MIN_DAMPING = 1e-5
SIGNIFICANCE = 3.0
_IPOPT = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.max_iter": 500,
          "ipopt.tol": 1e-10}


@dataclass(frozen=True)
class ModalModel:
    """Common-pole modal model of one input to ``residues.shape[0]`` outputs (module docstring).

    ``frequency_hz``, ``damping`` (n_modes,); ``residues`` (n_out, n_modes) complex, in output
    unit per input unit times rad/s; ``high``, ``low`` (n_out,) residual terms (output per
    input, and that times (rad/s)^2).
    """

    frequency_hz: np.ndarray
    damping: np.ndarray
    residues: np.ndarray
    high: np.ndarray
    low: np.ndarray

    @property
    def poles(self) -> np.ndarray:
        """Continuous poles lambda_k (rad/s) of positive imaginary part."""
        w = 2 * np.pi * self.frequency_hz
        return -self.damping * w + 1j * w * np.sqrt(1 - self.damping**2)

    def frequency_response(self, f_hz) -> np.ndarray:
        """H (n_out, n_f) at ``f_hz`` (Hz)."""
        s = 2j * np.pi * np.asarray(f_hz, float)
        lam = self.poles
        modal = (self.residues[:, :, None] / (s[None, None, :] - lam[None, :, None])
                 + np.conj(self.residues)[:, :, None]
                 / (s[None, None, :] - np.conj(lam)[None, :, None]))
        return modal.sum(axis=1) + self.high[:, None] + self.low[:, None] / s[None, :] ** 2

    def static_gains(self) -> np.ndarray:
        """Each mode's term at s = 0, (n_out, n_modes): -2 Re(r conj(lambda)) / |lambda|^2."""
        lam = self.poles
        return -2 * np.real(self.residues * np.conj(lam)[None, :]) / np.abs(lam)[None, :] ** 2

    def taps(self, fs_hz: float, n_taps: int) -> np.ndarray:
        """FIR taps (n_out, n_taps) of the modes and ``high``, by impulse invariance.

        h[n] = T g(nT) with g(t) = sum_k 2 Re(r_ok exp(lambda_k t)), h[0] halved (the jump of
        g at t = 0), plus ``high`` at n = 0. The ``low`` term (a double integrator of the
        modes below the band) has no FIR form and is left out.
        """
        t = np.arange(n_taps) / fs_hz
        g = 2 * np.real(self.residues[:, :, None] * np.exp(self.poles[None, :, None] * t))
        h = g.sum(axis=1) / fs_hz
        h[:, 0] = h[:, 0] / 2 + self.high
        return h


@dataclass(frozen=True)
class ModalIdentification:
    """Result of ``identify_modes``: the refined ``model``, the standard uncertainties of its
    ``frequency_hz`` and ``damping`` (``frequency_std_hz``, ``damping_std``) and of each
    mode's static gain per output (``gain_std``, (n_out, n_modes)), the LSCF
    ``diagram`` and its ``choice``, the weighted cost per degree of freedom
    (``cost_per_dof``, about 1 when the model explains the FRFs down to their noise), and the
    number of modes dropped as not determined (``dropped``)."""

    model: ModalModel
    frequency_std_hz: np.ndarray
    damping_std: np.ndarray
    gain_std: np.ndarray
    diagram: lscf.StabilisationDiagram
    choice: lscf.PoleChoice
    cost_per_dof: float
    dropped: int


def _basis(f_hz, frequency_hz, damping):
    """Columns of the linear LSFD problem for one output (n_f, 2 n_modes + 2), complex."""
    s = 2j * np.pi * f_hz
    w = 2 * np.pi * frequency_hz
    lam = -damping * w + 1j * w * np.sqrt(1 - damping**2)
    a = 1 / (s[:, None] - lam[None, :])
    b = 1 / (s[:, None] - np.conj(lam)[None, :])
    # r = x + j y: r a + conj(r) b = x (a + b) + y j (a - b)
    return np.column_stack([a + b, 1j * (a - b), np.ones_like(s), 1 / s**2])


def lsfd(frf: MeasuredFrf, frequency_hz, damping) -> ModalModel:
    """Residues and residual terms by weighted linear least squares, poles fixed."""
    frequency_hz = np.asarray(frequency_hz, float)
    damping = np.asarray(damping, float)
    k = frequency_hz.size
    basis = _basis(frf.frequency_hz, frequency_hz, damping)
    residues, high, low = [], [], []
    for ho, so in zip(frf.h, frf.std, strict=True):
        a = basis / so[:, None]
        b = ho / so
        x = np.linalg.lstsq(np.vstack([a.real, a.imag]), np.r_[b.real, b.imag], rcond=None)[0]
        residues.append(x[:k] + 1j * x[k : 2 * k])
        high.append(x[2 * k])
        low.append(x[2 * k + 1])
    return ModalModel(frequency_hz, damping, np.array(residues), np.array(high), np.array(low))


def _refine(frf: MeasuredFrf, start: ModalModel):
    """CasADi/IPOPT refinement of ``start``; returns (model, std of f, std of z, cost/dof,
    residue significance (n_out, n_modes))."""
    n_out, k = start.residues.shape
    f_hz = frf.frequency_hz
    w = 2 * np.pi * f_hz
    scale_r = np.maximum(np.abs(start.residues).max(axis=1), np.finfo(float).tiny)
    scale_h = np.maximum(np.abs(frf.h).max(axis=1), np.finfo(float).tiny)
    n_par = 2 * k + n_out * (2 * k + 2)
    x = ca.MX.sym("x", n_par)
    fk = start.frequency_hz * x[:k]
    zk = x[k : 2 * k]
    residuals = []
    for o in range(n_out):
        base = 2 * k + o * (2 * k + 2)
        rr = scale_r[o] * x[base : base + k]
        ri = scale_r[o] * x[base + k : base + 2 * k]
        hi = scale_h[o] * x[base + 2 * k]
        lo = scale_h[o] * w.min() ** 2 * x[base + 2 * k + 1]
        re = hi - lo / w**2
        im = ca.MX.zeros(f_hz.size)
        for m in range(k):
            wk = 2 * np.pi * fk[m]
            sigma = zk[m] * wk
            wd = wk * ca.sqrt(1 - zk[m] ** 2)
            # r/(jw - lam) + conj(r)/(jw - conj(lam)), lam = -sigma + j wd
            for sign in (1.0, -1.0):
                den_re, den_im = sigma, w - sign * wd
                mag = den_re**2 + den_im**2
                num_re, num_im = rr[m], sign * ri[m]
                re += (num_re * den_re + num_im * den_im) / mag
                im += (num_im * den_re - num_re * den_im) / mag
        # each of Re and Im carries half of E|H_hat - H|^2
        weight = np.sqrt(2) / frf.std[o]
        residuals += [weight * (re - frf.h[o].real), weight * (im - frf.h[o].imag)]
    res = ca.vertcat(*residuals)
    cost = ca.sumsqr(res)
    solver = ca.nlpsol("modal_frf", "ipopt", {"x": x, "f": cost}, _IPOPT)
    band = frf.band_hz
    lbx = np.r_[band[0] / start.frequency_hz, np.full(k, MIN_DAMPING), np.full(n_par - 2 * k,
                                                                                -np.inf)]
    ubx = np.r_[band[1] / start.frequency_hz, np.full(k, lscf.MAX_DAMPING),
                np.full(n_par - 2 * k, np.inf)]
    x0 = [np.ones(k), np.clip(start.damping, MIN_DAMPING, lscf.MAX_DAMPING)]
    for o in range(n_out):
        x0 += [start.residues[o].real / scale_r[o], start.residues[o].imag / scale_r[o],
               [start.high[o] / scale_h[o]], [start.low[o] / (scale_h[o] * w.min() ** 2)]]
    sol = solver(x0=np.concatenate(x0), lbx=lbx, ubx=ubx)
    xs = np.asarray(sol["x"]).ravel()
    jac = np.asarray(ca.Function("modal_jacobian", [x], [ca.jacobian(res, x)])(xs))
    dof = max(res.shape[0] - n_par, 1)
    s2 = float(sol["f"]) / dof
    cov = s2 * np.linalg.pinv(jac.T @ jac)
    std = np.sqrt(np.maximum(np.diag(cov), 0))
    residues, high, low, significance, gain_std = [], [], [], [], []
    fk, zk = start.frequency_hz * xs[:k], xs[k : 2 * k]
    lam, dlam = _pole_derivatives(fk, zk)
    for o in range(n_out):
        base = 2 * k + o * (2 * k + 2)
        r = scale_r[o] * (xs[base : base + k] + 1j * xs[base + k : base + 2 * k])
        sr = scale_r[o] * np.hypot(std[base : base + k], std[base + k : base + 2 * k])
        residues.append(r)
        significance.append(np.abs(r) / np.maximum(sr, np.finfo(float).tiny))
        high.append(scale_h[o] * xs[base + 2 * k])
        low.append(scale_h[o] * w.min() ** 2 * xs[base + 2 * k + 1])
        stds = []
        for m in range(k):
            # static gain -2 Re(r / lambda): gradient in the scaled (f, z, Re r, Im r)
            dg = 2 * r[m] / lam[m] ** 2
            grad = np.array([np.real(dg * dlam[0, m]) * start.frequency_hz[m],
                             np.real(dg * dlam[1, m]), -2 * np.real(1 / lam[m]) * scale_r[o],
                             2 * np.imag(1 / lam[m]) * scale_r[o]])
            idx = [m, k + m, base + m, base + k + m]
            stds.append(float(np.sqrt(max(grad @ cov[np.ix_(idx, idx)] @ grad, 0.0))))
        gain_std.append(stds)
    model = ModalModel(fk, zk, np.array(residues), np.array(high), np.array(low))
    return (model, start.frequency_hz * std[:k], std[k : 2 * k], np.array(gain_std), s2,
            np.array(significance))


def _pole_derivatives(frequency_hz, damping):
    """Poles lambda (K,) and their derivatives in (f, z), (2, K)."""
    w = 2 * np.pi * frequency_hz
    root = np.sqrt(1 - damping**2)
    lam = -damping * w + 1j * w * root
    return lam, np.stack([2 * np.pi * (-damping + 1j * root), w * (-1 - 1j * damping / root)])


def identify_modes(frf: MeasuredFrf, modes: int | None = None,
                   max_order: int | None = None, extra: int = 0) -> ModalIdentification:
    """Common-pole modal model of the FRFs ``frf`` (module docstring).

    Parameters
    ----------
    frf : MeasuredFrf
        FRFs of one input to one or more outputs on the band, with variances.
    modes : int, optional
        Most modes to keep (a cap on the stabilisation diagram's choice); default no cap.
    max_order : int, optional
        Highest LSCF order (default: twice the number of lines divided by 3, at most 80).
    extra : int
        Start from this many more of the diagram's clusters than it would choose
        (``lscf.choose_poles``), for an order chosen by validation.
    """
    n_values = frf.frequency_hz.size
    if max_order is None:
        max_order = int(min(80, 2 * (n_values // 3)))
    if modes is not None and not 1 <= modes <= max_order // 2:
        raise InputError(f"--modes {modes} must be between 1 and {max_order // 2} for"
                         f" {n_values} frequency lines")
    diagram = lscf.lscf_diagram(frf.frequency_hz, frf.h, frf.std, frf.band_hz, max_order)
    choice = lscf.choose_poles(diagram, modes, extra)
    model = lsfd(frf, choice.frequency_hz, choice.damping)
    dropped = 0
    while True:
        model, f_std, z_std, g_std, s2, significance = _refine(frf, model)
        weak = np.all(significance < SIGNIFICANCE, axis=0) | (z_std * SIGNIFICANCE
                                                               > model.damping)
        if not weak.any() or weak.size == 1:
            break
        keep = np.ones(weak.size, bool)
        keep[np.argmin(np.where(weak, significance.max(axis=0), np.inf))] = False
        dropped += 1
        model = ModalModel(model.frequency_hz[keep], model.damping[keep],
                           model.residues[:, keep], model.high, model.low)
    order = np.argsort(model.frequency_hz)
    model = ModalModel(model.frequency_hz[order], model.damping[order],
                       model.residues[:, order], model.high, model.low)
    return ModalIdentification(model, f_std[order], z_std[order], g_std[:, order], diagram,
                               choice, s2, dropped)
