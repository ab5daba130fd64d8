"""Sub-commands of the system-identification area: excite, spectra, identify, reproduce."""

from __future__ import annotations

import argparse
import io
import json
import math
from pathlib import Path

import numpy as np

from fitting.errors import InputError
from fitting.files import atomic_write_bytes, atomic_write_json, sha256_of_file


def _floats(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError(f"{text!r} is not a comma-separated list of numbers") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise InputError(f"{text!r} must hold finite numbers")
    return values


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add this module's sub-commands to the ``activeseat`` parser."""
    ex = subparsers.add_parser("excite", help="excitation signals of Table 4.2 (A, B, C, white)")
    ex.add_argument("--type", required=True, choices=["A", "B", "C", "white"])
    ex.add_argument("--amplitude-mm", type=float, default=None,
                    help="A: displacement amplitude; C: peak displacement")
    ex.add_argument("--amplitudes-mm", default=None, help="B: comma-separated amplitudes")
    ex.add_argument("--frequencies-hz", default=None,
                    help="A: comma-separated list (default thesis list); B: one frequency")
    ex.add_argument("--band-hz", default="0.5,20", help="C: band edges, default 0.5,20")
    ex.add_argument("--duration-s", type=float, default=None,
                    help="per step (A, B; default 40) or total (C 120, white 60)")
    ex.add_argument("--rms", type=float, default=1.0, help="white: r.m.s. of the noise")
    ex.add_argument("--fs-hz", type=float, default=1000.0)
    ex.add_argument("--seed", type=int, default=0)
    ex.add_argument("--max-stroke-mm", type=float, default=10.0)
    ex.add_argument("--max-accel-g", type=float, default=10.0)
    ex.add_argument("--out", required=True, help="recording CSV to write")
    ex.set_defaults(handler=_excite)

    sp = subparsers.add_parser("spectra", help="PSD, H1, H2, coherence of a recording")
    sp.add_argument("--data", required=True)
    sp.add_argument("--input", required=True)
    sp.add_argument("--output", required=True)
    sp.add_argument("--segment-s", type=float, default=None)
    sp.add_argument("--out", required=True, help="FRF.json to write")
    sp.add_argument("--plot", default=None, help="PNG of magnitude, phase and coherence")
    sp.set_defaults(handler=_spectra)

    idn = subparsers.add_parser("identify", help="identify a path (FIR, modal, LMS, FBLMS)")
    idn.add_argument("--data", required=True)
    idn.add_argument("--input", required=True)
    idn.add_argument("--output", required=True)
    idn.add_argument("--method", required=True,
                     choices=["fir", "fir-regularized", "modal", "lms", "fblms"])
    idn.add_argument("--taps", type=int, default=None,
                     help="FIR length (default 256; modal: from the fitted decay)")
    idn.add_argument("--modes", type=int, default=2)
    idn.add_argument("--step", type=float, default=None,
                     help="lms: normalised step mu_bar (default 0.05); fblms: mu0 (default 0.1)")
    idn.add_argument("--out", required=True, help="PATH.json to write")
    idn.add_argument("--plot", default=None, help="PNG: Bode plot of the identified path")
    idn.set_defaults(handler=_identify)

    rep = subparsers.add_parser("reproduce", help="reproduce a result of the thesis")
    rep.add_argument("what", choices=["online-identification"])
    rep.add_argument("--json", action="store_true", help="print the records as JSON")
    rep.add_argument("--plot", default=None, help="PNG: Bode plots like Figures 7.9 and 7.11")
    rep.add_argument("--seed", type=int, default=0)
    rep.set_defaults(handler=_reproduce)


def _check_out(path: str, suffix: str, setting: str = "--out") -> None:
    if not path.lower().endswith(suffix):
        raise InputError(f"{setting} {path}: expected a {suffix} file")


def _png(fig) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    return buffer.getvalue()


def _excite(args: argparse.Namespace) -> int:
    from sysid import excitation as ex
    from sysid.timeseries import write_recording

    _check_out(args.out, ".csv")
    limits = {"max_stroke_mm": args.max_stroke_mm, "max_accel_g": args.max_accel_g}
    common = {"fs_hz": args.fs_hz}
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


def _spectra(args: argparse.Namespace) -> int:
    from sysid.spectra import amplitude_dependence, frf_estimates, stepped_sine_transmissibility
    from sysid.timeseries import read_recording

    _check_out(args.out, ".json")
    if args.plot:
        _check_out(args.plot, ".png", "--plot")
    rec = read_recording(args.data)
    x, y = rec.channel(args.input), rec.channel(args.output)
    est = frf_estimates(x, y, rec.fs_hz, args.segment_s)
    payload = {
        "data": {"path": str(args.data), "sha256": sha256_of_file(args.data)},
        "input": args.input,
        "output": args.output,
        "settings": est.settings,
        "frequency_hz": est.frequency_hz,
        "h1_mag": np.abs(est.h1),
        "h1_phase_deg": np.degrees(np.angle(est.h1)),
        "h2_mag": np.abs(est.h2),
        "h2_phase_deg": np.degrees(np.angle(est.h2)),
        "coherence": est.coherence,
        "psd_input": est.psd_input,
        "psd_output": est.psd_output,
    }
    if "frequency_hz" in rec.channels:
        amp = rec.channels.get("amplitude_mm")
        st = stepped_sine_transmissibility(x, y, rec.fs_hz, rec.channels["frequency_hz"], amp)
        payload["stepped_sine"] = {
            "frequency_hz": st.frequency_hz, "amplitude_mm": st.amplitude_mm,
            "magnitude": st.magnitude, "phase_deg": st.phase_deg,
        }
        if amp is not None and np.unique(amp).size > 1:
            payload["amplitude_dependence"] = amplitude_dependence(st)
    png = _spectra_plot(est, args) if args.plot else None
    atomic_write_json(args.out, payload)
    if png is not None:
        atomic_write_bytes(args.plot, png)
    print(f"spectra {args.input} -> {args.output}: {est.frequency_hz.size} bins,"
          f" {est.settings['averages']} averages -> {args.out}")
    return 0


def _spectra_plot(est, args) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    f = est.frequency_hz
    ax[0].semilogy(f, np.abs(est.h1), label="H1")
    ax[0].semilogy(f, np.abs(est.h2), "--", label="H2")
    ax[0].set_ylabel("|H|")
    ax[0].legend()
    ax[1].plot(f, np.degrees(np.angle(est.h1)), label="H1")
    ax[1].set_ylabel("phase (deg)")
    ax[2].plot(f, est.coherence)
    ax[2].set_ylabel("coherence")
    ax[2].set_xlabel("frequency (Hz)")
    fig.suptitle(f"{args.input} -> {args.output}")
    data = _png(fig)
    plt.close(fig)
    return data


def _identify(args: argparse.Namespace) -> int:
    from sysid.identify import identify_path
    from sysid.paths import save_path
    from sysid.plots import path_bode_png
    from sysid.timeseries import read_recording

    _check_out(args.out, ".json")
    if args.plot:
        _check_out(args.plot, ".png", "--plot")
    rec = read_recording(args.data)
    model = identify_path(rec, args.input, args.output, args.method, args.taps, args.modes,
                          args.step)
    w, fit, modes = model.taps, model.fit_percent, model.modes
    png = path_bode_png(model) if args.plot else None
    save_path(args.out, model, data_path=args.data)
    if png is not None:
        atomic_write_bytes(args.plot, png)
    extra = ""
    if modes:
        extra = " modes " + ", ".join(
            f"{f:.3f} Hz/{z:.3f}" for f, z in zip(modes["frequency_hz"], modes["damping"],
                                                 strict=True))
    print(f"identify {args.method}: {w.size} taps, held-out fit {fit:.1f} %{extra} -> {args.out}")
    return 0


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
