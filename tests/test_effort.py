"""The effort weight: FXLMS leakage and LQG's r as one penalty on command power."""

import numpy as np
import pytest

from design.controllers import design_controller
from design.controllers.effort import effort_leakage
from design.controllers.fxlms import NarrowbandOptions
from design.controllers.lqg import LqgOptions
from design.controllers.rules import secondary_gain
from seatbase.errors import InputError
from sysid.paths import PathModel

FS = 1000.0


def _secondary():
    taps = np.zeros(64)
    taps[2:12] = 0.05 * np.exp(-0.3 * np.arange(10)) * np.cos(0.4 * np.arange(10))
    return PathModel(kind="fir", fs_hz=FS, input="u", output="e", taps=taps)


@pytest.mark.parametrize("kind", ["fxlms", "fxlms-online"])
def test_leakage_is_half_the_step_times_the_command_power_weight(kind):
    s = _secondary()
    ctrl = design_controller(kind, s, None, frequencies_hz=(6.0, 12.0), effort_weight=0.5)
    gains = secondary_gain(s.taps, FS, np.array([6.0, 12.0]))
    beta = 0.5 * np.min(gains) ** 2
    mu = np.asarray(ctrl.config["coefficients"]["step_sizes"]) / gains**2   # normalised rule
    np.testing.assert_allclose(ctrl.config["coefficients"]["leakage"], 0.5 * mu * beta)
    assert ctrl.config["design"]["command_power_weight"] == pytest.approx(beta)
    plain = design_controller(kind, s, None, frequencies_hz=(6.0,))
    assert plain.config["coefficients"]["leakage"] == [1e-6]


def test_leaky_fxlms_settles_at_the_weighted_optimum():
    # steady state of the leaky update on a pure tone through S: W = -S* D / (|S|^2 + beta),
    # so the residual is beta / (|S|^2 + beta) = rho / (1 + rho) of the disturbance
    s = _secondary()
    rho = 1.0
    ctrl = design_controller("fxlms", s, None, NarrowbandOptions(frequencies_hz=(6.0,),
                                                                 effort_weight=rho))
    n = 8000
    t = np.arange(n) / FS
    d = np.sin(2 * np.pi * 6.0 * t + 0.3)
    u_hist = np.zeros(s.taps.size)
    e = np.zeros(n)
    for k in range(n):
        y = float(s.taps @ u_hist)
        e[k] = d[k] + y
        u = ctrl.step(e[k])
        u_hist = np.roll(u_hist, 1)
        u_hist[0] = u
    tail = e[-2000:]
    ratio = np.sqrt(2.0) * np.std(tail)
    assert ratio == pytest.approx(rho / (1.0 + rho), rel=0.05)


def test_lqg_takes_the_same_effort_weight():
    s = _secondary()
    a = design_controller("lqg", s, None, LqgOptions(frequencies_hz=(6.0,), effort_weight=0.5))
    gain = secondary_gain(s.taps, FS, np.array([6.0]))[0]
    assert a.config["coefficients"]["weights"]["lqr_r"] == pytest.approx(0.5 * gain**2)
    with pytest.raises(InputError, match="effort_weight"):
        design_controller("lqg", s, None, LqgOptions(frequencies_hz=(6.0,), effort_weight=0.0))


@pytest.mark.parametrize("options, message", [
    (NarrowbandOptions(frequencies_hz=(6.0,), effort_weight=-1.0), ">= 0"),
    (NarrowbandOptions(frequencies_hz=(6.0,), effort_weight=float("nan")), ">= 0"),
    (NarrowbandOptions(frequencies_hz=(6.0,), effort_weight=1.0, leakage=1e-3), "not both"),
    (NarrowbandOptions(harmonics=(1.0,), effort_weight=1.0), "design frequencies"),
])
def test_bad_effort_weights_are_refused(options, message):
    with pytest.raises(InputError, match=message):
        design_controller("fxlms", _secondary(), None, options)


def test_a_leakage_of_one_is_refused():
    with pytest.raises(InputError, match="smaller weight"):
        effort_leakage(1e9, [1.0], [1.0])
