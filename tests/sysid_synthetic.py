"""Synthetic structures for the identification tests: lightly damped modes, several outputs.

A structure is a sum of modes H_o(s) = sum_k phi_ok w_k^2 / (s^2 + 2 z_k w_k s + w_k^2) from one
force input to each output; it is discretised exactly for a zero-order-held input (so its poles
are exactly exp(lambda_k / fs)) and simulated from rest, transient included.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from sysid.multisine import multisine


@dataclass(frozen=True)
class Structure:
    """Modes (``frequency_hz``, ``damping``) and mode shapes ``shapes`` (n_out, n_modes)."""

    frequency_hz: np.ndarray
    damping: np.ndarray
    shapes: np.ndarray
    fs_hz: float

    def _discrete(self, output: int):
        a, b, c, d = self._continuous(output)
        ad, bd, cd, dd, _ = signal.cont2discrete((a, b, c, d), 1 / self.fs_hz, method="zoh")
        return ad, bd, cd, dd

    def _continuous(self, output: int):
        blocks, bs, cs = [], [], []
        for f, z, phi in zip(self.frequency_hz, self.damping, self.shapes[output], strict=True):
            w = 2 * np.pi * f
            blocks.append(np.array([[0.0, 1.0], [-w * w, -2 * z * w]]))
            bs.append([0.0, 1.0])
            cs.append([phi * w * w, 0.0])
        n = 2 * len(blocks)
        a = np.zeros((n, n))
        for i, blk in enumerate(blocks):
            a[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = blk
        return a, np.concatenate(bs)[:, None], np.concatenate(cs)[None, :], np.zeros((1, 1))

    def response(self, u: np.ndarray) -> np.ndarray:
        """Outputs (n_out, n) for the input ``u`` held between samples, from rest."""
        out = []
        for o in range(self.shapes.shape[0]):
            ad, bd, cd, dd = self._discrete(o)
            _, yo, _ = signal.dlsim((ad, bd, cd, dd, 1 / self.fs_hz), u)
            out.append(yo.ravel())
        return np.array(out)

    def frequency_response(self, f_hz: np.ndarray) -> np.ndarray:
        """True FRF (n_out, n_f) of the sampled system at ``f_hz``."""
        z = np.exp(2j * np.pi * np.asarray(f_hz) / self.fs_hz)
        out = []
        for o in range(self.shapes.shape[0]):
            ad, bd, cd, dd = self._discrete(o)
            eye = np.eye(ad.shape[0])
            out.append([(cd @ np.linalg.solve(zk * eye - ad, bd) + dd)[0, 0] for zk in z])
        return np.array(out)


def eight_modes(fs_hz: float = 400.0, seed: int = 3) -> Structure:
    """Eight modes with 0.5-2 % damping in 2-15 Hz, three outputs with random mode shapes."""
    rng = np.random.default_rng(seed)
    f = np.array([2.6, 3.7, 5.1, 6.4, 8.2, 9.9, 11.8, 13.9])
    z = np.array([0.005, 0.012, 0.02, 0.008, 0.015, 0.01, 0.006, 0.018])
    shapes = rng.uniform(0.4, 1.0, (3, 8)) * rng.choice([-1.0, 1.0], (3, 8))
    return Structure(f, z, shapes, fs_hz)


def close_pair(fs_hz: float = 400.0) -> Structure:
    """Two modes 1.5 % apart (8.0 and 8.12 Hz, 1 % damping) and one at 5 Hz, three outputs.

    Output 0 sees mostly the 8.0 Hz mode, output 1 mostly the 8.12 Hz one (the other at 5 % of
    it), output 2 both: outputs 0 and 1 alone show one mode where there are two.
    """
    f = np.array([5.0, 8.0, 8.12])
    z = np.array([0.01, 0.01, 0.01])
    shapes = np.array([[0.8, 1.0, 0.05], [0.5, 0.05, 1.0], [-0.7, 0.6, -0.6]])
    return Structure(f, z, shapes, fs_hz)


def multisine_record(structure: Structure, period_s: float, periods: int = 8,
                     noise: float = 0.05, band_hz=(2.0, 15.0), seed: int = 0):
    """(u, y): a 2-15 Hz multisine through ``structure``, ``noise`` x r.m.s. output noise."""
    u = multisine(band_hz, period_s, periods, structure.fs_hz, seed=seed).channels["u"]
    y0 = structure.response(u)
    rng = np.random.default_rng(seed + 100)
    y = y0 + noise * np.std(y0, axis=1, keepdims=True) * rng.standard_normal(y0.shape)
    return u, y
