"""Identification of lightly damped structures under multisine excitation ."""

import numpy as np
import pytest
from sysid_synthetic import close_pair, eight_modes, multisine_record

from seatbase.errors import InputError
from sysid.frf import MeasuredFrf, measured_frf
from sysid.identify import identify_path
from sysid.modal_frf import identify_modes
from sysid.multisine import multisine
from sysid.timeseries import Recording

FS = 400.0
PERIOD_S = 18.75  # 8 periods = 60 000 samples


def _recording(u, y):
    channels = {"force": u, **{f"acc{i + 1}": row for i, row in enumerate(y)}}
    units = {"force": "N", **{f"acc{i + 1}": "m/s^2" for i in range(len(y))}}
    return Recording(np.arange(u.size) / FS, FS, channels, units, "synthetic")


@pytest.fixture(scope="module")
def eight():
    structure = eight_modes(FS)
    u, y = multisine_record(structure, PERIOD_S, 8, noise=0.05)
    return structure, u, y


def test_multisine_is_periodic_with_low_crest_factor():
    sig = multisine((2.0, 15.0), 10.0, 3, FS, rms=2.0, grid="odd")
    x = sig.channels["u"]
    assert x.size == 12_000 and np.std(x) == pytest.approx(2.0)
    np.testing.assert_allclose(x[:4000], x[4000:8000])
    spectrum = np.abs(np.fft.rfft(x[:4000]))
    lines = np.flatnonzero(spectrum > 1e-6 * spectrum.max())
    assert lines.min() == 21 and lines.max() == 149 and np.all(lines % 2 == 1)
    assert sig.settings["crest_factor"] < 4.0


def test_frf_of_multisine_within_its_uncertainty_without_a_segment(eight):
    structure, u, y = eight
    frf = measured_frf(u, y, FS)
    assert frf.estimator == "periodic" and frf.band_source == "detected"
    assert frf.settings["period_samples"] == round(PERIOD_S * FS)
    assert frf.band_hz[0] == pytest.approx(2.0, abs=0.06) and frf.band_hz[1] == pytest.approx(
        15.0, abs=0.06)
    error = np.abs(frf.h - structure.frequency_response(frf.frequency_hz)) / frf.std
    # |error| / std is Rayleigh-like; 3 std holds 98.9 % of a Rayleigh variable
    assert np.mean(error < 3) > 0.97
    assert 0.6 < np.mean(error**2) < 1.6


def test_eight_modes_three_outputs(eight):
    structure, u, y = eight
    path = identify_path(_recording(u, y), "force", "acc1,acc2,acc3", "modal")
    f = np.array(path.modes["frequency_hz"])
    z = np.array(path.modes["damping"])
    assert f.size == structure.frequency_hz.size  # every mode, nothing spurious in the band
    assert np.max(np.abs(f / structure.frequency_hz - 1)) < 0.005
    assert np.max(np.abs(z / structure.damping - 1)) < 0.20
    f_std = np.array(path.modes["frequency_std_hz"])
    assert np.all(f_std > 0) and np.all(np.abs(f - structure.frequency_hz) < 5 * f_std)
    assert set(path.modes["gain_by_output"]) == {"acc1", "acc2", "acc3"}
    assert path.units["gain"] == "(m/s^2)/N"
    assert len(path.validation) == 3 and all(v["fit_percent"] > 90 for v in path.validation)
    assert path.estimation["band_source"] == "detected"


def test_close_pair_needs_three_outputs():
    structure = close_pair(FS)
    u, y = multisine_record(structure, PERIOD_S, 8, noise=0.05, seed=1)
    frf = measured_frf(u, y, FS)
    both = identify_modes(frf).model
    np.testing.assert_allclose(both.frequency_hz, structure.frequency_hz, rtol=0.005)
    np.testing.assert_allclose(both.damping, structure.damping, rtol=0.2)
    single = MeasuredFrf(frf.frequency_hz, frf.h[:1], frf.variance[:1], frf.band_hz,
                         frf.band_source, frf.estimator, frf.settings)
    assert identify_modes(single).model.frequency_hz.size == 2  # the pair seen as one mode


def test_default_path_keeps_a_close_pair_the_data_need():
    """The overlapping 8.0 / 8.12 Hz pair survives the output error's merge test."""
    structure = close_pair(FS)
    u, y = multisine_record(structure, PERIOD_S, 8, noise=0.05, seed=1)
    path = identify_path(_recording(u, y), "force", "acc1,acc2,acc3", "modal")
    np.testing.assert_allclose(path.modes["frequency_hz"], structure.frequency_hz, rtol=0.005)
    np.testing.assert_allclose(path.modes["damping"], structure.damping, rtol=0.2)


def test_white_noise_uses_the_local_polynomial_method_or_welch_when_asked():
    structure = close_pair(FS)
    u = np.random.default_rng(0).standard_normal(40_000)
    y = structure.response(u)
    frf = measured_frf(u, y, FS)
    # noise-free outputs: the FRF is determined over the whole excited band
    assert frf.estimator == "local-polynomial" and frf.band_hz[1] > 0.45 * FS
    assert frf.settings["resolution_hz"] == pytest.approx(FS / 40_000)
    assert measured_frf(u, y, FS, segment_s=10.0).estimator == "welch"


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [({"band_hz": (20.0, 40.0)}, "not excited"),
     ({"band_hz": (2.0, 250.0)}, "Nyquist"),
     ({"period_s": 7.0}, "does not divide"),
     ({"period_s": 7.00001}, "whole number")],
)
def test_bad_band_or_period(eight, kwargs, fragment):
    _, u, y = eight
    with pytest.raises(InputError, match=fragment):
        measured_frf(u, y, FS, where="rec.csv", **kwargs)
