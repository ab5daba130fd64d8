"""Adaptive identification kernels: known answers, flat-state embedding, divergence."""

import numpy as np
import pytest
from scipy import signal

from seatbase.errors import InputError
from sysid import adaptive as ad


def _thesis_path(n, seed=0, taps=128):
    wn = 157.0
    bz, az, _ = signal.cont2discrete(([1.2 * wn**2], [1, 2 * 0.2 * wn, wn**2]), 1e-3, "zoh")
    bz = bz.ravel()
    impulse = signal.lfilter(bz, az, np.r_[1.0, np.zeros(taps - 1)])
    x = np.random.default_rng(seed).normal(0.0, 1e-2, n)
    return x, signal.lfilter(bz, az, x), impulse


def _misalignment_db(w, s):
    return 10 * np.log10(np.sum((w - s) ** 2) / np.sum(s**2))


@pytest.mark.parametrize("method", ["lms", "fblms"])
def test_identifies_thesis_path_offline(method):
    x, d, s = _thesis_path(60_000)
    result = ad.lms_identify(x, d, 128) if method == "lms" else ad.fblms_identify(x, d, 128)
    assert _misalignment_db(result.taps, s) < -40.0


def test_push_loop_equals_whole_record_driver():
    x, d, _ = _thesis_path(3_000, taps=32)
    params = ad.fblms_new_params(32, 0.2, 0.8, 5.0)
    a, b = ad.fblms_new_state(32), ad.fblms_new_state(32)
    errors = ad.fblms_run(a, params, x, d)
    one_by_one = np.array([ad.fblms_push(b, params, xi, di) for xi, di in zip(x, d, strict=True)])
    np.testing.assert_array_equal(errors, one_by_one)
    np.testing.assert_array_equal(a, b)
    lp = ad.lms_new_params(32, 0.01)
    la, lb = ad.lms_new_state(32), ad.lms_new_state(32)
    e_lms = ad.lms_run(la, lp, x, d)
    e_one = [ad.lms_push(lb, lp, xi, di) for xi, di in zip(x, d, strict=True)]
    np.testing.assert_array_equal(e_lms, e_one)


@pytest.mark.parametrize(("mu0", "c"), [(0.2, 5.0), (40.0, 0.0)])
def test_block_wise_driver_split_mid_block_equals_the_per_sample_push(mu0, c):
    # fblms_run does whole blocks at once: a call that starts inside a block, and a step that
    # diverges (weights frozen, errors still formed), must give the push loop's numbers.
    x, d, _ = _thesis_path(3_000, taps=32)
    params = ad.fblms_new_params(32, mu0, 0.8, c)
    a, b = ad.fblms_new_state(32), ad.fblms_new_state(32)
    with np.errstate(all="ignore"):
        errors = np.r_[ad.fblms_run(a, params, x[:1_001], d[:1_001]),
                       ad.fblms_run(a, params, x[1_001:], d[1_001:])]
        one_by_one = [ad.fblms_push(b, params, xi, di) for xi, di in zip(x, d, strict=True)]
    np.testing.assert_array_equal(errors, one_by_one)
    np.testing.assert_array_equal(a, b)
    assert a[2] == (1.0 if mu0 > 2.0 else 0.0)  # the large step diverges inside the record


@pytest.mark.parametrize("taps", [1, 3, 8, 13])
def test_block_outputs_are_summed_in_the_order_of_the_per_sample_dot_product(taps):
    rng = np.random.default_rng(taps)
    weights, inputs = rng.normal(size=taps), rng.normal(size=2 * taps)
    acc = np.zeros(taps)
    ad.accumulate_outputs(acc, weights, inputs, taps)
    expected = []
    for t in range(taps):
        y = 0.0
        for k in range(taps):
            y += weights[k] * inputs[taps + t - k]
        expected.append(y)
    np.testing.assert_array_equal(acc, expected)


def test_deferred_push_gives_the_same_weights_as_the_per_sample_push():
    x, d, _ = _thesis_path(3_000, taps=32)
    params = ad.fblms_new_params(32, 0.2, 0.8, 5.0)
    a, b = ad.fblms_new_state(32), ad.fblms_new_state(32)
    errors = ad.fblms_run(a, params, x, d)
    for xi, di in zip(x, d, strict=True):
        ad.fblms_push_deferred(b, params, xi, di)
    np.testing.assert_array_equal(ad.fblms_taps(b, params), ad.fblms_taps(a, params))
    n_done = x.size - x.size % 32
    assert b[3] == errors[n_done - 1]


def test_fblms_block_equals_block_lms_with_c_zero():
    # With white input and c = 0 the constrained FBLMS is block LMS with mu_i = mu0/P_x,i:
    # check one block update against the direct time-domain correlation.
    taps = 16
    rng = np.random.default_rng(3)
    x = rng.normal(size=taps)
    d = rng.normal(size=taps)
    params = ad.fblms_new_params(taps, 0.5, 0.0, 0.0, 0.0)
    # After the first block (zero weights, x of block 0 preceded by zeros) the error is d.
    xb = np.r_[np.zeros(taps), x]
    mu_i = 0.5 / np.abs(np.fft.rfft(xb)) ** 2
    e_pad = np.r_[np.zeros(taps), d]
    expected = np.fft.irfft(mu_i * np.conj(np.fft.rfft(xb)) * np.fft.rfft(e_pad), 2 * taps)
    state1 = ad.fblms_new_state(taps)
    ad.fblms_run(state1, params, x, d)
    np.testing.assert_allclose(ad.fblms_taps(state1, params), expected[:taps], atol=1e-12)


@pytest.mark.parametrize("method", ["lms", "fblms"])
def test_diverging_step_is_an_input_error(method):
    x, d, _ = _thesis_path(20_000, taps=64)
    with pytest.raises(InputError, match="diverges"):
        if method == "lms":
            ad.lms_identify(x, d, 64, mu_bar=5.0)
        else:
            ad.fblms_identify(x, d, 64, mu0=20.0)


def test_too_short_record_is_an_input_error():
    with pytest.raises(InputError, match="fewer than"):
        ad.lms_identify(np.ones(10), np.ones(10), 64)
