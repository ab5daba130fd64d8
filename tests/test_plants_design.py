"""Plants: thesis-sim against scipy's analog responses; rig-twin calibration and options."""

import numpy as np
import pytest
import scipy.signal

from design import plants
from design.noise import gaussian_pair
from design.plants import calibration, rig_twin_kernel, thesis_sim
from design.plants.simulation import simulate, write_simulated_recording
from fitting.models import thesis_parameters
from seatbase.errors import InputError


def _tone_gain(plant, f, which, n=4000):
    t = np.arange(n) / plant.fs_hz
    x = np.sin(2 * np.pi * f * t)
    base, cmd = (x, np.zeros(n)) if which == "primary" else (np.zeros(n), x)
    y = simulate(plant, base, cmd)[n // 2:, 0]
    tt = t[n // 2:]
    basis = np.column_stack([np.sin(2 * np.pi * f * tt), np.cos(2 * np.pi * f * tt)])
    c = np.linalg.lstsq(basis, y, rcond=None)[0]
    return complex(c[0], c[1])


@pytest.mark.parametrize("which", ["primary", "secondary"])
def test_thesis_sim_matches_freqs(which):
    plant = thesis_sim.thesis_sim()
    num, den = thesis_sim.thesis_sim_transfer_functions()[which]
    for f in (2.0, 6.0, 12.0, 25.0):
        _, h = scipy.signal.freqs(num, den, worN=[2 * np.pi * f])
        # ZOH sampling adds a half-sample delay plus the one-sample read-out of the loop order
        assert abs(_tone_gain(plant, f, which)) == pytest.approx(abs(h[0]), rel=0.01)


def test_rig_twin_calibration_targets():
    report = calibration.calibration_report()
    assert 10.0 <= report["empty_resonance_hz"] <= 14.0
    assert report["empty_peak_transmissibility"] > 2.0
    assert report["dummy_first_resonance_transmissibility_hz"] < 10.0


def test_rig_twin_mass_change_and_bad_inputs():
    params = thesis_parameters("gan2015-vertical")
    plant = plants.rig_twin.rig_twin(occupant_parameters=params, mass_change=(1.0, 85.0, 0.5),
                            measurement_noise=False)
    n = 3000
    t = np.arange(n) / 1000.0
    y = simulate(plant, np.sin(2 * np.pi * 6 * t), np.zeros(n))
    assert np.all(np.isfinite(y)) and y.shape == (n, 4)
    with pytest.raises(InputError):
        plants.rig_twin.rig_twin(occupant_parameters=params, occupant_mass_kg=30.0)
    with pytest.raises(InputError):
        plants.build_plant("nope")


def test_rig_twin_force_limit_counts_saturation():
    plant = plants.rig_twin.rig_twin(occupant="dummy", measurement_noise=False)
    state = plant.new_state()
    y = np.zeros(4)
    for _ in range(50):
        rig_twin_kernel.rig_twin_kernel(state, plant.params, 0.0, 1e5, y)
    assert plant.counters(state)["saturated_samples"] >= 49


def test_write_recording(tmp_path):
    from sysid.timeseries import read_recording

    plant = thesis_sim.thesis_sim()
    path = write_simulated_recording(plant, tmp_path / "rec.csv", np.ones(100), np.zeros(100))
    rec = read_recording(path)
    assert set(rec.channels) == {"base_accel", "command", "error"}


def test_rig_twin_noise_is_seeded_gaussian():
    plant = plants.rig_twin.rig_twin(occupant="dummy")
    state = plant.new_state(5)
    i = plant.noise_state_index
    draws = np.array([gaussian_pair(state, i) for _ in range(20000)]).ravel()
    assert abs(draws.mean()) < 0.03 and abs(draws.std() - 1.0) < 0.02
    assert abs(np.corrcoef(draws[:-1], draws[1:])[0, 1]) < 0.03
    n = 500
    base = np.zeros(n)
    a, b = simulate(plant, base, base, seed=1), simulate(plant, base, base, seed=1)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, simulate(plant, base, base, seed=2))
