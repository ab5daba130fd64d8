"""Best linear approximation from multisine realisations: linear system, seat with friction and
a drive dead band, the command line round trip and its bad inputs."""

import json
import math

import numpy as np
import pytest
from cli_checks import expect_bad
from scipy import signal, stats

from activeseat.cli import main
from seatbase.errors import InputError
from sysid.bla import best_linear_approximation, design_from_header, distortion_summary
from sysid.multisine import multisine, multisine_realisations
from sysid.paths import load_path
from sysid.timeseries import read_design, read_recording, write_recording

FS = 1000.0


def _linear_paths() -> list[tuple[np.ndarray, np.ndarray]]:
    """Discrete (zero-order hold) transfer functions (b, a) from a force to two outputs of a
    structure with two well-damped modes (5 Hz, zeta 0.2; 12 Hz, zeta 0.1)."""
    modes = ((5.0, 0.2), (12.0, 0.1))
    paths = []
    for shape in ((1.0, 0.5), (0.3, -1.0)):
        num, den = np.zeros(1), np.ones(1)
        for (f, z), phi in zip(modes, shape, strict=True):
            w = 2 * np.pi * f
            mode_den = np.array([1.0, 2 * z * w, w * w])
            num = np.polyadd(np.polymul(num, mode_den), phi * w * w * den)
            den = np.polymul(den, mode_den)
        b, a, _ = signal.cont2discrete((num, den), 1 / FS, method="zoh")
        paths.append((b.ravel(), a))
    return paths


def _seat(force_n, friction_n=15.0, dead_band_n=5.0, mass_kg=60.0, f0_hz=3.0, zeta=0.15,
          slip_m_s=0.005, substeps=4) -> np.ndarray:
    """Pan acceleration (m/s^2) of a 1-DOF seat (mass on a spring and a viscous damper, a
    Coulomb friction ``friction_n`` smoothed over ``slip_m_s``) driven by the command force
    (N) through a drive dead band of +-``dead_band_n``; semi-implicit Euler, ``substeps`` per
    sample, from rest."""
    k = mass_kg * (2 * math.pi * f0_hz) ** 2
    c = 2 * zeta * math.sqrt(k * mass_kg)
    dt = 1 / FS / substeps
    drive = np.sign(force_n) * np.maximum(np.abs(force_n) - dead_band_n, 0.0)
    x = v = 0.0
    out = np.empty(drive.size)
    for i, f in enumerate(drive.tolist()):
        for _ in range(substeps):
            v += dt * (f - k * x - c * v - friction_n * math.tanh(v / slip_m_s)) / mass_kg
            x += dt * v
        out[i] = (f - k * x - c * v - friction_n * math.tanh(v / slip_m_s)) / mass_kg
    return out


def _noisy(y, relative, seed):
    y = np.atleast_2d(y)
    rng = np.random.default_rng(seed)
    return y + relative * y.std(axis=1, keepdims=True) * rng.normal(size=y.shape)


def test_realisations_follow_the_design():
    sig = multisine_realisations((1.0, 20.0), 2.0, 4, 3, FS, rms=2.0, grid="odd-odd", seed=5)
    u = sig.channels["u"].reshape(3, 4, 2000)
    assert np.allclose(u, u[:, :1])                         # periodic in each realisation
    assert not np.allclose(u[0], u[1])                      # independent phases
    assert np.allclose(np.sqrt(np.mean(u**2, axis=(1, 2))), 2.0)
    spectrum = np.abs(np.fft.rfft(u[1, 0]))
    excited = np.flatnonzero(spectrum > 1e-6 * spectrum.max())
    assert np.all(excited % 4 == 1) and excited.size == sig.settings["lines"]
    assert np.allclose(excited / 2.0, np.clip(excited / 2.0, 1.0, 20.0))
    first = multisine((1.0, 20.0), 2.0, 4, FS, 2.0, "odd-odd", 5).channels["u"]
    assert np.allclose(u[0].ravel(), first)
    assert {k: sig.settings[k] for k in ("periods", "realisations", "grid", "seed")} == {
        "periods": 4, "realisations": 3, "grid": "odd-odd", "seed": 5}
    for kwargs, fragment in (({"realisations": 1}, "--realisations"),
                             ({"periods": 2}, "--periods 2")):
        args = {"periods": 4, "realisations": 3, **kwargs}
        with pytest.raises(InputError, match=fragment):
            multisine_realisations((1.0, 20.0), 2.0, args["periods"], args["realisations"], FS)


def test_linear_system_nonlinear_variance_within_the_noise_scatter():
    """On a linear system total / noise variance follows F(2 (M - 1), 2 M (P' - 1)): its 99 %
    quantile is exceeded on about 1 % of the lines, the BLA lies within its noise variance of
    the true FRF, and the detection lines hold noise only."""
    paths = _linear_paths()
    ratios, errors, flags = [], [], []
    for seed in range(4):
        sig = multisine_realisations((1.0, 40.0), 2.0, 4, 6, FS, grid="odd-odd", seed=seed)
        u = sig.channels["u"]
        y = _noisy([signal.lfilter(b, a, u) for b, a in paths], 0.05, 100 + seed)
        result = best_linear_approximation(u, y, FS, design_from_header(sig.settings, "sim"))
        truth = np.array([signal.freqz(b, a, result.frequency_hz, fs=FS)[1] for b, a in paths])
        ratios.append((result.total_variance / result.noise_variance).ravel())
        errors.append((np.abs(result.bla - truth) ** 2 / result.noise_variance).ravel())
        for o in range(2):
            summary = distortion_summary(result, o)
            flags.append(summary["variance_test"]["detected"])
            flags.extend(d["detected"] for d in summary["detection"].values())
            assert set(summary["detection"]) == {"even", "odd"}
    ratio, error = np.concatenate(ratios), np.concatenate(errors)
    dfn, dfd = result.variance_dof
    assert ratio.size == 8 * result.frequency_hz.size == 8 * 19
    exceed = np.count_nonzero(ratio > stats.f.ppf(0.99, dfn, dfd))
    assert exceed <= stats.binom.ppf(0.999, ratio.size, 0.01)       # about 1 %
    assert stats.kstest(ratio, stats.f(dfn, dfd).cdf).pvalue > 1e-3
    # |BLA - G|^2 / noise variance follows F(2, 2 M (P' - 1)): the noise variance is the BLA's
    assert stats.kstest(error, stats.f(2, dfd).cdf).pvalue > 1e-3
    assert not any(flags)


def _seat_bla(friction_n, dead_band_n, seed=1):
    sig = multisine_realisations((0.5, 20.0), 4.0, 4, 5, FS, rms=100.0, grid="odd-odd",
                                 seed=seed)
    u = sig.channels["u"]
    y = _noisy(_seat(u, friction_n, dead_band_n), 0.01, seed)
    return best_linear_approximation(u, y, FS, design_from_header(sig.settings, "sim"))


def test_seat_friction_and_dead_band_detected_above_the_noise():
    """Coulomb friction and a drive dead band (both odd nonlinearities) show as nonlinear
    variance far above the noise on the excited lines of the band and on the odd detection
    lines, not on the even ones; without them the same seat shows none."""
    result = _seat_bla(15.0, 5.0)
    summary = distortion_summary(result, 0)
    test = summary["variance_test"]
    assert test["lines"] == 19 and test["exceeding"] >= 17 and test["detected"]
    assert summary["detection"]["odd"]["detected"]
    assert summary["detection"]["odd"]["level_db"] > 20
    assert not summary["detection"]["even"]["detected"]
    assert summary["nonlinear_to_bla_db"]["median"] > summary["noise_to_bla_db"]["median"] + 20
    assert summary["detected"]
    linear = distortion_summary(_seat_bla(0.0, 0.0), 0)
    assert not linear["detected"]
    assert linear["variance_test"]["exceeding"] <= linear["variance_test"]["limit"]


def test_distortion_found_in_the_band_where_it_lies():
    """Excited over 0.5-100 Hz: the suspension's Coulomb friction distorts most around the
    3 Hz seat resonance, where it is a large share of the force, and less and less above; a
    dead band of the drive ahead of the linear seat (a static input nonlinearity) distorts
    every line alike relative to the BLA. Both stay detected above the noise in each band."""
    low, high = (2.0, 12.0), (50.0, 100.0)
    levels = {}
    for friction_n, dead_band_n in ((15.0, 0.0), (0.0, 5.0)):
        sig = multisine_realisations((0.5, 100.0), 2.0, 4, 5, FS, rms=100.0, grid="odd-odd",
                                     seed=2)
        u = sig.channels["u"]
        y = _noisy(_seat(u, friction_n, dead_band_n), 0.01, 2)
        result = best_linear_approximation(u, y, FS, design_from_header(sig.settings, "sim"))
        bands = [distortion_summary(result, 0, band) for band in (low, high)]
        assert all(b["variance_test"]["detected"] for b in bands)
        levels[friction_n > 0] = [b["nonlinear_to_bla_db"]["median"] for b in bands]
    assert levels[True][0] > levels[True][1] + 10          # friction: the resonance band
    assert abs(levels[False][0] - levels[False][1]) < 3     # dead band: flat


def test_rig_twin_friction_and_backlash_detected():
    """The validated rig twin (Dahl friction of the damper and the guides, backlash dead zone
    of the drive, its noise sources) driven by a multisine command at its identification
    level: the seat pan's nonlinear distortion stands far above the noise, on the excited and
    on the odd detection lines."""
    from design.plants import build_plant, simulate

    plant = build_plant("rig-twin")
    sig = multisine_realisations((0.5, 20.0), 4.0, 4, 4, plant.fs_hz,
                                 rms=plant.identification_command_rms, grid="odd-odd", seed=3)
    u = sig.channels["u"]
    pan = simulate(plant, np.zeros_like(u), u, seed=4)[:, plant.sensor_index("seat_pan")]
    result = best_linear_approximation(u, pan, plant.fs_hz,
                                       design_from_header(sig.settings, "twin"))
    summary = distortion_summary(result, 0)
    assert summary["variance_test"]["detected"] and summary["detection"]["odd"]["detected"]
    assert summary["nonlinear_to_bla_db"]["median"] > summary["noise_to_bla_db"]["median"] + 20


def _excite(tmp_path, *extra):
    out = tmp_path / "excite.csv"
    assert main(["excite", "--kind", "multisine", "--realisations", "4", "--periods", "4",
                 "--band", "0.5,20", "--period-s", "2", "--rms", "100", "--unit", "N",
                 "--out", str(out), *extra]) == 0
    return out


def _record(tmp_path, excite, friction_n=15.0, dead_band_n=5.0, name="rec.csv", **change):
    played = read_recording(excite)
    design = {**read_design(excite), **change}
    u = played.channel("u")
    y = _noisy(_seat(u, friction_n, dead_band_n), 0.01, 7)[0]
    path = tmp_path / name
    write_recording(path, played.fs_hz, {"u": u, "seat_pan": y}, {"u": "N", "seat_pan": "m/s^2"},
                    digits=12, design=design)
    return path


def test_cli_round_trip_excite_spectra_identify(tmp_path, capsys):
    excite = _excite(tmp_path)
    design = read_design(excite)
    assert {k: design[k] for k in ("band_hz", "grid", "period_s", "periods", "realisations",
                                   "seed")} == {"band_hz": [0.5, 20.0], "grid": "odd-odd",
                                                "period_s": 2.0, "periods": 4,
                                                "realisations": 4, "seed": 0}
    assert read_recording(excite).channel("u").size == 4 * 4 * 2000
    record = _record(tmp_path, excite)
    frf_json, png = tmp_path / "FRF.json", tmp_path / "frf.png"
    assert main(["spectra", "--data", str(record), "--input", "u", "--output", "seat_pan",
                 "--out", str(frf_json), "--plot", str(png)]) == 0
    assert "nonlinear distortion detected: True" in capsys.readouterr().out
    payload = json.loads(frf_json.read_text())
    rec = read_recording(record)
    direct = best_linear_approximation(rec.channel("u"), rec.channel("seat_pan"), rec.fs_hz,
                                       design_from_header(design, "x"))
    out = payload["frf"]["seat_pan"]
    assert payload["estimator"] == "bla" and payload["band_hz"] == [0.5, 20.0]
    for key in ("mag", "phase_deg", "std"):
        assert len(out[key]) == direct.frequency_hz.size
    assert np.allclose(out["bla_mag"], np.abs(direct.bla[0]))
    assert np.allclose(out["bla_phase_deg"], np.degrees(np.angle(direct.bla[0])))
    assert np.allclose(out["noise_std"], np.sqrt(direct.noise_variance[0]))
    assert np.allclose(out["nonlinear_std"], np.sqrt(direct.nonlinear_variance[0]))
    assert np.allclose(np.square(out["std"]), np.square(out["noise_std"])
                       + np.square(out["nonlinear_std"]))
    distortion = payload["bla"]["distortion"]["seat_pan"]
    assert distortion["detected"] and distortion["detection"]["odd"]["detected"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    path_json = tmp_path / "PATH.json"
    assert main(["identify", "--data", str(record), "--input", "u", "--output", "seat_pan",
                 "--method", "fir", "--taps", "64", "--out", str(path_json)]) == 0
    level = load_path(path_json).nonlinear_distortion
    assert level == json.loads(path_json.read_text())["nonlinear_distortion"]
    assert level["detected"] and level["realisations"] == 4 and level["periods_used"] == 3
    assert level["nonlinear_to_bla_db"] == pytest.approx(distortion["nonlinear_to_bla_db"])
    linear = _record(tmp_path, excite, 0.0, 0.0, "linear.csv")
    assert main(["identify", "--data", str(linear), "--input", "u", "--output", "seat_pan",
                 "--method", "fir", "--taps", "64", "--out", str(tmp_path / "P.json")]) == 0
    assert not load_path(tmp_path / "P.json").nonlinear_distortion["detected"]


def test_cli_bad_inputs(tmp_path, capsys):
    excite = _excite(tmp_path)
    out = tmp_path / "FRF.json"

    def spectra(data, *extra):
        return ["spectra", "--data", str(data), "--input", "u", "--output", "seat_pan",
                "--out", str(out), *extra]

    good = _record(tmp_path, excite)
    rec = read_recording(good)
    short = tmp_path / "short.csv"
    write_recording(short, rec.fs_hz, {k: v[:-2000] for k, v in rec.channels.items()},
                    digits=12, design=read_design(good))
    expect_bad(capsys, spectra(short), out, "M x P x N")
    expect_bad(capsys, ["identify", "--data", str(short), "--input", "u", "--output",
                        "seat_pan", "--method", "fir", "--taps", "64", "--out", str(out)], out,
               "M x P x N")
    cases = [({"realisations": 1}, "M >= 2"), ({"periods": 2}, "P >= 3"),
             ({"periods": 1}, "P >= 3"), ({"fs_hz": 500.0}, "sampling rate"),
             ({"periods": 2 * 4, "realisations": 4 // 2}, "not periodic"),
             ({"band_hz": [20.5, 40.0]}, "not the header's multisine"),
             ({"realisations": "4"}, "'realisations' must be an integer")]
    for i, (change, fragment) in enumerate(cases):
        data = _record(tmp_path, excite, name=f"bad{i}.csv", **change)
        expect_bad(capsys, spectra(data), out, fragment)
    expect_bad(capsys, spectra(good, "--band", "1,10"), out, "--band")
    broken = tmp_path / "broken.csv"
    broken.write_text(good.read_text().replace("; design: {", "; design: {{", 1))
    expect_bad(capsys, spectra(broken), out, "not valid JSON")
    csv = tmp_path / "x.csv"
    base = ["excite", "--kind", "multisine", "--band", "0.5,20", "--period-s", "4",
            "--out", str(csv)]
    expect_bad(capsys, [*base, "--realisations", "1"], csv, "--realisations")
    expect_bad(capsys, [*base, "--realisations", "3", "--periods", "2"], csv, "--periods 2")
    expect_bad(capsys, ["excite", "--kind", "white", "--realisations", "3", "--out", str(csv)],
               csv, "--realisations")
