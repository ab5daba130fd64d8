"""The ``modal`` method of ``identify``: a PATH.json from a recording of a lightly damped path.

The FRFs of the input to every output are measured on the excited band (``sysid.frf``:
periodic averaging, or the local polynomial method for random excitation), the modes
identified with common poles (``sysid.modal_frf``: LSCF stabilisation, then the
maximum-likelihood fit to the FRFs weighted by their variances), and the result refined a
second way, by the time-domain output error from the same poles (``sysid.modal_oe``; a mode
it does not determine, residues or damping below 3 standard uncertainties, is dropped and the
rest refined again; of two modes whose half-power bands overlap one is dropped unless the
likelihood ratio shows the data need both). Both
models are validated on data they were not fitted to (``sysid.path_validation``): another
record when one is given, else the last 30 % of the steady periods (periodic excitation, at
least one) or of the samples (random excitation). The one that validates better (more outputs
passing the residual tests, then the higher mean held-out fit) is kept; PATH.json
``estimation.refinement`` names it (``frequency-ml`` or ``output-error``) and gives both
candidates' scores. The uncertainties are those of the kept refinement.

The order: the clusters the stabilisation diagram holds stable (``sysid.lscf``), less the
modes whose residues the data do not determine (``sysid.modal_frf``), at most ``--modes``.
When that model fails a residual test at some output, the next most stable cluster is added
and both refinements run again; the larger model is kept only if every damping in it is
determined (above ``modal_frf.SIGNIFICANCE`` standard uncertainties) and it validates better
(more outputs pass, or as many and a held-out fit higher by ``ORDER_GAIN_PERCENT`` points).
``estimation.refinement.order`` records this. FRF files (UFF 58) are identified directly,
without validation.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy import stats

from seatbase.errors import InputError
from seatbase.units import ratio_unit
from sysid import modal, modal_oe
from sysid.frf import MeasuredFrf, detect_period, measured_frf
from sysid.modal_frf import SIGNIFICANCE, ModalIdentification, ModalModel, identify_modes
from sysid.modal_oe import refine_output_error
from sysid.path_validation import periodic_validation, time_validation
from sysid.paths import PathModel
from sysid.timeseries import Recording

HOLDOUT_FRACTION = 0.3
ORDER_GAIN_PERCENT = 0.5


@dataclass(frozen=True)
class ModalFit:
    """The refined ``model`` kept, its standard uncertainties (``frequency_std_hz``,
    ``damping_std``, ``gain_std`` (n_out, n_modes)), the frequency-domain identification
    ``ident`` (diagram, choice), the ``refinement`` record for PATH.json and the validation
    ``checks`` of the model."""

    model: ModalModel
    frequency_std_hz: np.ndarray
    damping_std: np.ndarray
    gain_std: np.ndarray
    ident: ModalIdentification
    refinement: dict
    checks: list


def _taps(model: ModalModel, fs_hz: float, taps: int | None, limit: int) -> np.ndarray:
    n = taps or modal.taps_needed(model.frequency_hz, model.damping, 0.0, fs_hz)
    return model.taps(fs_hz, min(n, limit) if taps is None else n)


def _path_model(fit: ModalFit, frf: MeasuredFrf, fs_hz: float, input_channel, outputs, taps,
                units, checks, data_path, limit) -> PathModel:
    m, ident = fit.model, fit.ident
    fir_taps = _taps(m, fs_hz, taps, limit)
    gains = m.static_gains()
    modes = {
        "frequency_hz": m.frequency_hz.tolist(),
        "damping": m.damping.tolist(),
        "gain": gains[0].tolist(),
        "frequency_std_hz": fit.frequency_std_hz.tolist(),
        "damping_std": fit.damping_std.tolist(),
        "gain_std": fit.gain_std[0].tolist(),
        "gain_by_output": {o: gains[i].tolist() for i, o in enumerate(outputs)},
        "gain_std_by_output": {o: fit.gain_std[i].tolist() for i, o in enumerate(outputs)},
        "residue_re_by_output": {o: m.residues[i].real.tolist() for i, o in enumerate(outputs)},
        "residue_im_by_output": {o: m.residues[i].imag.tolist() for i, o in enumerate(outputs)},
        "residual_high_by_output": {o: float(m.high[i]) for i, o in enumerate(outputs)},
        "residual_low_by_output": {o: float(m.low[i]) for i, o in enumerate(outputs)},
        "stable_share": ident.choice.share.tolist(),
    }
    estimation = {"estimator": frf.estimator, "band_source": frf.band_source,
                  "lines": int(frf.frequency_hz.size), "cost_per_dof": ident.cost_per_dof,
                  "max_order": int(ident.diagram.orders[-1]), "modes_dropped": ident.dropped,
                  **({"refinement": fit.refinement} if fit.refinement else {}),
                  **{k: v for k, v in frf.settings.items() if k != "lines"}}
    held_out = checks[0].fit_percent if checks else float("nan")
    return PathModel(
        "modal", fs_hz, input_channel, outputs[0], fir_taps[0], modes, 0.0, held_out,
        method="modal", data_path=data_path, outputs=tuple(outputs), units=units,
        band_hz=frf.band_hz, estimation=estimation,
        validation=[c.summary() for c in checks],
        taps_by_output={o: fir_taps[i] for i, o in enumerate(outputs)} if len(outputs) > 1
        else {},
        model_form="pole-residue")


def _units(units_of: dict, input_channel: str, outputs) -> dict:
    return {"input": units_of.get(input_channel, ""),
            "outputs": {o: units_of.get(o, "") for o in outputs},
            "gain": ratio_unit(units_of.get(outputs[0], ""), units_of.get(input_channel, ""))}


def identify_modal_path(recording: Recording, input_channel: str, outputs: list[str],
                        taps: int | None = None, modes: int | None = None, *,
                        band_hz=None, period_s=None, segment_s=None,
                        validation: Recording | None = None) -> PathModel:
    """Common-pole modal path from ``input_channel`` to ``outputs`` (module docstring).

    Arguments as ``sysid.identify.identify_path``; ``validation`` is another recording with
    the same channels and rate.
    """
    other = validation
    where = recording.path or "recording"
    u = recording.channel(input_channel)
    y = np.array([recording.channel(o) for o in outputs])
    fs = recording.fs_hz
    random = other is None and period_s is None and detect_period(u) is None
    if random:  # the band comes from the estimation part: one FRF estimate, not two
        used = round((1 - HOLDOUT_FRACTION) * u.size)
        full = measured_frf(u[:used], y[:, :used], fs, band_hz, None, segment_s, where)
    else:
        full = measured_frf(u, y, fs, band_hz, period_s, segment_s, where)
    periodic = full.estimator == "periodic"
    if random:
        estimate = full
    elif other is not None:
        if abs(other.fs_hz - fs) > 1e-9 * fs:
            raise InputError(f"{other.path}: sampled at {other.fs_hz:g} Hz, the identification"
                             f" record {where} at {fs:g} Hz")
        estimate, used = full, u.size
    elif periodic:
        steady = len(full.settings["periods_used"])
        held = max(1, round(HOLDOUT_FRACTION * steady))
        if steady - held < 2:
            raise InputError(f"{where}: {steady} steady periods are too few to hold some out"
                             " (give --validation-data, or record more periods)")
        estimate = measured_frf(u, y, fs, full.band_hz, full.settings["period_s"], None, where,
                                periods=slice(0, steady - held))
        used = (full.settings.get("leading_samples_dropped", 0)
                + full.settings["periods_used"][steady - held] * full.settings["period_samples"])
    else:  # a Welch segment asked for, or too few periods to average
        used = round((1 - HOLDOUT_FRACTION) * u.size)
        estimate = measured_frf(u[:used], y[:, :used], fs, full.band_hz, None, segment_s,
                                where)
    estimate = MeasuredFrf(estimate.frequency_hz, estimate.h, estimate.variance,
                           estimate.band_hz, full.band_source, estimate.estimator,
                           estimate.settings)
    data = (u, y, fs, used, full, outputs, other, input_channel)
    best = _refinements(estimate, modes, 0, data)
    order = {"modes": best.model.frequency_hz.size, "more_tried": False, "more_kept": False}
    n_passed = _score(best.checks)[0]
    if n_passed < len(outputs) and (modes is None or best.model.frequency_hz.size < modes):
        # validation finds something unexplained: try the next cluster of the diagram too
        more = _refinements(estimate, modes, 1, data)
        order["more_tried"] = True
        gain = np.subtract(_score(more.checks), _score(best.checks))
        determined = np.all(more.damping_std * SIGNIFICANCE < more.model.damping)
        if more.model.frequency_hz.size > best.model.frequency_hz.size and determined and (
                gain[0] > 0 or (gain[0] == 0 and gain[1] > ORDER_GAIN_PERCENT)):
            best = more
            order.update(modes=more.model.frequency_hz.size, more_kept=True)
    units = _units(recording.units, input_channel, outputs)
    return _path_model(replace(best, refinement={**best.refinement, "order": order}),
                       estimate, fs, input_channel, outputs, taps, units, best.checks,
                       recording.path, modal.MAX_TAPS)


def _refinements(estimate: MeasuredFrf, modes, extra: int, data) -> ModalFit:
    """Both refinements from the poles of the diagram (``extra`` more clusters than it
    chooses), validated; the better one with its checks."""
    u, y, fs, used, full, outputs, other, input_channel = data
    ident = identify_modes(estimate, modes, extra=extra)
    oe = refine_output_error(u[:used], y[:, :used], fs, ident.model.frequency_hz,
                             ident.model.damping, estimate.band_hz)
    while oe.frequency_hz.size > 1:  # drop the modes the output error does not determine
        weak = (np.all(oe.significance < SIGNIFICANCE, axis=0)
                | (oe.damping_std * SIGNIFICANCE > oe.damping))
        if not weak.any():
            break
        keep = np.ones(weak.size, bool)
        keep[np.argmin(np.where(weak, oe.significance.max(axis=0), np.inf))] = False
        oe = refine_output_error(u[:used], y[:, :used], fs, oe.frequency_hz[keep],
                                 oe.damping[keep], estimate.band_hz)
    oe = _merge_overlapping(oe, u[:used], y[:, :used], fs, estimate.band_hz)
    candidates = {
        "frequency-ml": (ident.model, ident.frequency_std_hz, ident.damping_std,
                         ident.gain_std),
        "output-error": (ModalModel(oe.frequency_hz, oe.damping, oe.residues, oe.high,
                                    np.zeros(len(outputs))),
                         oe.frequency_std_hz, oe.damping_std, oe.gain_std),
    }
    checks = {name: _validate(c[0], full, u, y, fs, outputs, other, input_channel, used)
              for name, c in candidates.items()}
    chosen = max(checks, key=lambda name: _score(checks[name]))
    model, f_std, z_std, g_std = candidates[chosen]
    order = np.argsort(model.frequency_hz)
    model = ModalModel(model.frequency_hz[order], model.damping[order],
                       model.residues[:, order], model.high, model.low)
    refinement = {"chosen": chosen,
                  "candidates": {name: {"mean_fit_percent": _score(c)[1],
                                        "outputs_passed": _score(c)[0],
                                        "frequency_hz": candidates[name][0].frequency_hz.tolist(),
                                        "damping": candidates[name][0].damping.tolist()}
                                 for name, c in checks.items()},
                  "output_error_cost_per_dof": oe.cost_per_dof,
                  "output_error_iterations": oe.iterations}
    return ModalFit(model, f_std[order], z_std[order], g_std[:, order], ident, refinement,
                    checks[chosen])


def _merge_overlapping(oe, u, y, fs, band_hz):
    """Drop one of two modes whose half-power bands overlap (one resonance split in two)
    unless the likelihood ratio (``modal_oe.likelihood_ratio``) says the data need both,
    at the 0.1 % level of chi^2 with the 2 + 4 n_out added parameters."""
    limit = stats.chi2.ppf(0.999, 2 + 4 * y.shape[0])
    while oe.frequency_hz.size > 1:
        f, z = oe.frequency_hz, oe.damping
        order = np.argsort(f)
        gaps = np.diff(f[order])
        width = z[order][:-1] * f[order][:-1] + z[order][1:] * f[order][1:]
        close = np.flatnonzero(gaps < width)
        if close.size == 0:
            return oe
        pair = order[[close[0], close[0] + 1]]
        weaker = pair[np.argmin(oe.significance.max(axis=0)[pair])]
        keep = np.arange(f.size) != weaker
        smaller = refine_output_error(u, y, fs, f[keep], z[keep], band_hz)
        if modal_oe.likelihood_ratio(smaller, oe, u.size) > limit:
            return oe
        oe = smaller
    return oe


def _score(checks) -> tuple[int, float]:
    """(outputs whose residual tests passed, mean held-out fit %): larger is better."""
    return (sum(c.passed for c in checks), float(np.mean([c.fit_percent for c in checks])))


def _validate(model: ModalModel, full: MeasuredFrf, u, y, fs, outputs, other, input_channel,
              used):
    """Validation checks of ``model`` on the held-out data (module docstring)."""
    periodic = full.estimator == "periodic"
    response = model.frequency_response

    def simulate(x):
        return modal_oe.simulate(x, fs, model.frequency_hz, model.damping, model.residues,
                                 model.high)

    if other is not None:
        uv = other.channel(input_channel)
        yv = np.array([other.channel(o) for o in outputs])
        period = full.settings.get("period_samples") if periodic else None
        if period and uv.size % period == 0 and uv.size // period >= 2:
            return periodic_validation(outputs, uv[period:], yv[:, period:], fs, period,
                                       response, full.band_hz)
        return time_validation(outputs, uv, yv, fs, simulate, full.band_hz,
                               round((1 - HOLDOUT_FRACTION) * uv.size))
    if periodic:
        return periodic_validation(outputs, u[used:], y[:, used:], fs,
                                   full.settings["period_samples"], response, full.band_hz)
    return time_validation(outputs, u, y, fs, simulate, full.band_hz, used)


def identify_frf_path(frf_file, modes: int | None = None, band_hz=None, fs_hz: float = 0.0,
                      taps: int | None = None) -> PathModel:
    """Modal path from FRFs read from a file (``sysid.lab_files.FrfFile``), not validated.

    Without noise variances every value gets the same weight (unweighted LSCF and
    refinement); the uncertainties are then scaled by the fit's residual. ``fs_hz`` (Hz) is the
    rate for the FIR taps, default 2.5 times the highest frequency of the file.
    """
    f = frf_file.frequency_hz
    keep = f > 0
    if band_hz is not None:
        from sysid.frf import check_band

        band = check_band(band_hz, 2 * f.max() + 1e-9, frf_file.path)
        keep &= (f >= band[0]) & (f <= band[1])
    else:
        band = (float(f[keep].min()), float(f[keep].max()))
    if np.count_nonzero(keep) < 8:
        raise InputError(f"{frf_file.path}: fewer than 8 FRF lines in the band")
    h = frf_file.h[:, keep]
    std = np.repeat(np.sqrt(np.mean(np.abs(h) ** 2, axis=1, keepdims=True)), h.shape[1], axis=1)
    frf = MeasuredFrf(f[keep], h, std**2, band, "given" if band_hz else "file", "file",
                      {"file": frf_file.path})
    ident = identify_modes(frf, modes)
    fit = ModalFit(ident.model, ident.frequency_std_hz, ident.damping_std, ident.gain_std,
                   ident, {}, [])
    fs = fs_hz or float(f"{2.5 * f.max():.9g}")
    outputs = list(frf_file.outputs)
    units = {"input": "", "outputs": frf_file.units, "gain": frf_file.units[outputs[0]]}
    return _path_model(fit, frf, fs, frf_file.input or "input", outputs, taps, units, [],
                       frf_file.path, modal.MAX_TAPS)
