"""A linear MIMO FIR plant for the multichannel controller tests (code 0, array kernel).

errors(n+1) = sum_k S[:, :, k] u(n+1-k) + sum_k P[:, :, k] b(n+1-k) + white noise, for k >= 1
(a tap 0 would act within the sample the command is computed in: the taps given should start
with zeros). ``two_by_two`` builds the front/rear seat-pan case of the tests: two actuators, two
error sensors, base heave and pitch, with a pitch mode that equal commands cannot cancel.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.signal

from design.closed_loop import run_closed_loop
from design.controllers import design_controller
from design.export import load_controller
from design.noise import gaussian_pair
from design.plants.base import Plant, noise_seed_words
from seatbase.errors import InputError
from seatbase.kernel_cache import cached_kernel
from sysid.mimo import MimoPath

FS = 1000.0
TONES = (6.0, 12.0, 18.0)  # the tones of three_tone_base (Hz)
# pparams: [0] n_err, [1] n_cmd, [2] n_base, [3] L, [4] noise rms, then S, P taps (n_x * L each)
# pstate: [0] ring position, [1:3] noise generator, then the command ring, the base ring


@cached_kernel()
def mimo_fir_kernel(pstate, pparams, base, commands, outputs_out):
    n_err = int(pparams[0])
    n_cmd = int(pparams[1])
    n_base = int(pparams[2])
    n_taps = int(pparams[3])
    pos = int(pstate[0])
    c_ring = 3
    b_ring = 3 + n_cmd * n_taps
    for j in range(n_cmd):
        pstate[c_ring + j * n_taps + pos % n_taps] = commands[j]
    for j in range(n_base):
        pstate[b_ring + j * n_taps + pos % n_taps] = base[j]
    s0 = 5
    p0 = 5 + n_err * n_cmd * n_taps
    for i in range(n_err):
        y = 0.0
        for k in range(1, n_taps):
            slot = (pos + 1 - k) % n_taps
            for j in range(n_cmd):
                y += pparams[s0 + (i * n_cmd + j) * n_taps + k] * pstate[c_ring + j * n_taps + slot]
            for j in range(n_base):
                y += pparams[p0 + (i * n_base + j) * n_taps + k] * pstate[b_ring + j * n_taps
                                                                           + slot]
        if pparams[4] > 0.0:
            g, _ = gaussian_pair(pstate, 1)
            y += pparams[4] * g
        outputs_out[i] = y
    pstate[0] = float(pos + 1)


def mimo_fir_plant(s_taps, p_taps, noise_rms=0.0, command_limit=1e3, fs_hz=FS) -> Plant:
    """A :class:`Plant` (code 0) from S (n_err, n_cmd, L) and P (n_err, n_base, L)."""
    s = np.asarray(s_taps, dtype=float)
    p = np.asarray(p_taps, dtype=float)
    n_err, n_cmd, n_taps = s.shape
    n_base = p.shape[1]
    params = np.concatenate([[n_err, n_cmd, n_base, n_taps, noise_rms], s.ravel(), p.ravel()])
    state = np.zeros(3 + (n_cmd + n_base) * n_taps)
    state[1:3] = noise_seed_words(0)
    return Plant(name="mimo-fir", code=0, fs_hz=fs_hz,
                 sensor_names=tuple(f"error_{i}" for i in range(n_err)), command_unit="N",
                 command_limit=command_limit, kernel=mimo_fir_kernel, params=params,
                 initial_state=state, identification_command_rms=1.0,
                 sensor_noise_rms=noise_rms, noise_state_index=1,
                 command_names=tuple(f"actuator_{j}" for j in range(n_cmd)),
                 base_names=tuple(f"base_{j}" for j in range(n_base)))


def _resonance(frequency_hz, damping, n_taps, delay=1):
    num, den = [(2 * np.pi * frequency_hz) ** 2], [1, 2 * damping * 2 * np.pi * frequency_hz,
                                                   (2 * np.pi * frequency_hz) ** 2]
    b, a, _ = scipy.signal.cont2discrete((num, den), 1 / FS, "zoh")
    impulse = np.zeros(n_taps - delay)
    impulse[0] = 1.0
    return np.r_[np.zeros(delay), scipy.signal.lfilter(np.ravel(b), a, impulse)]


def two_by_two(n_taps=64):
    """(S, P) MimoPaths of the front/rear test seat: S = 0.5 (1 / 0.4 cross) x a 25 Hz
    resonance (cross paths one sample later), P: heave drives both sensors alike, pitch drives
    them in opposition (front +, rear -), each through a 12 Hz resonance."""
    h = _resonance(25.0, 0.35, n_taps)
    h_late = np.r_[0.0, h[:-1]]
    s = 0.5 * np.array([[h, 0.4 * h_late], [0.4 * h_late, 0.9 * h]])
    g = _resonance(12.0, 0.4, n_taps)
    p = np.array([[g, 0.6 * g], [g, -0.6 * g]])
    names = ("front", "rear")
    return (MimoPath(FS, ("actuator_front", "actuator_rear"), names, s),
            MimoPath(FS, ("heave", "pitch"), names, p))


def tone_amplitude(x, frequency_hz, fs_hz=FS):
    """Amplitude of the component of x at frequency_hz (whole periods: least squares)."""
    t = np.arange(x.size) / fs_hz
    basis = np.column_stack([np.sin(2 * np.pi * frequency_hz * t),
                             np.cos(2 * np.pi * frequency_hz * t)])
    coef, *_ = np.linalg.lstsq(basis, x, rcond=None)
    return float(np.hypot(*coef))


def three_tone_base(n):
    """Base (n, 2) of the 2x2 seat: heave and pitch at 6, 12 and 18 Hz (``TONES``)."""
    t = np.arange(n) / FS
    heave = (np.sin(2 * np.pi * 6 * t) + 0.5 * np.sin(2 * np.pi * 12 * t + 0.3)
             + 0.3 * np.sin(2 * np.pi * 18 * t))
    pitch = (0.8 * np.sin(2 * np.pi * 6 * t + 1.0) + 0.4 * np.sin(2 * np.pi * 12 * t - 0.5)
             + 0.2 * np.sin(2 * np.pi * 18 * t + 2.0))
    return np.column_stack([heave, pitch])


def random_base(n, seed=3):
    """Base (n, 2) of the 2x2 seat: band-limited (3-30 Hz) random heave and a weaker,
    independent pitch, scaled to unit r.m.s. overall."""
    rng = np.random.default_rng(seed)
    b, a = scipy.signal.butter(2, [3.0, 30.0], "bandpass", fs=FS)
    base = np.column_stack([scipy.signal.lfilter(b, a, rng.standard_normal(n)),
                            0.7 * scipy.signal.lfilter(b, a, rng.standard_normal(n))])
    return base / base.std()


def run_on_base(controller, plant, base, on=0, errors=(0, 1)):
    """(errors, commands) of ``controller`` on ``plant`` driven by ``base`` (no reference, no
    frequency track), switched on at sample ``on``."""
    n = base.shape[0]
    return run_closed_loop(controller, plant, plant.new_state(0), base, np.full(n, np.nan),
                           np.zeros((n, 0)), list(errors), on)[:2]


def seat_case(kind, n):
    """(S, P, plant, base, uncontrolled errors) of the 2x2 seat with 1e-3 output noise driven
    by ``three_tone_base(n)``; the errors uncontrolled: a ``kind`` controller designed for
    ``TONES`` and never switched on."""
    s, p = two_by_two()
    plant = mimo_fir_plant(s.taps, p.taps, noise_rms=1e-3)
    base = three_tone_base(n)
    off = design_controller(kind, s, frequencies_hz=TONES)
    uncontrolled, _ = run_on_base(off, plant, base, on=n + 1)
    return s, p, plant, base, uncontrolled


def refused_file(tmp_path, document, match):
    """The one-line InputError message of loading ``document`` as a CONTROLLER.json."""
    path = tmp_path / "BAD.json"
    path.write_text(json.dumps(document))
    with pytest.raises(InputError, match=match) as caught:
        load_controller(path)
    assert "\n" not in str(caught.value)
    return str(caught.value)
