"""Linear stand-in of the seat for example recordings (until recordings of the rig twin exist).

seat_pan = P(s) base_accel + S(s) u + sensor noise, with the thesis's simulation plants
(thesis 7.6 and 7.8): P(s) = 75^2 / (s^2 + 2 0.35 75 s + 75^2) (base to seat pan) and
S(s) = 1.2 157^2 / (s^2 + 2 0.2 157 s + 157^2) (actuator command u to seat pan), simulated by
scipy.signal.lsim with a zero-order hold at 1 kHz; white sensor noise of r.m.s.
``NOISE_FRACTION`` times the r.m.s. of the clean output.

Regenerate the shipped files: ``python -m sysid.standin --out datasets/recordings --seed 0``.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy import signal

from sysid import excitation
from sysid.timeseries import write_recording

FS_HZ = 1000.0
NOISE_FRACTION = 10 ** (-30 / 20)
PRIMARY = ([75.0**2], [1.0, 2 * 0.35 * 75.0, 75.0**2])
SECONDARY = ([1.2 * 157.0**2], [1.0, 2 * 0.2 * 157.0, 157.0**2])


def seat_response(base_accel: np.ndarray, u: np.ndarray, fs_hz: float, seed: int) -> np.ndarray:
    """Seat-pan acceleration of the stand-in (m/s^2) with 30 dB SNR sensor noise.

    seat_pan = P(s) base_accel + S(s) u (module docstring) plus white noise of r.m.s.
    ``NOISE_FRACTION`` times that of the clean output.

    Parameters
    ----------
    base_accel : np.ndarray
        (n,) base acceleration in m/s^2.
    u : np.ndarray
        (n,) actuator command (dimensionless), same length.
    fs_hz : float
        Sampling rate in Hz.
    seed : int
        Seed of the sensor noise.

    Returns
    -------
    np.ndarray
        (n,) seat-pan acceleration in m/s^2.
    """
    t = np.arange(base_accel.size) / fs_hz
    y = np.zeros_like(t)
    for (num, den), x in ((PRIMARY, base_accel), (SECONDARY, u)):
        if np.any(x):
            y += signal.lsim(signal.lti(num, den), x, t, interp=False)[1]
    noise = np.random.default_rng(seed).normal(size=t.size)
    return y + NOISE_FRACTION * np.std(y) * noise


def make_recordings(out_dir: str, seed: int = 0) -> list[str]:
    """Write the three example recordings into ``out_dir``; return their paths.

    A 20 s white command, a 20 s excitation C and a 24 s excitation A (2-12 Hz), each with the
    stand-in's seat-pan response, sampled at :data:`FS_HZ`.

    Parameters
    ----------
    out_dir : str
        The folder to write into.
    seed : int, optional
        Seed of the excitations and sensor noise.

    Returns
    -------
    list of str
        The paths of the written CSV recordings.
    """
    paths = []
    white = excitation.white_noise(1.0, 20.0, FS_HZ, seed=seed).channels["u"]
    seat = seat_response(np.zeros_like(white), white, FS_HZ, seed + 1)
    paths.append(f"{out_dir}/standin-white-u-20s.csv")
    write_recording(paths[-1], FS_HZ, {"u": white, "seat_pan": seat},
                    {"u": "1", "seat_pan": "m/s^2"})
    c = excitation.excitation_c(5.5, 0.5, 20.0, 20.0, FS_HZ, seed=seed)
    base = c.channels["base_accel"]
    paths.append(f"{out_dir}/standin-excitation-c-20s.csv")
    seat = seat_response(base, 0 * base, FS_HZ, seed + 2)
    write_recording(paths[-1], FS_HZ, {"base_accel": base, "seat_pan": seat},
                    {"base_accel": "m/s^2", "seat_pan": "m/s^2"})
    a = excitation.excitation_a(1.0, [2.0, 4.0, 6.0, 8.0, 10.0, 12.0], 4.0, FS_HZ)
    base = a.channels["base_accel"]
    paths.append(f"{out_dir}/standin-excitation-a-24s.csv")
    write_recording(paths[-1], FS_HZ,
                    {"base_accel": base, "frequency_hz": a.channels["frequency_hz"],
                     "seat_pan": seat_response(base, 0 * base, FS_HZ, seed + 3)},
                    {"base_accel": "m/s^2", "frequency_hz": "Hz", "seat_pan": "m/s^2"})
    return paths


def main() -> None:
    """Command line: write the example recordings."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="datasets/recordings")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    for path in make_recordings(args.out, args.seed):
        print(path)


if __name__ == "__main__":
    main()
