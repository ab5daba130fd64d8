"""ISO 2631-1:1997 frequency weightings (Annex A), weighted r.m.s. and vibration dose value.

Each weighting is the product of up to four analog sections in s (rad/s), w_i = 2 pi f_i:

- band-limiting high-pass  Hh = s^2 / (s^2 + w1 s / Q1 + w1^2),  Q1 = 1/sqrt(2)
- band-limiting low-pass   Hl = w2^2 / (s^2 + w2 s / Q2 + w2^2),  Q2 = 1/sqrt(2)
- acceleration-velocity transition  Ht = (1 + s / w3) / (1 + s / (Q4 w4) + (s / w4)^2)
  (without the numerator's s term when f3 is infinite, absent when f4 is infinite too)
- upward step  Hs = (s^2 + w5 s / Q5 + w5^2) / (s^2 + w6 s / Q6 + w6^2)
  (absent when f5, f6 are infinite); gain K = 1 for every weighting here.

The corner values (``WEIGHTINGS``) are ISO 2631-1 Table A.2 as restated by ISO 8041 (the table
"Parameters and transfer functions of the frequency weightings (source: ISO 8041)" in the Larson
Davis HVM200 reference manual, https://www.easymanua.ls/larson-davis/hvm200/manual/686640?p=30):
Wk vertical (seat, z), Wd horizontal (x, y: fore-and-aft and lateral), We rotational (roll,
pitch, yaw), Wc seat-back (x), Wf motion sickness (z). The axis multiplying factors k of ISO
2631-1 Table 1 (e.g. 1.4 for Wd on the seat in health assessment, 0.4 for pitch We in comfort)
are not part of the weighting and are not applied.

Digital filters: the bilinear transform of each section with its corner frequencies pre-warped
(w -> 2 fs tan(w / (2 fs))), so every corner frequency is exact in the digital filter. Over
0.5-80 Hz at fs = 1 kHz the digital magnitude is within 1.5 % of the analog one for Wk, Wd, We
and Wc (measured 1.40-1.43 %; the low-pass at 100 Hz is the largest source;
:func:`digital_error` computes it for any weighting and fs; tested). Wf (motion sickness,
below 1 Hz) is within 0.1 % over 0.02-4 Hz.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import scipy.signal

from seatbase.errors import InputError

INF = math.inf
# f1, f2 (band limits), f3, f4, q4 (a-v transition), f5, q5, f6, q6 (upward step), Hz
WEIGHTINGS: dict[str, dict[str, float]] = {
    "Wk": {"f1": 0.4, "f2": 100.0, "f3": 12.5, "f4": 12.5, "q4": 0.63,
           "f5": 2.37, "q5": 0.91, "f6": 3.35, "q6": 0.91},
    "Wd": {"f1": 0.4, "f2": 100.0, "f3": 2.0, "f4": 2.0, "q4": 0.63,
           "f5": INF, "q5": 1.0, "f6": INF, "q6": 1.0},
    "We": {"f1": 0.4, "f2": 100.0, "f3": 1.0, "f4": 1.0, "q4": 0.63,
           "f5": INF, "q5": 1.0, "f6": INF, "q6": 1.0},
    "Wc": {"f1": 0.4, "f2": 100.0, "f3": 8.0, "f4": 8.0, "q4": 0.63,
           "f5": INF, "q5": 1.0, "f6": INF, "q6": 1.0},
    "Wf": {"f1": 0.08, "f2": 0.63, "f3": INF, "f4": 0.25, "q4": 0.86,
           "f5": 0.0625, "q5": 0.80, "f6": 0.10, "q6": 0.80},
}
AXES = {"Wk": "vertical (z) at the seat", "Wd": "horizontal (x, y) at the seat",
        "We": "rotational (roll, pitch, yaw) at the seat", "Wc": "seat-back (x)",
        "Wf": "vertical (z), motion sickness"}
ERROR_BAND_HZ = (0.5, 80.0)
#: The weighting of a sensor by the axis its name ends in (ISO 2631-1 seated comfort: vertical
#: Wk, fore-and-aft and lateral Wd, rotational We); a name ending in none of them is vertical.
#: The one place a sensor's comfort weighting is decided (:func:`sensor_weighting`).
SENSOR_AXIS_WEIGHTINGS = (("_pitch", "We"), ("_roll", "We"), ("_yaw", "We"),
                          ("_fore_aft", "Wd"), ("_lateral", "Wd"))


def check_name(name) -> dict[str, float]:
    """The corner values of weighting ``name``; one-line InputError for an unknown name.

    Parameters
    ----------
    name : str
        Weighting name, one of :data:`WEIGHTINGS` (``Wk``, ``Wd``, ``We``, ``Wc``, ``Wf``).

    Returns
    -------
    dict of str to float
        The corners f1 ... f6 (Hz, ``inf`` where a section is absent) and q4, q5, q6.

    Raises
    ------
    InputError
        If ``name`` is unknown.
    """
    if name not in WEIGHTINGS:
        raise InputError(f"weighting: unknown name {name!r} (known: {', '.join(WEIGHTINGS)})")
    return WEIGHTINGS[name]


def sensor_weighting(sensor_name: str) -> str:
    """The ISO 2631-1 weighting of sensor ``sensor_name`` by its axis suffix.

    Suffixes in :data:`SENSOR_AXIS_WEIGHTINGS`: "We" for ``*_pitch``, ``*_roll``, ``*_yaw``
    (rad/s^2), "Wd" for ``*_fore_aft`` and ``*_lateral``, "Wk" for any other (vertical, m/s^2).

    Parameters
    ----------
    sensor_name : str
        The sensor's name.

    Returns
    -------
    str
        The weighting's name.
    """
    for suffix, name in SENSOR_AXIS_WEIGHTINGS:
        if sensor_name.endswith(suffix):
            return name
    return "Wk"


def _corners_rad(name: str, fs_hz: float | None) -> dict[str, float]:
    """Corner angular frequencies (rad/s), pre-warped for ``fs_hz`` when given."""
    out = {}
    for key, value in check_name(name).items():
        if not key.startswith("f"):
            continue
        w = 2 * math.pi * value
        if fs_hz is not None and math.isfinite(w):
            w = 2 * fs_hz * math.tan(w / (2 * fs_hz))
        out["w" + key[1]] = w
    return out


def _sections(name: str, fs_hz: float | None) -> list[tuple[np.ndarray, np.ndarray]]:
    """The analog sections (num, den) in s of weighting ``name`` (corners pre-warped for
    ``fs_hz`` when given)."""
    c = check_name(name)
    w = _corners_rad(name, fs_hz)
    w1, w2, w3, w4, w5, w6 = (w[k] for k in ("w1", "w2", "w3", "w4", "w5", "w6"))
    out = [(np.array([1.0, 0.0, 0.0]), np.array([1.0, math.sqrt(2) * w1, w1**2])),
           (np.array([w2**2]), np.array([1.0, math.sqrt(2) * w2, w2**2]))]
    if math.isfinite(w4):
        num = np.array([w4**2 / w3, w4**2]) if math.isfinite(w3) else np.array([w4**2])
        out.append((num, np.array([1.0, w4 / c["q4"], w4**2])))
    if math.isfinite(w5):
        out.append((np.array([1.0, w5 / c["q5"], w5**2]),
                    np.array([1.0, w6 / c["q6"], w6**2])))
    return out


def analog_tf(name: str) -> tuple[np.ndarray, np.ndarray]:
    """The analog weighting as one transfer function (num, den), polynomials in s (rad/s).

    Parameters
    ----------
    name : str
        Weighting name, one of :data:`WEIGHTINGS` (``Wk``, ``Wd``, ``We``, ``Wc``, ``Wf``).

    Returns
    -------
    num : np.ndarray
        Numerator coefficients in decreasing powers of s (the product of the sections, K = 1).
    den : np.ndarray
        Denominator coefficients in decreasing powers of s.

    Raises
    ------
    InputError
        If ``name`` is unknown.
    """
    num, den = np.array([1.0]), np.array([1.0])
    for b, a in _sections(name, None):
        num, den = np.polymul(num, b), np.polymul(den, a)
    return num, den


def _frequencies(frequency_hz) -> np.ndarray:
    f = np.asarray(frequency_hz, dtype=float)
    if not np.all(np.isfinite(f)) or np.any(f < 0):
        raise InputError("frequency_hz: must be finite and >= 0")
    return f


def analog_response(name: str, frequency_hz) -> np.ndarray:
    """Complex analog response of weighting ``name`` at ``frequency_hz``.

    Parameters
    ----------
    name : str
        Weighting name, one of :data:`WEIGHTINGS` (``Wk``, ``Wd``, ``We``, ``Wc``, ``Wf``).
    frequency_hz : array_like
        Frequencies in Hz (finite, >= 0).

    Returns
    -------
    np.ndarray
        Complex W(j 2 pi f), the shape of ``frequency_hz``.

    Raises
    ------
    InputError
        If ``name`` is unknown or a frequency is negative or not finite.
    """
    s = 2j * np.pi * _frequencies(frequency_hz)
    h = np.ones_like(s)
    for b, a in _sections(name, None):
        h = h * np.polyval(b, s) / np.polyval(a, s)
    return h


def weighting_gain(name: str, frequency_hz) -> np.ndarray:
    """|W(f)| of weighting ``name`` (analog, the standard's definition) at ``frequency_hz``.

    Parameters
    ----------
    name : str
        Weighting name, one of :data:`WEIGHTINGS` (``Wk``, ``Wd``, ``We``, ``Wc``, ``Wf``).
    frequency_hz : array_like
        Frequencies in Hz (finite, >= 0).

    Returns
    -------
    np.ndarray
        The gain (dimensionless), the shape of ``frequency_hz``.

    Raises
    ------
    InputError
        If ``name`` is unknown or a frequency is negative or not finite.
    """
    return np.abs(analog_response(name, frequency_hz))


def sos(name: str, fs_hz: float) -> np.ndarray:
    """The digital weighting at ``fs_hz`` as second-order sections (scipy ``sos`` layout).

    Bilinear transform of each section with pre-warped corners (module docstring); cached,
    a copy is returned.

    Parameters
    ----------
    name : str
        Weighting name, one of :data:`WEIGHTINGS` (``Wk``, ``Wd``, ``We``, ``Wc``, ``Wf``).
    fs_hz : float
        Sampling rate in Hz (above twice the weighting's band limit f2).

    Returns
    -------
    np.ndarray
        (n_sections, 6) rows [b0, b1, b2, 1, a1, a2].

    Raises
    ------
    InputError
        If ``name`` is unknown or ``fs_hz`` is not above twice f2.
    """
    return _sos(name, float(fs_hz)).copy()


@functools.lru_cache(maxsize=32)
def _sos(name: str, fs_hz: float) -> np.ndarray:
    limit = 2 * check_name(name)["f2"]
    if not (math.isfinite(fs_hz) and fs_hz > limit):
        raise InputError(f"weighting {name}: sampling rate must exceed {limit:g} Hz "
                         f"(twice its band limit), got {fs_hz}")
    out = []
    for num, den in _sections(name, fs_hz):
        b, a = scipy.signal.bilinear(num, den, fs=fs_hz)
        b = np.concatenate([b, np.zeros(3 - b.size)])
        a = np.concatenate([a, np.zeros(3 - a.size)])
        out.append(np.concatenate([b / a[0], a / a[0]]))
    return np.array(out)


def digital_response(name: str, fs_hz: float, frequency_hz) -> np.ndarray:
    """Complex response of the digital weighting at ``fs_hz`` at ``frequency_hz``.

    Parameters
    ----------
    name : str
        Weighting name, one of :data:`WEIGHTINGS` (``Wk``, ``Wd``, ``We``, ``Wc``, ``Wf``).
    fs_hz : float
        Sampling rate in Hz (above twice the weighting's band limit f2).
    frequency_hz : array_like
        Frequencies in Hz (finite, >= 0).

    Returns
    -------
    np.ndarray
        (n,) complex response at the (at least 1-D) frequencies.

    Raises
    ------
    InputError
        If ``name`` is unknown, ``fs_hz`` too low or a frequency negative or not finite.
    """
    f = np.atleast_1d(_frequencies(frequency_hz))
    _, h = scipy.signal.sosfreqz(sos(name, fs_hz), worN=f, fs=fs_hz)
    return h


def digital_error(name: str, fs_hz: float, band_hz: tuple[float, float] = ERROR_BAND_HZ) -> float:
    """Largest relative magnitude error of the digital weighting against the analog one.

    Over ``band_hz``, on 200 log-spaced frequencies.

    Parameters
    ----------
    name : str
        Weighting name, one of :data:`WEIGHTINGS` (``Wk``, ``Wd``, ``We``, ``Wc``, ``Wf``).
    fs_hz : float
        Sampling rate in Hz (above twice the weighting's band limit f2).
    band_hz : tuple of float, optional
        (low, high) band in Hz, default :data:`ERROR_BAND_HZ` (0.5-80 Hz).

    Returns
    -------
    float
        The error max | |H_digital| - |H_analog| | / |H_analog| (a fraction).

    Raises
    ------
    InputError
        If ``name`` is unknown or ``fs_hz`` too low.
    """
    f = np.geomspace(band_hz[0], band_hz[1], 200)
    analog = weighting_gain(name, f)
    return float(np.max(np.abs(np.abs(digital_response(name, fs_hz, f)) - analog) / analog))


def _signal(signal, where: str) -> np.ndarray:
    x = np.asarray(signal, dtype=float)
    if x.ndim != 1:
        raise InputError(f"{where}: expected a 1-D signal, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InputError(f"{where}: contains NaN or infinity")
    return x


def weight(signal, fs_hz: float, name: str) -> np.ndarray:
    """The frequency-weighted acceleration a_w of ``signal``, filtered from rest.

    Parameters
    ----------
    signal : array_like
        1-D acceleration (m/s^2, or rad/s^2 for We), sampled at ``fs_hz``.
    fs_hz : float
        Sampling rate in Hz (above twice the weighting's band limit f2).
    name : str
        Weighting name, one of :data:`WEIGHTINGS` (``Wk``, ``Wd``, ``We``, ``Wc``, ``Wf``).

    Returns
    -------
    np.ndarray
        The weighted acceleration a_w, the same length and unit as ``signal``.

    Raises
    ------
    InputError
        If ``signal`` is not 1-D or not finite, ``name`` unknown or ``fs_hz`` too low.
    """
    return scipy.signal.sosfilt(sos(name, fs_hz), _signal(signal, "weight"))


def weighted_rms(signal, fs_hz: float, name: str | None = "Wk") -> float:
    """R.m.s. (m/s^2) of ``signal`` weighted by ``name`` (None: ``signal`` is already a_w).

    sqrt(mean(a_w^2)).

    Parameters
    ----------
    signal : array_like
        1-D acceleration (m/s^2), sampled at ``fs_hz``.
    fs_hz : float
        Sampling rate in Hz (unused when ``name`` is None).
    name : str or None, optional
        The weighting (default Wk); None: no weighting.

    Returns
    -------
    float
        The weighted r.m.s. in m/s^2.

    Raises
    ------
    InputError
        If ``signal`` is empty, not 1-D or not finite, ``name`` unknown or ``fs_hz`` too low.
    """
    a = _signal(signal, "weighted_rms") if name is None else weight(signal, fs_hz, name)
    if a.size == 0:
        raise InputError("weighted_rms: empty signal")
    return float(np.sqrt(np.mean(a * a)))


def vdv(signal, fs_hz: float, name: str | None = "Wk") -> float:
    """Vibration dose value (integral of a_w^4 dt)^(1/4) in m/s^1.75 (rectangle rule).

    Of ``signal`` weighted by ``name`` (None: ``signal`` is already a_w).

    Parameters
    ----------
    signal : array_like
        1-D acceleration (m/s^2), sampled at ``fs_hz``.
    fs_hz : float
        Sampling rate in Hz (positive).
    name : str or None, optional
        The weighting (default Wk); None: no weighting.

    Returns
    -------
    float
        The VDV in m/s^1.75.

    Raises
    ------
    InputError
        If ``fs_hz`` is not positive, ``signal`` not 1-D or not finite, or ``name`` unknown.
    """
    if not (math.isfinite(fs_hz) and fs_hz > 0):
        raise InputError(f"vdv: fs_hz must be > 0, got {fs_hz}")
    a = _signal(signal, "vdv") if name is None else weight(signal, fs_hz, name)
    return float((np.sum(a**4) / fs_hz) ** 0.25)
