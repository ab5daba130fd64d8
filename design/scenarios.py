"""The benchmark's scenario suite (the thesis section of each in its description).

A scenario gives the plant (and its options), the base excitation as tone segments (or a
broadband band), the target frequencies per segment, the error sensor, the switch-on time and
the duration. ``base_signal(scenario, seed)`` builds the base acceleration, the measured
fundamental track and the per-sample target list; the phases of the tones and the broadband
noise come from ``seed`` (numpy ``default_rng``), so a run is a pure function of its inputs.
Rig amplitudes: each segment is scaled so that its peak base acceleration is 0.1 g (thesis
8.2-8.4); the low-frequency disturbances of 8.5 (0.04 g at 0.5 Hz, 0.09 g at 1 Hz) are added
on top and are not targets.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.signal

from fitting.errors import InputError

G = 9.80665
PEAK_RIG_M_S2 = 0.1 * G


@dataclass(frozen=True)
class Segment:
    """A stretch of the run: its start, its tones (Hz) and their relative amplitudes."""

    start_s: float
    frequencies_hz: tuple[float, ...]
    amplitudes: tuple[float, ...]


@dataclass(frozen=True)
class Scenario:
    """One benchmark scenario (see the module docstring)."""

    name: str
    description: str
    plant: str
    plant_options: dict = field(default_factory=dict)
    segments: tuple[Segment, ...] = ()
    error_sensor: str = "error"
    switch_on_s: float = 5.0
    duration_s: float = 30.0
    peak_m_s2: float | None = None          # scale each segment to this peak (rig), else as given
    disturbances: tuple[tuple[float, float], ...] = ()   # (frequency_hz, amplitude m/s^2)
    broadband_band_hz: tuple[float, float] | None = None
    broadband_rms_m_s2: float = 0.0
    harmonics: tuple[int, ...] | None = None   # targets as harmonics of a measured fundamental
    evaluate_s: float = 10.0                  # steady window at the end of each segment
    secondary_taps: int = 128

    @property
    def targets_per_segment(self) -> list[tuple[float, ...]]:
        """Target frequencies of each segment (empty for broadband)."""
        return [s.frequencies_hz for s in self.segments]


def _single(start, freqs, amps):
    return (Segment(start, tuple(float(f) for f in freqs), tuple(float(a) for a in amps)),)


def _switching(freq_sets):
    return tuple(Segment(40.0 * i, tuple(float(f) for f in fs), (1.0,) * len(fs))
                 for i, fs in enumerate(freq_sets))


SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario("sim-single-6hz", "thesis 7.8.1: 6 Hz tone through P(s), thesis-sim",
                 "thesis-sim", segments=_single(0.0, [6.0], [1.0]), switch_on_s=5.0,
                 duration_s=30.0, secondary_taps=256),
        Scenario("sim-harmonics-4-8-12", "thesis 7.8.2: 4/8/12 Hz, amplitudes 0.8/0.6/0.4",
                 "thesis-sim", segments=_single(0.0, [4.0, 8.0, 12.0], [0.8, 0.6, 0.4]),
                 switch_on_s=5.0, duration_s=40.0, secondary_taps=256),
        Scenario("rig-single-6hz-sp1", "thesis 8.2.1: 6 Hz, 0.1 g, error at the seat pan",
                 "rig-twin", segments=_single(0.0, [6.0], [1.0]), error_sensor="seat_pan",
                 switch_on_s=10.0, duration_s=40.0, peak_m_s2=PEAK_RIG_M_S2),
        Scenario("rig-single-6hz-sp2", "thesis 8.2.2: 6 Hz, 0.1 g, error at the shoulder",
                 "rig-twin", segments=_single(0.0, [6.0], [1.0]), error_sensor="shoulder",
                 switch_on_s=10.0, duration_s=40.0, peak_m_s2=PEAK_RIG_M_S2,
                 secondary_taps=256),
        Scenario("rig-harmonics-4-6-8-12", "thesis 8.3: 4/6/8/12 Hz, 0.1 g peak, seat pan",
                 "rig-twin", segments=_single(0.0, [4.0, 6.0, 8.0, 12.0], [1, 1, 1, 1]),
                 error_sensor="seat_pan", switch_on_s=10.0, duration_s=40.0,
                 peak_m_s2=PEAK_RIG_M_S2),
        Scenario("rig-switching-sp1", "thesis 8.4.1: 3/6/9 -> 4/8/12 -> 5/10/15 Hz, 40 s each",
                 "rig-twin", segments=_switching([(3, 6, 9), (4, 8, 12), (5, 10, 15)]),
                 error_sensor="seat_pan", switch_on_s=0.0, duration_s=120.0,
                 peak_m_s2=PEAK_RIG_M_S2, harmonics=(1, 2, 3)),
        Scenario("rig-switching-sp2", "thesis 8.4.2: 4/8/12 -> 5/10/15 -> 6/12/18 Hz, shoulder",
                 "rig-twin", segments=_switching([(4, 8, 12), (5, 10, 15), (6, 12, 18)]),
                 error_sensor="shoulder", switch_on_s=0.0, duration_s=120.0,
                 peak_m_s2=PEAK_RIG_M_S2, harmonics=(1, 2, 3), secondary_taps=256),
        Scenario("rig-lowfreq-0.5hz", "thesis 8.5: 6 Hz 0.1 g plus a 0.04 g 0.5 Hz disturbance",
                 "rig-twin", segments=_single(0.0, [6.0], [1.0]), error_sensor="seat_pan",
                 switch_on_s=10.0, duration_s=40.0, peak_m_s2=PEAK_RIG_M_S2,
                 disturbances=((0.5, 0.04 * G),)),
        Scenario("rig-lowfreq-1hz", "thesis 8.5: 6 Hz 0.1 g plus a 0.09 g 1 Hz disturbance",
                 "rig-twin", segments=_single(0.0, [6.0], [1.0]), error_sensor="seat_pan",
                 switch_on_s=10.0, duration_s=40.0, peak_m_s2=PEAK_RIG_M_S2,
                 disturbances=((1.0, 0.09 * G),)),
        Scenario("rig-mass-change",
                 "6 Hz 0.1 g; occupant 55 -> 85 kg at 30 s (2 s ramp); damper forces +1 %/s",
                 "rig-twin",
                 plant_options={"occupant_mass_kg": 55.0, "mass_change": (30.0, 85.0, 2.0),
                                "damper_drift_per_s": 0.01},
                 segments=(Segment(0.0, (6.0,), (1.0,)), Segment(30.0, (6.0,), (1.0,))),
                 error_sensor="seat_pan", switch_on_s=10.0, duration_s=60.0,
                 peak_m_s2=PEAK_RIG_M_S2),
        Scenario("rig-road", "broadband random base input 0.5-25 Hz, 0.5 m/s^2 r.m.s.",
                 "rig-twin", segments=_single(0.0, [2.0, 4.0, 6.0, 8.0, 12.0, 16.0], [0] * 6),
                 error_sensor="seat_pan", switch_on_s=10.0, duration_s=40.0,
                 broadband_band_hz=(0.5, 25.0), broadband_rms_m_s2=0.5),
    )
}


def get_scenario(name: str) -> Scenario:
    """Look up a scenario by name; unknown names are an InputError listing the suite."""
    if name not in SCENARIOS:
        raise InputError(f"unknown scenario {name!r} (known: {', '.join(SCENARIOS)}, all)")
    return SCENARIOS[name]


@dataclass(frozen=True)
class Excitation:
    """Base acceleration (m/s^2), the measured fundamental (Hz, NaN if none), per sample."""

    base_m_s2: np.ndarray
    fundamental_hz: np.ndarray
    segment_bounds: tuple[tuple[int, int], ...]


def base_signal(scenario: Scenario, seed: int, fs_hz: float = 1000.0) -> Excitation:
    """Build the scenario's base acceleration for ``seed`` (pure function)."""
    rng = np.random.default_rng(int(seed))
    n = round(scenario.duration_s * fs_hz)
    t = np.arange(n) / fs_hz
    base = np.zeros(n)
    fundamental = np.full(n, np.nan)
    bounds = []
    starts = [round(s.start_s * fs_hz) for s in scenario.segments] + [n]
    for seg, lo, hi in zip(scenario.segments, starts[:-1], starts[1:], strict=True):
        bounds.append((lo, hi))
        if scenario.broadband_band_hz is not None:
            continue
        phases = rng.uniform(0, 2 * np.pi, len(seg.frequencies_hz))
        tt = t[lo:hi]
        part = sum(a * np.sin(2 * np.pi * f * tt + p)
                   for f, a, p in zip(seg.frequencies_hz, seg.amplitudes, phases, strict=True))
        if scenario.peak_m_s2 is not None:
            part = part * (scenario.peak_m_s2 / np.max(np.abs(part)))
        base[lo:hi] = part
        if scenario.harmonics is not None:
            fundamental[lo:hi] = seg.frequencies_hz[0] / scenario.harmonics[0]
    for f, a in scenario.disturbances:
        base += a * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
    if scenario.broadband_band_hz is not None:
        sos = scipy.signal.butter(4, scenario.broadband_band_hz, btype="band", fs=fs_hz,
                                  output="sos")
        noise = scipy.signal.sosfilt(sos, rng.standard_normal(n + 5000))[5000:]
        base += noise * (scenario.broadband_rms_m_s2 / np.std(noise))
    return Excitation(base, fundamental, tuple(bounds))
