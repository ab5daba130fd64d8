"""Starting poles of lightly damped structures: LSCF, stabilisation diagram, automatic choice.

Implemented here from Guillaume, Verboven, Vanlanduit, Van der Auweraer and Peeters, "A
poly-reference implementation of the least-squares complex frequency-domain estimator", IMAC
XXI (2003), in its single-input, common-denominator form: every output o has the model
H_o(z) = N_o(z) / D(z) with z = exp(j w Ts) and Ts = 1 / (2 f_max) (the band maps onto the
upper unit half circle), and the weighted linearised equation error
W_ok (N_o(z_k) - H_ok D(z_k)), W_ok = 1 / std(H_ok), is minimised. Eliminating the numerators
gives the reduced normal matrix M = sum_o (T_o - S_o^T R_o^-1 S_o) of size n + 1; with the
highest denominator coefficient fixed to 1 the poles of order n follow from one linear solve.
All orders come from the leading blocks of the matrices of the highest order. sdypy-EMA's LSCF
was not used: it takes no weights and needs a frequency grid from 0 Hz, while the periodic
estimator gives only the excited lines of a band with their variances.

Stabilisation: a pole of order n is *stable* when a pole of order n - 2 lies within
``FREQ_TOL`` in frequency and ``DAMP_TOL`` in damping (relative). Physical poles stay put as the
order grows, noise poles wander. The automatic choice clusters the stable poles by frequency
(within ``CLUSTER_TOL``) and keeps the clusters found at a ``MIN_SHARE`` of the orders at least,
splitting a cluster that holds two poles of one order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from seatbase.errors import InputError

FREQ_TOL = 0.01
DAMP_TOL = 0.05
CLUSTER_TOL = 0.004
MIN_SHARE = 0.4
MAX_DAMPING = 0.8


@dataclass(frozen=True)
class StabilisationDiagram:
    """Poles per model order: ``orders`` (n_orders,) and, per order, arrays of the poles'
    ``frequency_hz``, ``damping`` and ``stable`` flags (poles of positive frequency, positive
    damping below ``MAX_DAMPING``, inside the band)."""

    orders: tuple[int, ...]
    frequency_hz: tuple[np.ndarray, ...]
    damping: tuple[np.ndarray, ...]
    stable: tuple[np.ndarray, ...]
    band_hz: tuple[float, float]


@dataclass(frozen=True)
class PoleChoice:
    """The poles chosen from a diagram: ``frequency_hz``, ``damping`` and the share of the
    orders at which each was stable (``share``)."""

    frequency_hz: np.ndarray
    damping: np.ndarray
    share: np.ndarray


def _normal_blocks(f_hz, h, std, order):
    """R_o, S_o, T_o of the highest order for every output."""
    ts = 1 / (2 * f_hz.max())
    z = np.exp(1j * 2 * np.pi * f_hz * ts)
    basis = z[:, None] ** np.arange(order + 1)[None, :]
    blocks = []
    for ho, so in zip(h, std, strict=True):
        w = 1 / so
        x = w[:, None] * basis
        y = -(w * ho)[:, None] * basis
        # Re(a^H b) = Re(a)^T Re(b) + Im(a)^T Im(b): real products are several times faster
        xs, ys = np.vstack([x.real, x.imag]), np.vstack([y.real, y.imag])
        blocks.append((xs.T @ xs, xs.T @ ys, ys.T @ ys))
    return blocks, ts


def lscf_diagram(f_hz, h, std, band_hz, max_order: int) -> StabilisationDiagram:
    """Poles of every even order 2 .. ``max_order`` (module docstring).

    Parameters
    ----------
    f_hz : (n_f,) array
        Frequencies of the FRF values, Hz (inside the band).
    h, std : (n_out, n_f) arrays
        FRFs and their standard uncertainties.
    band_hz : (float, float)
        Band the poles must lie in, Hz.
    max_order : int
        Highest denominator order (twice the number of modes it can hold).
    """
    f_hz = np.asarray(f_hz, float)
    h = np.atleast_2d(h)
    std = np.atleast_2d(std)
    if max_order < 2 or h.shape[0] * f_hz.size < max_order + 2:
        raise InputError(f"too few FRF values ({h.shape[0]} x {f_hz.size}) for model order"
                         f" {max_order}")
    blocks, ts = _normal_blocks(f_hz, h, std, max_order)
    orders, freqs, damps, stable = [], [], [], []
    previous = None
    for n in range(2, max_order + 1, 2):
        m = np.zeros((n + 1, n + 1))
        for r, s, t in blocks:
            rn, sn = r[: n + 1, : n + 1], s[: n + 1, : n + 1]
            m += t[: n + 1, : n + 1] - sn.T @ np.linalg.solve(rn, sn)
        a = np.linalg.lstsq(m[:n, :n], -m[:n, n], rcond=None)[0]
        roots = np.roots(np.r_[1.0, a[::-1]])
        lam = np.log(roots.astype(complex)) / ts
        keep = lam.imag > 0
        lam = lam[keep]
        fk = np.abs(lam) / (2 * np.pi)
        zk = -lam.real / np.abs(lam)
        ok = (zk > 0) & (zk < MAX_DAMPING) & (fk >= band_hz[0]) & (fk <= band_hz[1])
        fk, zk = fk[ok], zk[ok]
        order = np.argsort(fk)
        fk, zk = fk[order], zk[order]
        flags = np.zeros(fk.size, bool)
        if previous is not None and previous[0].size:
            for i, (fi, zi) in enumerate(zip(fk, zk, strict=True)):
                j = int(np.argmin(np.abs(previous[0] - fi)))
                flags[i] = (abs(previous[0][j] - fi) <= FREQ_TOL * fi
                            and abs(previous[1][j] - zi) <= DAMP_TOL * zi)
        orders.append(n)
        freqs.append(fk)
        damps.append(zk)
        stable.append(flags)
        previous = (fk, zk)
    return StabilisationDiagram(tuple(orders), tuple(freqs), tuple(damps), tuple(stable),
                                (float(band_hz[0]), float(band_hz[1])))


def choose_poles(diagram: StabilisationDiagram, modes: int | None = None,
                 extra: int = 0) -> PoleChoice:
    """Poles that are stable over many orders (module docstring).

    Every cluster stable at ``MIN_SHARE`` of the orders at least (or, if none is, the most
    stable one), and the ``extra`` next most stable clusters whatever their share; with
    ``modes`` given, at most the ``modes`` most stable of them all. Each pole is
    the median of its cluster.
    """
    rows = [(fi, zi, n) for n, f, z, s in zip(diagram.orders, diagram.frequency_hz,
                                               diagram.damping, diagram.stable, strict=True)
            for fi, zi in zip(f[s], z[s], strict=True)]
    if not rows:
        raise InputError("no stable pole in the stabilisation diagram: the band holds no"
                         " resonance the data determine")
    rows.sort()
    clusters, current = [], [rows[0]]
    for row in rows[1:]:
        if row[0] - current[-1][0] <= CLUSTER_TOL * row[0]:
            current.append(row)
        else:
            clusters.append(current)
            current = [row]
    clusters.append(current)
    clusters = [part for c in clusters for part in _split(c)]
    share = np.array([len({r[2] for r in c}) for c in clusters]) / len(diagram.orders)
    rank = np.argsort(-share, kind="stable")
    chosen = rank[: max(np.count_nonzero(share >= MIN_SHARE), 1) + extra]
    if modes is not None:
        chosen = chosen[:modes]
    chosen = sorted(chosen, key=lambda i: np.median([r[0] for r in clusters[i]]))
    f = np.array([np.median([r[0] for r in clusters[i]]) for i in chosen])
    z = np.array([np.median([r[1] for r in clusters[i]]) for i in chosen])
    return PoleChoice(f, z, share[chosen])


def _split(cluster):
    """Split a cluster holding two poles of one order at its widest frequency gap."""
    orders = [r[2] for r in cluster]
    if len(orders) == len(set(orders)) or len(cluster) < 2:
        return [cluster]
    gaps = np.diff([r[0] for r in cluster])
    cut = int(np.argmax(gaps)) + 1
    return [*_split(cluster[:cut]), *_split(cluster[cut:])]


def diagram_png(diagram: StabilisationDiagram, choice: PoleChoice, f_hz, h) -> bytes:
    """Stabilisation diagram over the FRF magnitudes, chosen poles marked, as PNG bytes."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5))
    for n, f, s in zip(diagram.orders, diagram.frequency_hz, diagram.stable, strict=True):
        ax.plot(f[~s], np.full(np.count_nonzero(~s), n), "o", ms=2, color="0.7")
        ax.plot(f[s], np.full(np.count_nonzero(s), n), "+", ms=5, color="C0")
    for fk in choice.frequency_hz:
        ax.axvline(fk, color="C3", lw=0.8)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("model order")
    ax.set_xlim(*diagram.band_hz)
    twin = ax.twinx()
    for ho in np.atleast_2d(h):
        twin.semilogy(f_hz, np.abs(ho), lw=0.8, alpha=0.7)
    twin.set_ylabel("|H|")
    ax.set_title("stabilisation diagram (+ stable in frequency 1 % and damping 5 %;"
                 " red: chosen)", fontsize=9)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buffer.getvalue()
