"""The default ``modal`` method from zeta 0.005 to 0.4: 60 s of white noise, 30 dB output SNR.

The structures are generated here (``sysid_synthetic.Structure``: sampled exactly for a held
input, simulated from rest); none is shipped data. The first three are the cases of the issue
that each older estimator got wrong.
"""

import numpy as np
import pytest
from sysid_synthetic import Structure

from sysid.frf import measured_frf
from sysid.identify import identify_path
from sysid.local_polynomial import lpm_frf
from sysid.path_validation import noise_model, residual_tests
from sysid.timeseries import Recording

FS = 1000.0
SECONDS = 60.0
SNR_DB = 30.0

CASES = {
    "seat 5 Hz / 0.30": ([5.0], [0.30]),
    "8.3 Hz / 0.06 + 19.5 Hz / 0.12": ([8.3, 19.5], [0.06, 0.12]),
    "light 5 Hz / 0.01": ([5.0], [0.01]),
    "lightest 15 Hz / 0.005": ([15.0], [0.005]),
    "three modes 4 / 0.4, 9 / 0.2, 30 / 0.05": ([4.0, 9.0, 30.0], [0.4, 0.2, 0.05]),
}


def white_noise_record(frequency_hz, damping, seed, shapes=None):
    """(structure, recording) of ``SECONDS`` of white noise through the modes, output noise
    ``SNR_DB`` below the output's r.m.s."""
    f = np.asarray(frequency_hz, float)
    shapes = np.ones((1, f.size)) if shapes is None else np.asarray(shapes, float)
    structure = Structure(f, np.asarray(damping, float), shapes, FS)
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(round(SECONDS * FS))
    y0 = structure.response(u)
    y = y0 + np.std(y0, axis=1, keepdims=True) * 10 ** (-SNR_DB / 20) * rng.standard_normal(
        y0.shape)
    channels = {"force": u, **{f"acc{i + 1}": row for i, row in enumerate(y)}}
    return structure, Recording(np.arange(u.size) / FS, FS, channels, {}, "synthetic")


def _check_modes(path, structure):
    f = np.array(path.modes["frequency_hz"])
    z = np.array(path.modes["damping"])
    assert f.size == structure.frequency_hz.size, f"modes {f}, truth {structure.frequency_hz}"
    assert np.max(np.abs(f / structure.frequency_hz - 1)) < 0.01
    assert np.max(np.abs(z / structure.damping - 1)) < 0.10
    for key in ("frequency_std_hz", "damping_std", "gain_std"):
        std = np.array(path.modes[key])
        assert std.shape == f.shape and np.all(np.isfinite(std) & (std > 0))
    return (f - structure.frequency_hz) / np.array(path.modes["frequency_std_hz"]), (
        z - structure.damping) / np.array(path.modes["damping_std"])


@pytest.mark.parametrize("case", list(CASES))
def test_every_mode_within_1_percent_and_10_percent(case):
    structure, rec = white_noise_record(*CASES[case], seed=7)
    path = identify_path(rec, "force", "acc1", "modal")
    _check_modes(path, structure)
    assert path.estimation["estimator"] == "local-polynomial"
    refinement = path.estimation["refinement"]
    assert refinement["chosen"] in ("frequency-ml", "output-error")
    assert set(refinement["candidates"]) == {"frequency-ml", "output-error"}
    (check,) = path.validation
    assert check["fit_percent"] > 90  # 30 dB SNR caps the held-out fit near 96.8 %
    assert check["noise_model"]["kind"] == "ar"
    assert set(check["tests_passed"]) <= {"whiteness", "input_residual"}


@pytest.mark.parametrize("case", ["seat 5 Hz / 0.30", "light 5 Hz / 0.01"])
def test_modes_is_a_cap_not_a_count(case):
    structure, rec = white_noise_record(*CASES[case], seed=8)
    path = identify_path(rec, "force", "acc1", "modal", modes=3)
    _check_modes(path, structure)  # no spurious mode added to reach 3
    capped = identify_path(rec, "force", "acc1", "modal", modes=1)
    assert len(capped.modes["frequency_hz"]) == 1


def test_stated_uncertainty_covers_the_error_monte_carlo():
    """20 records of the two-mode case: |error| < 3 std in at least 90 % of the 80 values."""
    ratios = []
    for seed in range(20):
        structure, rec = white_noise_record(*CASES["8.3 Hz / 0.06 + 19.5 Hz / 0.12"],
                                            seed=100 + seed)
        rf, rz = _check_modes(identify_path(rec, "force", "acc1", "modal"), structure)
        ratios += [*rf, *rz]
    ratios = np.abs(ratios)
    assert np.mean(ratios < 3) >= 0.9
    assert np.sqrt(np.mean(ratios**2)) < 2.0  # not merely covered by huge error bars ...
    assert np.sqrt(np.mean(ratios**2)) > 0.4  # ... nor by tiny errors with a wrong std


def test_local_polynomial_frf_is_within_its_variance_away_from_sharp_peaks():
    structure, rec = white_noise_record([5.0], [0.3], seed=3)
    u, y = rec.channel("force"), rec.channel("acc1")[None, :]
    f, g, variance, noise, _ = lpm_frf(u, y, FS)
    error = np.abs(g - structure.frequency_response(f)) ** 2 / variance
    assert 0.8 < np.mean(error) < 1.25
    # the output noise is white: its variance per line is flat (DFT scaled by 1 / sqrt(N))
    sigma2 = np.var(y - structure.response(u))
    assert np.median(noise) == pytest.approx(sigma2, rel=0.1)
    frf = measured_frf(u, y, FS)
    assert frf.estimator == "local-polynomial" and frf.band_source == "detected"
    assert 40 < frf.band_hz[1] < 200  # ends where the FRF sinks below its noise


def test_whiteness_against_a_noise_model_on_coloured_noise():
    rng = np.random.default_rng(4)
    n = 40_000
    u = rng.standard_normal(n)
    coloured = np.convolve(rng.standard_normal(n + 50), np.exp(-np.arange(50) / 8.0))[:n]
    half = n // 2
    plain = residual_tests("y", 90.0, coloured[half:], u[half:])
    assert not plain.passed  # the old test: coloured noise fails whiteness
    whitened = residual_tests("y", 90.0, coloured[half:], u[half:],
                              noise_model(coloured[:half]), "identification residual")
    summary = whitened.summary()
    assert summary["whiteness"]["passed"] and summary["input_residual"]["passed"]
    assert summary["noise_model"] == {"kind": "ar", "order": 10,
                                      "source": "identification residual"}
    # a residual that still holds input-driven error fails even after prewhitening
    leak = coloured[half:] + 0.2 * np.convolve(u, [0.0, 1.0, 0.5])[half:n]
    bad = residual_tests("y", 90.0, leak, u[half:], noise_model(coloured[:half]))
    assert not bad.summary()["input_residual"]["passed"]


def test_modal_oe_states_finite_uncertainties():
    _, rec = white_noise_record([5.0], [0.3], seed=5)
    path = identify_path(rec, "force", "acc1", "modal-oe", modes=1)
    f, z = path.modes["frequency_hz"][0], path.modes["damping"][0]
    f_std, z_std = path.modes["frequency_std_hz"][0], path.modes["damping_std"][0]
    assert np.isfinite(f_std) and np.isfinite(z_std) and f_std > 0 and z_std > 0
    assert abs(f - 5.0) < 5 * f_std + 1e-3 and abs(z - 0.3) < 5 * z_std + 1e-3
    assert path.validation and path.validation[0]["noise_model"]["kind"] == "ar"
