"""Reproduction of thesis section 7.6: off-line and on-line identification of S(s), LMS vs FBLMS.

Set-up (thesis 7.6 and 7.8): S(s) = 1.2 * 157^2 / (s^2 + 2 0.2 157 s + 157^2), zero-order-hold
sampled at 1 kHz; 256-tap models; white identification noise v of variance 1e-4 (the
simulation value of the thesis); ``DURATION_S`` of data. Off-line the measured error is
d = S v; on-line a 10 Hz tone is added to it, ``TONE_DB`` above the power of S v at the error
sensor (the thesis does not give the tone's level).

Fairness: both methods see exactly the same x = v and d, the same number of samples, and the
same step: time-domain LMS with the normalised step mu_bar (mu = mu_bar / (L sigma_v^2)),
FBLMS with mu0 = 2 mu_bar, which is the same step (block LMS with mu0 / (2 L sigma_v^2)) in
every bin when c = 0. FBLMS's only extra is its normalisation by input power plus c times the
smoothed error power per bin (sysid.adaptive), constants ``FBLMS_C`` and ``FBLMS_BETA``.

Figures: normalised misalignment ||s - s_hat||^2 / ||s||^2 (dB) against the 256-tap truncation
of the true impulse response, and the largest |phase(S_hat / S)| over 1-25 Hz (0.25 Hz grid).
The thesis shows these as plots only (Figures 7.8-7.11): off-line both estimates "very close",
on-line FBLMS "generally good", phase error "well within" 90 degrees, LMS "greatly corrupted".
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np
from scipy import signal

from sysid import adaptive

FS_HZ = 1000.0
TAPS = 256
NOISE_VARIANCE = 1e-4
DURATION_S = 200.0
TONE_HZ = 10.0
TONE_DB = 20.0
MU_BAR = 0.05
FBLMS_C = 1.0
FBLMS_BETA = 0.99
PHASE_BAND_HZ = (1.0, 25.0)


def thesis_secondary_path(fs_hz: float = FS_HZ):
    """(b, a) of the ZOH-sampled S(s) = 1.2 157^2 / (s^2 + 2 0.2 157 s + 157^2).

    Parameters
    ----------
    fs_hz : float, optional
        Sampling rate in Hz.

    Returns
    -------
    b : np.ndarray
        Numerator of the discrete transfer function.
    a : np.ndarray
        Its denominator.
    """
    wn = 157.0
    b, a, _ = signal.cont2discrete(([1.2 * wn**2], [1.0, 2 * 0.2 * wn, wn**2]), 1 / fs_hz, "zoh")
    return np.ravel(b), np.ravel(a)


def misalignment_db(estimate: np.ndarray, truth: np.ndarray) -> float:
    """10 log10(||s - s_hat||^2 / ||s||^2).

    Parameters
    ----------
    estimate : np.ndarray
        Estimated impulse response s_hat (taps).
    truth : np.ndarray
        True impulse response s, same length.

    Returns
    -------
    float
        The normalised misalignment in dB.
    """
    return float(10 * np.log10(np.sum((estimate - truth) ** 2) / np.sum(truth**2)))


def max_phase_error_deg(estimate, truth, fs_hz=FS_HZ, band_hz=PHASE_BAND_HZ) -> float:
    """Largest |angle(S_hat / S)| in degrees over ``band_hz`` (0.25 Hz grid).

    Parameters
    ----------
    estimate : np.ndarray
        Estimated FIR taps S_hat.
    truth : np.ndarray
        True FIR taps S.
    fs_hz : float, optional
        Sampling rate in Hz.
    band_hz : tuple of float, optional
        (low, high) band in Hz, both ends included.

    Returns
    -------
    float
        The largest phase error in degrees (0 to 180).
    """
    f = np.arange(band_hz[0], band_hz[1] + 1e-9, 0.25)
    _, h_true = signal.freqz(truth, 1, worN=f, fs=fs_hz)
    _, h_est = signal.freqz(estimate, 1, worN=f, fs=fs_hz)
    return float(np.max(np.abs(np.degrees(np.angle(h_est / h_true)))))


@dataclass(frozen=True)
class Reproduction:
    """Records (method, mode, misalignment_db, max_phase_error_deg), the taps, a text table."""

    records: list[dict]
    truth: np.ndarray
    estimates: dict[tuple[str, str], np.ndarray]
    settings: dict

    @property
    def table(self) -> str:
        """Plain-text table: ours beside the thesis's qualitative result.

        Returns
        -------
        str
            One line per record: method, mode, misalignment (dB), largest phase error (deg) and the
            thesis's words for it.
        """
        thesis = {("lms", "offline"): "very close (Fig. 7.8/7.9)",
                  ("fblms", "offline"): "very close (Fig. 7.8/7.9)",
                  ("lms", "online"): "greatly corrupted (Fig. 7.10/7.11)",
                  ("fblms", "online"): "generally good, phase < 90 deg (Fig. 7.11)"}
        lines = [f"{'method':7s} {'mode':8s} {'misalignment dB':>16s} {'max phase err deg':>18s}"
                 "  thesis"]
        for r in self.records:
            lines.append(f"{r['method']:7s} {r['mode']:8s} {r['misalignment_db']:16.1f}"
                         f" {r['max_phase_error_deg']:18.1f}  {thesis[(r['method'], r['mode'])]}")
        return "\n".join(lines)


def online_identification(
    seed: int = 0, duration_s: float = DURATION_S, tone_db: float = TONE_DB,
    mu_bar: float = MU_BAR, c: float = FBLMS_C, beta: float = FBLMS_BETA,
) -> Reproduction:
    """Run the four identifications of section 7.6 and score them.

    LMS and FBLMS, off-line (d = S v) and on-line (d plus the 10 Hz tone), on the same data
    (module docstring).

    Parameters
    ----------
    seed : int, optional
        Seed of the identification noise v and of the tone's phase.
    duration_s : float, optional
        Length of the data in s.
    tone_db : float, optional
        Power of the on-line tone above that of S v at the error sensor, in dB.
    mu_bar : float, optional
        Normalised LMS step (FBLMS uses mu0 = 2 mu_bar).
    c : float, optional
        FBLMS weight of the smoothed error power in its per-bin normalisation.
    beta : float, optional
        FBLMS smoothing factor of the power estimates (0 < beta < 1).

    Returns
    -------
    Reproduction
        The records (misalignment in dB, largest phase error in deg over 1-25 Hz), the true
        256-tap response, the four estimates and the settings.
    """
    b, a = thesis_secondary_path()
    truth = signal.lfilter(b, a, np.r_[1.0, np.zeros(TAPS - 1)])
    n = round(duration_s * FS_HZ)
    rng = np.random.default_rng(seed)
    v = rng.normal(0.0, np.sqrt(NOISE_VARIANCE), n)
    d_clean = signal.lfilter(b, a, v)
    amplitude = np.sqrt(2 * np.mean(d_clean**2) * 10 ** (tone_db / 10))
    phase = rng.uniform(0, 2 * np.pi)
    tone = amplitude * np.sin(2 * np.pi * TONE_HZ * np.arange(n) / FS_HZ + phase)
    records, estimates = [], {}
    for mode, d in (("offline", d_clean), ("online", d_clean + tone)):
        runs = {
            "lms": adaptive.lms_identify(v, d, TAPS, mu_bar=mu_bar),
            "fblms": adaptive.fblms_identify(v, d, TAPS, mu0=2 * mu_bar, beta=beta, c=c),
        }
        for method, res in runs.items():
            estimates[(method, mode)] = res.taps
            records.append({
                "method": method,
                "mode": mode,
                "misalignment_db": round(misalignment_db(res.taps, truth), 2),
                "max_phase_error_deg": round(max_phase_error_deg(res.taps, truth), 2),
            })
    settings = {"fs_hz": FS_HZ, "taps": TAPS, "noise_variance": NOISE_VARIANCE,
                "duration_s": duration_s, "tone_hz": TONE_HZ, "tone_db": tone_db,
                "tone_amplitude": float(amplitude), "mu_bar": mu_bar, "fblms_mu0": 2 * mu_bar,
                "fblms_c": c, "fblms_beta": beta, "seed": seed}
    return Reproduction(records, truth, estimates, settings)


def online_identification_plot(result: Reproduction) -> bytes:
    """PNG: magnitude and phase of S and the four estimates (Figures 7.9 and 7.11).

    Parameters
    ----------
    result : Reproduction
        The result of :func:`online_identification`.

    Returns
    -------
    bytes
        The PNG image, off-line on the left, on-line on the right, 0.5-100 Hz.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = np.linspace(0.5, 100.0, 500)
    _, h_true = signal.freqz(result.truth, 1, worN=f, fs=FS_HZ)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for col, mode in enumerate(("offline", "online")):
        axes[0, col].semilogy(f, np.abs(h_true), "k", lw=2, label="true S")
        axes[1, col].plot(f, np.degrees(np.unwrap(np.angle(h_true))), "k", lw=2)
        for method, style in (("lms", "r--"), ("fblms", "b-.")):
            _, h = signal.freqz(result.estimates[(method, mode)], 1, worN=f, fs=FS_HZ)
            axes[0, col].semilogy(f, np.abs(h), style, label=method)
            axes[1, col].plot(f, np.degrees(np.unwrap(np.angle(h))), style)
        axes[0, col].set_title(f"{mode} identification")
        axes[0, col].legend()
        axes[1, col].set_xlabel("frequency (Hz)")
    axes[0, 0].set_ylabel("magnitude")
    axes[1, 0].set_ylabel("phase (deg)")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    return buffer.getvalue()
