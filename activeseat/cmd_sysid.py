"""Sub-commands of the system-identification area: excite, spectra, identify, reproduce."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from seatbase.errors import InputError
from seatbase.files import atomic_write_bytes, atomic_write_json, sha256_of_file


def _floats(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError(f"{text!r} is not a comma-separated list of numbers") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise InputError(f"{text!r} must hold finite numbers")
    return values


def _band(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    values = _floats(text)
    if len(values) != 2:
        raise InputError(f"--band {text!r}: give two frequencies F1,F2 in Hz")
    return values[0], values[1]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add this module's sub-commands to the ``activeseat`` parser."""
    ex = subparsers.add_parser("excite", help="excitation signals: Table 4.2 (A, B, C), white"
                               " noise, random-phase multisine")
    ex.add_argument("--type", "--kind", dest="type", required=True,
                    choices=["A", "B", "C", "white", "multisine"],
                    help="signal: A stepped sine, B stepped amplitude, C band-limited random"
                         " displacement, white noise, multisine (required)")
    ex.add_argument("--amplitude-mm", type=float, default=None,
                    help="A: displacement amplitude, mm; C: peak displacement, mm (no default)")
    ex.add_argument("--amplitudes-mm", default=None,
                    help="B: comma-separated displacement amplitudes, mm (no default)")
    ex.add_argument("--frequencies-hz", default=None,
                    help="A: comma-separated frequencies, Hz (default the thesis list);"
                         " B: one frequency, Hz")
    ex.add_argument("--band-hz", default="0.5,20",
                    help="C: band edges F1,F2 in Hz (default 0.5,20)")
    ex.add_argument("--band", default=None,
                    help="multisine: excited band F1,F2 in Hz (required for multisine)")
    ex.add_argument("--period-s", type=float, default=None,
                    help="multisine: period, s, a whole number of samples (required for"
                         " multisine); line spacing 1/period")
    ex.add_argument("--periods", type=int, default=8,
                    help="multisine: number of periods, the first a transient (default 8)")
    ex.add_argument("--grid", choices=["full", "odd", "odd-odd"], default=None,
                    help="multisine: excite every line in the band, the odd ones, or every"
                         " second odd one (default full; odd-odd with --realisations)")
    ex.add_argument("--realisations", type=int, default=None,
                    help="multisine: M >= 2 random-phase realisations one after another, each"
                         " --periods long (>= 3), the design in the CSV's header line for the"
                         " best linear approximation of spectra (default: one, no design)")
    ex.add_argument("--duration-s", type=float, default=None,
                    help="s: per step (A, B; default 40) or total (C 120, white 60)")
    ex.add_argument("--rms", type=float, default=1.0,
                    help="white, multisine: r.m.s. of the signal, in --unit (default 1)")
    ex.add_argument("--channel", default="u",
                    help="white, multisine: name of the channel written (default u)")
    ex.add_argument("--unit", default="1",
                    help="white, multisine: unit of the channel, e.g. N or V (default 1)")
    ex.add_argument("--fs-hz", type=float, default=1000.0,
                    help="sampling rate, Hz (default 1000)")
    ex.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    ex.add_argument("--max-stroke-mm", type=float, default=10.0,
                    help="A, B, C: refuse displacements above this, mm (default 10)")
    ex.add_argument("--max-accel-g", type=float, default=10.0,
                    help="A, B, C: refuse peak accelerations above this, g (default 10)")
    ex.add_argument("--out", required=True, help="recording CSV to write (required)")
    ex.set_defaults(handler=_excite)

    sp = subparsers.add_parser("spectra", help="FRF with its uncertainty on the excited band;"
                               " PSD, H1, H2, coherence for random excitation")
    sp.add_argument("--data", required=True,
                    help="recording: .csv, .mat, .tdms, .uff/.unv (required)")
    sp.add_argument("--input", required=True, help="input channel name (required)")
    sp.add_argument("--output", required=True,
                    help="output channel name, or several comma-separated (required)")
    sp.add_argument("--band", default=None,
                    help="band F1,F2 in Hz (default: the excited band, found from the input)")
    sp.add_argument("--period-s", type=float, default=None,
                    help="excitation period, s (default: detected; periodic averaging when"
                         " the input is periodic)")
    sp.add_argument("--segment-s", type=float, default=None,
                    help="random excitation: a Welch H1 with this segment, s (default: the"
                         " local polynomial method, no segment)")
    sp.add_argument("--out", required=True, help="FRF.json to write (required)")
    sp.add_argument("--uff", default=None,
                    help="also write the band's FRFs as UFF 58 (.uff) for modal software"
                         " (default none)")
    sp.add_argument("--plot", default=None,
                    help="PNG of the FRFs with +-2 std, band shaded (default none)")
    sp.set_defaults(handler=_spectra)

    idn = subparsers.add_parser("identify", help="identify a path (FIR, modal, LMS, FBLMS)")
    idn.add_argument("--data", required=True,
                     help="recording (.csv, .mat, .tdms, .uff/.unv) or a UFF 58 file of FRFs"
                          " (modal); with several inputs (MIMO) also several comma-separated"
                          " recordings, e.g. one per driven actuator (required)")
    idn.add_argument("--input", default=None, action="append",
                     help="input channel name (required unless --data holds FRFs); several"
                          " (repeated or comma-separated) identify a MIMO FIR (--method fir)"
                          " from uncorrelated inputs, written as a MIMO PATH.json of taps"
                          " (n_out, n_in, taps), see sysid.mimo")
    idn.add_argument("--output", default=None,
                     help="output channel, or several comma-separated for modal (common"
                          " poles) (required unless --data holds FRFs: default all of them)")
    idn.add_argument("--method", required=True,
                     choices=["fir", "fir-regularized", "modal", "modal-oe", "lms", "fblms"],
                     help="fir, fir-regularized (TC kernel), modal (zeta 0.005-0.4: LSCF, ML"
                          " on the FRF and time-domain output error, the better validated"
                          " kept), modal-oe (ZOH/delay modes, time-domain output error), lms,"
                          " fblms (required)")
    idn.add_argument("--taps", type=int, default=None,
                     help="FIR length, samples (default 256; modal: from the fitted decay, at"
                          " most 4096)")
    idn.add_argument("--modes", type=int, default=None,
                     help="modal: most modes to keep (the stabilisation diagram chooses);"
                          " modal-oe: number of modes (default 2)")
    idn.add_argument("--band", default=None,
                     help="modal, modal-oe: band F1,F2 in Hz (default: modal the excited"
                          " band; modal-oe 0.2 Hz to 0.4 fs)")
    idn.add_argument("--period-s", type=float, default=None,
                     help="modal: excitation period, s (default detected)")
    idn.add_argument("--segment-s", type=float, default=None,
                     help="modal with random excitation: a Welch H1 with this segment, s"
                          " (default: the local polynomial method, no segment)")
    idn.add_argument("--validation-data", default=None,
                     help="modal: another recording for the held-out validation (default:"
                          " the last 30 %% of the periods or samples)")
    idn.add_argument("--step", type=float, default=None,
                     help="lms: normalised step mu_bar (default 0.05); fblms: mu0 (default"
                          " 0.1); dimensionless")
    idn.add_argument("--out", required=True, help="PATH.json to write (required)")
    idn.add_argument("--plot", default=None,
                     help="PNG: modal: measured vs model FRF, band shaded; else Bode plot of"
                          " the taps (default none)")
    idn.add_argument("--diagram", default=None,
                     help="modal: PNG of the stabilisation diagram (default none)")
    idn.set_defaults(handler=_identify)

    rep = subparsers.add_parser("reproduce", help="reproduce a result of the thesis")
    rep.add_argument("what", choices=["online-identification"],
                     help="which result: online-identification (section 7.6)")
    rep.add_argument("--json", action="store_true",
                     help="print the records as JSON (default: a table)")
    rep.add_argument("--plot", default=None,
                     help="PNG: Bode plots like Figures 7.9 and 7.11 (default none)")
    rep.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    rep.set_defaults(handler=_reproduce)


def _check_out(path: str, suffix: str, setting: str = "--out") -> None:
    if not path.lower().endswith(suffix):
        raise InputError(f"{setting} {path}: expected a {suffix} file")


def _excite(args: argparse.Namespace) -> int:
    from sysid import excitation as ex
    from sysid.timeseries import write_recording

    _check_out(args.out, ".csv")
    limits = {"max_stroke_mm": args.max_stroke_mm, "max_accel_g": args.max_accel_g}
    common = {"fs_hz": args.fs_hz}
    if args.type == "multisine":
        from seatbase.units import canonical_unit
        from sysid.multisine import multisine, multisine_realisations

        if args.band is None or args.period_s is None:
            raise InputError("--type multisine needs --band F1,F2 and --period-s")
        kw = {"rms": args.rms, "seed": args.seed, "channel": args.channel,
              "unit": canonical_unit(args.unit, "--unit")}
        sig = (multisine(_band(args.band), args.period_s, args.periods, args.fs_hz,
                         grid=args.grid or "full", **kw) if args.realisations is None else
               multisine_realisations(_band(args.band), args.period_s, args.periods,
                                      args.realisations, args.fs_hz, grid=args.grid or "odd-odd",
                                      **kw))
        st = sig.settings
        write_recording(args.out, sig.fs_hz, sig.channels, sig.units, digits=12,
                        design=st if args.realisations else None)
        print(f"excitation multisine: {st.get('realisations', 1)} realisation(s) x"
              f" {st['periods']} periods of {st['period_s']:g} s, {st['lines']} lines in"
              f" {st['band_hz'][0]:g}-{st['band_hz'][1]:g} Hz ({st['grid']} grid), crest factor"
              f" {np.max(st['crest_factor']):.2f} -> {args.out}")
        return 0
    if args.realisations is not None:
        raise InputError("--realisations: only for --kind multisine")
    if args.type in ("A", "C") and args.amplitude_mm is None:
        raise InputError(f"--type {args.type} needs --amplitude-mm")
    if args.type == "A":
        freqs = None if args.frequencies_hz is None else _floats(args.frequencies_hz)
        sig = ex.excitation_a(args.amplitude_mm, freqs, args.duration_s or 40.0, **common, **limits)
    elif args.type == "B":
        if args.amplitudes_mm is None or args.frequencies_hz is None:
            raise InputError("--type B needs --frequencies-hz (one value) and --amplitudes-mm")
        freqs = _floats(args.frequencies_hz)
        if len(freqs) != 1:
            raise InputError("--type B takes exactly one value in --frequencies-hz")
        sig = ex.excitation_b(freqs[0], _floats(args.amplitudes_mm), args.duration_s or 40.0,
                              **common, **limits)
    elif args.type == "C":
        band = _floats(args.band_hz)
        if len(band) != 2:
            raise InputError("--band-hz takes two values: low,high")
        sig = ex.excitation_c(args.amplitude_mm, band[0], band[1], args.duration_s or 120.0,
                              seed=args.seed, **common, **limits)
    else:
        sig = ex.white_noise(args.rms, args.duration_s or 60.0, seed=args.seed, **common)
    write_recording(args.out, sig.fs_hz, sig.channels, sig.units)
    peak = "n/a" if math.isnan(sig.peak_acceleration_g) else f"{sig.peak_acceleration_g:.3f} g"
    n = next(iter(sig.channels.values())).size
    print(f"excitation {sig.kind}: {n} samples at {sig.fs_hz:g} Hz, peak acceleration {peak}"
          f" -> {args.out}")
    return 0


def _outputs(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise InputError("--output: no channel named")
    return names


def _spectra(args: argparse.Namespace) -> int:
    from seatbase.units import ratio_unit
    from sysid import bla as bla_module
    from sysid.bla_plots import bla_plot_png
    from sysid.frf import measured_frf
    from sysid.lab_files import read_measurement, write_frf_uff58
    from sysid.path_validation import frf_plot_png
    from sysid.spectra import amplitude_dependence, frf_estimates, stepped_sine_transmissibility

    _check_out(args.out, ".json")
    if args.plot:
        _check_out(args.plot, ".png", "--plot")
    if args.uff:
        _check_out(args.uff, ".uff", "--uff")
    outputs = _outputs(args.output)
    rec = read_measurement(args.data)
    x = rec.channel(args.input)
    ys = np.array([rec.channel(o) for o in outputs])
    bla = bla_module.record_bla(args.data, x, ys, rec.fs_hz, {
        f"--{k.replace('_', '-')}": getattr(args, k) for k in ("band", "period_s", "segment_s")})
    frf = (measured_frf(x, ys, rec.fs_hz, _band(args.band), args.period_s, args.segment_s,
                        str(args.data)) if bla is None else bla_module.measured(bla))
    units = {o: ratio_unit(rec.units.get(o, ""), rec.units.get(args.input, "")) for o in outputs}
    payload = {
        "data": {"path": str(args.data), "sha256": sha256_of_file(args.data)},
        "input": args.input,
        "output": outputs[0],
        "outputs": outputs,
        "estimator": frf.estimator,
        "band_hz": list(frf.band_hz),
        "band_source": frf.band_source,
        "frf": {"frequency_hz": frf.frequency_hz, "units": units,
                **{o: {"mag": np.abs(frf.h[i]), "phase_deg": np.degrees(np.angle(frf.h[i])),
                       "std": frf.std[i]} for i, o in enumerate(outputs)}},
        "settings": frf.settings,
    }
    if bla is not None:
        fields = bla_module.frf_json_fields(bla, outputs)
        for o in outputs:
            payload["frf"][o].update(fields["frf"][o])
        payload["bla"] = fields["bla"]
    if frf.estimator == "welch":
        est = frf_estimates(x, ys[0], rec.fs_hz, args.segment_s)
        payload.update({
            "settings": est.settings,
            "frequency_hz": est.frequency_hz,
            "h1_mag": np.abs(est.h1),
            "h1_phase_deg": np.degrees(np.angle(est.h1)),
            "h2_mag": np.abs(est.h2),
            "h2_phase_deg": np.degrees(np.angle(est.h2)),
            "coherence": est.coherence,
            "psd_input": est.psd_input,
            "psd_output": est.psd_output,
        })
    if "frequency_hz" in rec.channels:
        amp = rec.channels.get("amplitude_mm")
        st = stepped_sine_transmissibility(x, ys[0], rec.fs_hz, rec.channels["frequency_hz"],
                                           amp)
        payload["stepped_sine"] = {
            "frequency_hz": st.frequency_hz, "amplitude_mm": st.amplitude_mm,
            "magnitude": st.magnitude, "phase_deg": st.phase_deg,
        }
        if amp is not None and np.unique(amp).size > 1:
            payload["amplitude_dependence"] = amplitude_dependence(st)
    title = f"{args.input} -> {', '.join(outputs)} ({frf.estimator})"
    png = None
    if args.plot:
        png = (frf_plot_png(frf.frequency_hz, frf.h, frf.std, None, outputs, frf.band_hz, title)
               if bla is None else bla_plot_png(bla, outputs, title))
    atomic_write_json(args.out, payload)
    if args.uff:
        write_frf_uff58(args.uff, frf.frequency_hz, frf.h, args.input, outputs, units)
    if png is not None:
        atomic_write_bytes(args.plot, png)
    if bla is not None:
        how = (f"BLA of {bla.design.realisations} x {bla.periods_used} periods; nonlinear"
               f" distortion detected: {payload['bla']['distortion'][outputs[0]]['detected']}")
    elif frf.estimator == "periodic":
        how = (f"{len(frf.settings['periods_used'])} periods of {frf.settings['period_s']:g} s"
               f" averaged, {frf.settings['transient_periods']} transient dropped")
    else:
        how = f"Welch, {frf.settings['averages']} averages"
    print(f"spectra {args.input} -> {', '.join(outputs)}: band {frf.band_hz[0]:.4g}-"
          f"{frf.band_hz[1]:.4g} Hz ({frf.band_source}), {frf.frequency_hz.size} lines, {how}"
          f" -> {args.out}")
    return 0


def _identify(args: argparse.Namespace) -> int:
    from sysid.bla import path_distortion, record_bla
    from sysid.identify import identify_path
    from sysid.lab_files import is_frf_file, read_frf_uff58, read_measurement
    from sysid.path_plots import path_bode_png
    from sysid.paths import save_path

    _check_out(args.out, ".json")
    inputs = [c.strip() for item in (args.input or []) for c in item.split(",") if c.strip()]
    if len(inputs) > 1 or (args.input and "," in args.data):
        return _identify_mimo(args, inputs)
    args.input = inputs[0] if inputs else None
    for option in ("plot", "diagram"):
        if getattr(args, option):
            _check_out(getattr(args, option), ".png", f"--{option}")
    if args.diagram and args.method != "modal":
        raise InputError("--diagram needs --method modal")
    if args.validation_data and args.method != "modal":
        raise InputError("--validation-data needs --method modal")
    band = _band(args.band)
    if is_frf_file(args.data):
        if args.diagram:
            raise InputError(f"{args.data}: --diagram needs a recording, not FRFs")
        if args.method != "modal":
            raise InputError(f"{args.data}: holds FRFs; only --method modal identifies them")
        from sysid.modal_path import identify_frf_path

        frf_file = read_frf_uff58(args.data, _outputs(args.output) if args.output else None)
        model = identify_frf_path(frf_file, args.modes, band, taps=args.taps)
    else:
        if args.input is None or args.output is None:
            raise InputError("--input and --output are required for a recording")
        outputs = _outputs(args.output)
        rec = read_measurement(args.data, [args.input, *outputs])
        other = (read_measurement(args.validation_data, [args.input, *outputs])
                 if args.validation_data else None)
        bla = record_bla(args.data, rec.channel(args.input),
                         np.array([rec.channel(o) for o in outputs]), rec.fs_hz)
        model = identify_path(rec, args.input, outputs, args.method, args.taps, args.modes,
                              args.step, band_hz=band, period_s=args.period_s,
                              segment_s=args.segment_s, validation=other)
        model = path_distortion(model, bla, outputs)
    pngs = {}
    if args.plot:
        pngs[args.plot] = (_modal_plot(model, args) if model.model_form == "pole-residue"
                           else path_bode_png(model))
    if args.diagram:
        pngs[args.diagram] = _diagram(model, args)
    save_path(args.out, model, data_path=args.data)
    for name, png in pngs.items():
        atomic_write_bytes(name, png)
    w, fit, modes = model.taps, model.fit_percent, model.modes
    extra = ""
    if modes:
        stds = modes.get("frequency_std_hz") or [math.nan] * len(modes["frequency_hz"])
        extra = " modes " + ", ".join(
            f"{f:.4f}+-{s:.1g} Hz/{z:.4f}" for f, s, z in zip(modes["frequency_hz"], stds,
                                                              modes["damping"], strict=True))
    if model.band_hz:
        extra += (f"; band {model.band_hz[0]:.4g}-{model.band_hz[1]:.4g} Hz"
                  f" ({model.estimation.get('band_source', '')},"
                  f" {model.estimation.get('estimator', '')} FRF)")
    failed = [v for v in model.validation if not v["passed"]]
    for v in failed:
        reasons = [f"{name} {v[key]['statistic']:.1f} > {v[key]['limit_99']:.1f} (99 %)"
                   for key, name in (("whiteness", "residual whiteness"),
                                     ("input_residual", "input-residual correlation"))
                   if not v[key]["passed"]]
        print(f"validation FAILED for {v['output']}: {'; '.join(reasons)}")
    verdict = "not validated"
    if model.validation:
        verdict = "validation failed" if failed else "validation passed"
    fits = ", ".join(f"{v['output']} {v['fit_percent']:.1f} %" for v in model.validation)
    print(f"identify {args.method}: {w.size} taps, held-out fit {fits or f'{fit:.1f} %'}{extra};"
          f" {verdict} -> {args.out}")
    return 0


def _identify_mimo(args: argparse.Namespace, inputs: list[str]) -> int:
    from sysid.lab_files import read_measurement
    from sysid.mimo import identify_mimo_path, save_mimo_path

    if args.method != "fir":
        raise InputError(f"--method {args.method}: several inputs (MIMO) need --method fir")
    for option in ("plot", "diagram", "validation_data", "modes", "step", "band", "period_s",
                   "segment_s"):
        if getattr(args, option) is not None:
            raise InputError(f"--{option.replace('_', '-')}: not used by the MIMO FIR")
    if args.output is None:
        raise InputError("--output is required for a recording")
    outputs = _outputs(args.output)
    files = [f.strip() for f in args.data.split(",") if f.strip()]
    model = identify_mimo_path([read_measurement(f) for f in files], inputs, outputs,
                               args.taps or 256)
    save_mimo_path(args.out, model)
    fits = ", ".join(f"{o} {f:.1f} %" for o, f in zip(outputs, model.fit_percent, strict=True))
    print(f"identify mimo-fir: {len(outputs)} x {len(inputs)} paths of {model.taps.shape[2]}"
          f" taps from {len(files)} recording(s), condition {model.condition_number:.3g},"
          f" held-out fit {fits} -> {args.out}")
    return 0


def _modal_plot(model, args) -> bytes:
    from sysid.frf import measured_frf
    from sysid.lab_files import is_frf_file, read_frf_uff58, read_measurement
    from sysid.modal_frf import ModalModel
    from sysid.path_validation import frf_plot_png

    outputs = list(model.outputs)
    if is_frf_file(args.data):
        data = read_frf_uff58(args.data, outputs)
        keep = (data.frequency_hz >= model.band_hz[0]) & (data.frequency_hz <= model.band_hz[1])
        f, h = data.frequency_hz[keep], data.h[:, keep]
        std = np.zeros_like(h.real)
    else:
        rec = read_measurement(args.data, [model.input, *outputs])
        frf = measured_frf(rec.channel(model.input), np.array([rec.channel(o) for o in outputs]),
                           rec.fs_hz, model.band_hz, args.period_s, args.segment_s,
                           str(args.data))
        f, h, std = frf.frequency_hz, frf.h, frf.std
    m = model.modes
    fitted = ModalModel(np.asarray(m["frequency_hz"]), np.asarray(m["damping"]),
                        np.array([np.asarray(m["residue_re_by_output"][o])
                                  + 1j * np.asarray(m["residue_im_by_output"][o])
                                  for o in outputs]),
                        np.array([m["residual_high_by_output"][o] for o in outputs]),
                        np.array([m["residual_low_by_output"][o] for o in outputs]))
    return frf_plot_png(f, h, std, fitted.frequency_response(f), outputs, model.band_hz,
                        f"{model.input} -> {', '.join(outputs)}: {len(m['frequency_hz'])}"
                        " modes, common poles")


def _diagram(model, args) -> bytes:
    from sysid.frf import measured_frf
    from sysid.lab_files import read_measurement
    from sysid.lscf import choose_poles, diagram_png, lscf_diagram

    outputs = list(model.outputs)
    rec = read_measurement(args.data, [model.input, *outputs])
    frf = measured_frf(rec.channel(model.input), np.array([rec.channel(o) for o in outputs]),
                       rec.fs_hz, model.band_hz, args.period_s, args.segment_s, str(args.data))
    diagram = lscf_diagram(frf.frequency_hz, frf.h, frf.std, frf.band_hz,
                           int(model.estimation["max_order"]))
    return diagram_png(diagram, choose_poles(diagram, args.modes), frf.frequency_hz, frf.h)


def _reproduce(args: argparse.Namespace) -> int:
    from sysid.reproduce import online_identification, online_identification_plot

    if args.plot:
        _check_out(args.plot, ".png", "--plot")
    result = online_identification(seed=args.seed)
    if args.plot:
        atomic_write_bytes(args.plot, online_identification_plot(result))
    if args.json:
        print(json.dumps(result.records, indent=2))
    else:
        print(result.table)
    return 0


__all__ = ["Path", "register"]
