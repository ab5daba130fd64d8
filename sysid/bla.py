"""Best linear approximation (BLA) from M random-phase multisine realisations of P periods.

Pintelon and Schoukens, *System Identification*, 2nd ed. 2012, ch. 3 (the robust method). The
record holds M realisations one after another (``sysid.multisine.multisine_realisations``), P
periods of N samples each, the first period of each a transient (the structure's response
must have settled within it: choose the period longer than its slowest decay). With U_mp(k),
Y_mp(k) the DFTs of steady period p = 2..P (P' = P - 1 of them) of realisation m on excited
line k:

- G_m = mean_p Y_mp / mean_p U_mp, the realisation's FRF;
- its noise variance from the spread over the periods (first order, the input's noise
  included): s2_m = sum_p |Y_mp - G_m U_mp|^2 / (|mean_p U_mp|^2 P' (P' - 1));
- the BLA G = mean_m G_m with three variances of that estimate (one realisation's are M times
  larger): total var_tot = sum_m |G_m - G|^2 / (M (M - 1)), noise var_n = mean_m s2_m / M, and
  stochastic nonlinear distortion var_nl = var_tot - var_n (0 where negative).

On a linear system with Gaussian noise var_tot / var_n follows F(2 (M - 1), 2 M (P' - 1)): at
each line it exceeds the F quantile ``LEVEL`` with probability 1 - LEVEL. Distortion is
detected in the band when more lines exceed it than a binomial(lines, 1 - LEVEL) count reaches
with probability 1 - ``FALSE_ALARM`` (``exceedance_test``).

Detection lines (``odd`` and ``odd-odd`` grids): on an unexcited line in the band a linear
system's output is noise only; mean_m |mean_p Y_mp|^2 over the noise variance of that mean,
mean_m sum_p |Y_mp - mean_p Y_mp|^2 / (P' (P' - 1)), follows F(2 M, 2 M (P' - 1)), tested the
same way per kind: ``even`` lines (even nonlinearities) and the unexcited ``odd`` lines of the
odd-odd grid (odd nonlinearities).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy import stats

from seatbase.errors import InputError
from sysid.frf import MeasuredFrf
from sysid.multisine import GRIDS, grid_lines
from sysid.paths import PathModel
from sysid.timeseries import read_design

LEVEL = 0.99
FALSE_ALARM = 1e-3
MIN_INPUT_SHARE = 0.5
MAX_INPUT_CHANGE = 0.25
FS_TOLERANCE = 1e-6
DESIGN_KEYS = ("band_hz", "grid", "period_s", "periods", "realisations", "seed", "fs_hz")


@dataclass(frozen=True)
class BlaDesign:
    """The multisine design of a record (its header line): ``band_hz`` (Hz), ``grid``,
    ``period_s`` (s), ``periods`` P and ``realisations`` M, ``seed``, ``fs_hz`` (Hz) and the
    input ``channel``."""

    band_hz: tuple[float, float]
    grid: str
    period_s: float
    periods: int
    realisations: int
    seed: int
    fs_hz: float
    channel: str = "u"


@dataclass(frozen=True)
class DetectionLines:
    """Unexcited lines of one ``kind`` ("even" or "odd") in the band: ``frequency_hz`` (n_d,),
    ``power`` (n_out, n_d) mean over realisations of |mean_p Y_mp|^2 and ``noise`` (n_out, n_d)
    the noise variance of that mean (output unit^2, DFT scale)."""

    kind: str
    frequency_hz: np.ndarray
    power: np.ndarray
    noise: np.ndarray


@dataclass(frozen=True)
class BlaResult:
    """BLA of one input to several outputs on the excited lines (module docstring).

    ``frequency_hz`` (n_f,); ``bla`` (n_out, n_f) complex, output unit per input unit;
    ``total_variance`` and ``noise_variance`` (n_out, n_f) of the BLA estimate; ``excited_power``
    (n_out, n_f) as ``DetectionLines.power`` on the excited lines; ``detection`` the detection
    lines per kind; ``design``; ``periods_used`` P'.
    """

    frequency_hz: np.ndarray
    bla: np.ndarray
    total_variance: np.ndarray
    noise_variance: np.ndarray
    excited_power: np.ndarray
    detection: tuple[DetectionLines, ...]
    design: BlaDesign
    periods_used: int

    @property
    def nonlinear_variance(self) -> np.ndarray:
        """Stochastic nonlinear distortion variance of the BLA, total minus noise, >= 0."""
        return np.maximum(self.total_variance - self.noise_variance, 0.0)

    @property
    def variance_dof(self) -> tuple[int, int]:
        """Degrees of freedom (numerator, denominator) of F for total / noise variance."""
        m, p = self.design.realisations, self.periods_used
        return 2 * (m - 1), 2 * m * (p - 1)


def _number(header: dict, key: str, where: str, integer: bool = False):
    value = header.get(key)
    ok = isinstance(value, int) if integer else isinstance(value, int | float)
    if isinstance(value, bool) or not ok or not np.isfinite(value):
        kind = "an integer" if integer else "a number"
        raise InputError(f"{where}: header design field {key!r} must be {kind}, got {value!r}")
    return value


def design_from_header(header: dict, where: str) -> BlaDesign:
    """The design of a record's header (``sysid.timeseries.read_design``), checked: M >= 2,
    P >= 3, a known grid, a band inside Nyquist; InputError naming the file and field."""
    missing = [k for k in DESIGN_KEYS if k not in header]
    if missing:
        raise InputError(f"{where}: header design lacks {', '.join(missing)}")
    fs = float(_number(header, "fs_hz", where))
    period_s = float(_number(header, "period_s", where))
    periods = _number(header, "periods", where, integer=True)
    realisations = _number(header, "realisations", where, integer=True)
    seed = _number(header, "seed", where, integer=True)
    band = header["band_hz"]
    if not (isinstance(band, list) and len(band) == 2
            and all(isinstance(b, int | float) and not isinstance(b, bool) for b in band)):
        raise InputError(f"{where}: header design field 'band_hz' must be two numbers (Hz)")
    if header["grid"] not in GRIDS:
        raise InputError(f"{where}: header design field 'grid' {header['grid']!r} is not one"
                         f" of {', '.join(GRIDS)}")
    if realisations < 2:
        raise InputError(f"{where}: header design has {realisations} realisation(s); the BLA"
                         " needs M >= 2")
    if periods < 3:
        raise InputError(f"{where}: header design has {periods} period(s) per realisation;"
                         " the BLA needs P >= 3 (a transient one and two for the noise)")
    if not (fs > 0 and period_s > 0 and 0 < band[0] < band[1] < fs / 2):
        raise InputError(f"{where}: header design band {band} Hz, period {period_s:g} s or fs"
                         f" {fs:g} Hz is not usable")
    return BlaDesign((float(band[0]), float(band[1])), header["grid"], period_s, periods,
                     realisations, seed, fs, str(header.get("channel", "u")))


def _spectra(x: np.ndarray, design: BlaDesign, n: int) -> np.ndarray:
    """DFTs (..., M, P', n // 2 + 1) of the steady periods of each realisation."""
    m, p = design.realisations, design.periods
    shaped = x.reshape(*x.shape[:-1], m, p, n)[..., 1:, :]
    return np.fft.rfft(shaped, axis=-1)


def best_linear_approximation(u, y, fs_hz: float, design: BlaDesign,
                              where: str = "record") -> BlaResult:
    """BLA with its total, noise and nonlinear variances (module docstring).

    Parameters
    ----------
    u : (n,) array
        Input, n = M P N samples (N = period_s fs_hz).
    y : (n,) or (n_out, n) array
        Outputs.
    fs_hz : float
        The record's sampling rate, Hz; must be the design's.
    design : BlaDesign
        From the record's header (``design_from_header``).
    where : str
        File name for error messages.
    """
    u = np.asarray(u, float)
    y = np.asarray(y, float)
    y = y[None, :] if y.ndim == 1 else y
    if y.shape[1] != u.size:
        raise InputError(f"{where}: input and outputs have different lengths")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise InputError(f"{where}: input or output contains NaN or infinity")
    if abs(fs_hz - design.fs_hz) > FS_TOLERANCE * design.fs_hz:
        raise InputError(f"{where}: header design fs_hz {design.fs_hz:g} Hz disagrees with the"
                         f" record's sampling rate {fs_hz:g} Hz")
    n = design.period_s * fs_hz
    if abs(n - round(n)) > 1e-6 * n or round(n) < 16:
        raise InputError(f"{where}: header design period_s {design.period_s:g} s is not a whole"
                         f" number (>= 16) of samples at {fs_hz:g} Hz")
    n = round(n)
    need = design.realisations * design.periods * n
    if u.size != need:
        raise InputError(f"{where}: {u.size} samples, but the header's design needs M x P x N ="
                         f" {design.realisations} x {design.periods} x {n} = {need}")
    lines = grid_lines(n, design.period_s, design.band_hz, design.grid)
    if lines.size == 0:
        raise InputError(f"{where}: header design band {design.band_hz[0]:g}-"
                         f"{design.band_hz[1]:g} Hz holds no line of the {design.grid} grid")
    um, ym = _spectra(u, design, n), _spectra(y, design, n)
    _check_input(um, lines, design, where)
    p = um.shape[-2]
    u_mean, y_mean = um.mean(axis=-2), ym.mean(axis=-2)
    ue, ye, yme = u_mean[:, lines], ym[..., lines], y_mean[..., lines]
    g_m = yme / ue
    residual = ye - g_m[..., None, :] * um[:, :, lines]
    s2_m = np.sum(np.abs(residual) ** 2, axis=-2) / (np.abs(ue) ** 2 * p * (p - 1))
    m = design.realisations
    bla = g_m.mean(axis=1)
    total = np.sum(np.abs(g_m - bla[:, None]) ** 2, axis=1) / (m * (m - 1))
    noise = s2_m.mean(axis=1) / m
    y_noise = np.sum(np.abs(ym - y_mean[..., None, :]) ** 2, axis=-2) / (p * (p - 1))
    y_power = np.abs(y_mean) ** 2
    detection = tuple(
        DetectionLines(kind, idx / design.period_s, y_power[..., idx].mean(axis=1),
                       y_noise[..., idx].mean(axis=1))
        for kind, idx in _detection_lines(n, lines, design))
    tiny = np.finfo(float).tiny
    return BlaResult(lines / design.period_s, bla, np.maximum(total, tiny),
                     np.maximum(noise, tiny), y_power[..., lines].mean(axis=1), detection,
                     design, p)


def _check_input(um: np.ndarray, lines: np.ndarray, design: BlaDesign, where: str) -> None:
    """InputError unless, in every realisation, the input's steady periods put at least
    ``MIN_INPUT_SHARE`` of their power (0 Hz left out) on the design's lines and change from
    period to period by at most ``MAX_INPUT_CHANGE`` of its power there."""
    tiny = np.finfo(float).tiny
    power = np.sum(np.abs(um[..., 1:]) ** 2, axis=1)
    share = power[:, lines - 1].sum(axis=1) / np.maximum(power.sum(axis=1), tiny)
    worst = int(np.argmin(share))
    if share[worst] < MIN_INPUT_SHARE:
        raise InputError(f"{where}: the input is not the header's multisine:"
                         f" realisation {worst + 1} has {100 * share[worst]:.0f} % of its power"
                         f" on the design's {lines.size} lines ({design.grid} grid,"
                         f" {design.band_hz[0]:g}-{design.band_hz[1]:g} Hz)")
    on_lines = um[..., lines]
    change = (np.sum(np.abs(on_lines - on_lines.mean(axis=1, keepdims=True)) ** 2, axis=(1, 2))
              / np.maximum(np.sum(np.abs(on_lines) ** 2, axis=(1, 2)), tiny))
    worst = int(np.argmax(change))
    if change[worst] > MAX_INPUT_CHANGE:
        raise InputError(f"{where}: the input is not periodic in realisation"
                         f" {worst + 1} ({100 * change[worst]:.0f} % of its power changes from"
                         f" period to period): the header's periods ({design.periods}) and"
                         f" realisations ({design.realisations}) disagree with the data")


def _detection_lines(n: int, lines: np.ndarray, design: BlaDesign):
    """(kind, line indices) of the unexcited lines in the band that the grid leaves free."""
    k = np.arange(n // 2 + 1)
    free = ((k / design.period_s >= design.band_hz[0]) & (k / design.period_s <= design.band_hz[1])
            & (k > 0) & (k < n / 2))
    free[lines] = False
    kinds = {"odd": ("even",), "odd-odd": ("even", "odd")}.get(design.grid, ())
    return [(kind, np.flatnonzero(free & (k % 2 == (kind == "odd")))) for kind in kinds]


def exceedance_test(ratio: np.ndarray, dfn: int, dfd: int, level: float = LEVEL) -> dict:
    """How many lines' variance ratio exceeds the ``level`` quantile of F(dfn, dfd).

    Returns ``lines``, ``exceeding``, ``fraction``, ``expected_fraction`` (1 - level), ``limit``
    (the most exceedances a linear system shows with probability 1 - ``FALSE_ALARM``: the
    binomial quantile) and ``detected`` (exceeding > limit).
    """
    ratio = np.asarray(ratio, float)
    threshold = float(stats.f.ppf(level, dfn, dfd))
    count = int(np.count_nonzero(ratio > threshold))
    limit = int(stats.binom.ppf(1 - FALSE_ALARM, ratio.size, 1 - level))
    return {"lines": int(ratio.size), "exceeding": count,
            "fraction": count / ratio.size if ratio.size else 0.0,
            "expected_fraction": round(1 - level, 12), "threshold": threshold, "limit": limit,
            "detected": count > limit, "dof": [int(dfn), int(dfd)]}


def _db(ratio) -> float | None:
    """10 log10 of a power ratio, None when it is 0 (no measurable level)."""
    ratio = float(ratio)
    return float(10 * np.log10(ratio)) if ratio > 0 else None


def distortion_summary(result: BlaResult, output: int,
                       band_hz: tuple[float, float] | None = None) -> dict:
    """The distortion level of one output over the band, for FRF.json and PATH.json.

    ``band_hz`` (Hz) restricts it to the lines of a part of the design's band (default the
    whole band). ``nonlinear_to_bla_db`` and ``noise_to_bla_db``: median and max over the
    excited lines of the std of the BLA from nonlinear distortion (from noise) over |BLA|, dB
    (None when the median is 0: the nonlinear variance is not above the noise on most lines);
    ``variance_test``: ``exceedance_test`` of total / noise variance; ``detection``: per kind
    of detection line its ``exceedance_test``, ``level_db`` (median of output power over its
    noise level, dB) and ``below_excited_db`` (median output power on the excited lines over
    that on the detection lines, dB).
    """
    band = result.design.band_hz if band_hz is None else (float(band_hz[0]), float(band_hz[1]))

    def inside(f):
        return (f >= band[0]) & (f <= band[1])

    keep = inside(result.frequency_hz)
    if not np.any(keep):
        raise InputError(f"band {band[0]:g}-{band[1]:g} Hz holds no excited line of the BLA")
    g2 = np.abs(result.bla[output, keep]) ** 2
    nl = result.nonlinear_variance[output, keep] / g2
    noise = result.noise_variance[output, keep] / g2
    ratio = result.total_variance[output, keep] / result.noise_variance[output, keep]
    summary = {
        "band_hz": list(band),
        "lines": int(np.count_nonzero(keep)),
        "nonlinear_to_bla_db": {"median": _db(np.median(nl)), "max": _db(np.max(nl))},
        "noise_to_bla_db": {"median": _db(np.median(noise)), "max": _db(np.max(noise))},
        "variance_test": exceedance_test(ratio, *result.variance_dof),
        "detection": {},
    }
    m, p = result.design.realisations, result.periods_used
    excited = np.median(result.excited_power[output, keep])
    for lines in result.detection:
        free = inside(lines.frequency_hz)
        if not np.any(free):
            continue
        power, level = lines.power[output, free], lines.noise[output, free]
        summary["detection"][lines.kind] = {
            **exceedance_test(power / level, 2 * m, 2 * m * (p - 1)),
            "level_db": _db(np.median(power / level)),
            "below_excited_db": _db(excited / np.median(power)),
        }
    summary["detected"] = bool(summary["variance_test"]["detected"]
                               or any(d["detected"] for d in summary["detection"].values()))
    return summary


def measured(result: BlaResult) -> MeasuredFrf:
    """The BLA as a ``sysid.frf.MeasuredFrf`` (estimator ``"bla"``, variance the total one),
    for the writers and plots of measured FRFs."""
    d = result.design
    settings = {"period_s": d.period_s, "periods": d.periods, "realisations": d.realisations,
                "periods_used": result.periods_used, "grid": d.grid, "seed": d.seed,
                "lines": int(result.frequency_hz.size)}
    return MeasuredFrf(result.frequency_hz, result.bla, result.total_variance, d.band_hz,
                       "design", "bla", settings)


def frf_json_fields(result: BlaResult, outputs: list[str]) -> dict:
    """FRF.json ``frf.<output>`` fields of the BLA (``bla_mag``, ``bla_phase_deg``,
    ``noise_std``, ``nonlinear_std``; output unit per input unit) and the ``bla`` block:
    the design, per output its ``distortion_summary`` and its detection lines (frequency, Hz;
    output power and its noise level, output unit^2 on the DFT scale)."""
    fields = {o: {"bla_mag": np.abs(result.bla[i]),
                  "bla_phase_deg": np.degrees(np.angle(result.bla[i])),
                  "noise_std": np.sqrt(result.noise_variance[i]),
                  "nonlinear_std": np.sqrt(result.nonlinear_variance[i])}
              for i, o in enumerate(outputs)}
    detection = {lines.kind: {"frequency_hz": lines.frequency_hz,
                              **{o: {"power": lines.power[i], "noise": lines.noise[i]}
                                 for i, o in enumerate(outputs)}}
                 for lines in result.detection}
    d = result.design
    block = {"design": {"band_hz": list(d.band_hz), "grid": d.grid, "period_s": d.period_s,
                        "periods": d.periods, "realisations": d.realisations, "seed": d.seed,
                        "fs_hz": d.fs_hz, "channel": d.channel},
             "periods_used": result.periods_used,
             "distortion": {o: distortion_summary(result, i) for i, o in enumerate(outputs)},
             "detection_lines": detection}
    return {"frf": fields, "bla": block}


def record_bla(path, u, y, fs_hz: float, options: dict | None = None) -> BlaResult | None:
    """The BLA of a recording whose CSV header holds a multisine design
    (``sysid.timeseries.read_design``), or None when it holds none.

    ``options`` maps option names (e.g. ``--band``) to the values a user gave; any that is
    not None is an InputError, the design giving band and period.
    """
    header = read_design(path)
    if header is None:
        return None
    for name, value in (options or {}).items():
        if value is not None:
            raise InputError(f"{name}: {path} holds its multisine design in the header line,"
                             " which gives band and period")
    return best_linear_approximation(u, y, fs_hz, design_from_header(header, str(path)),
                                     str(path))


def path_distortion(model: PathModel, result: BlaResult | None,
                    outputs: list[str]) -> PathModel:
    """``model`` with its ``nonlinear_distortion`` (``sysid.paths``) from the BLA ``result``
    of the record it was identified from (outputs in the order of ``outputs``); unchanged
    when ``result`` is None (the record holds no multisine design)."""
    if result is None:
        return model
    summaries = {o: distortion_summary(result, i) for i, o in enumerate(outputs)}
    record = {**summaries[model.output], "grid": result.design.grid,
              "realisations": result.design.realisations, "periods_used": result.periods_used}
    if len(outputs) > 1:
        record["by_output"] = summaries
    return replace(model, nonlinear_distortion=record)
