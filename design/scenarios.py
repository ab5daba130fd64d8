"""Benchmark scenarios: the base excitation, the targets, the error sensor and the timing of a run.

A scenario is a TOML file (``SCENARIO.toml``); the shipped suite is ``datasets/scenarios/*.toml``
(their thesis sections in ``datasets/README.md``), named by their file names. Keys:

- ``description`` (required), ``plant`` (a registered plant, default ``rig-twin``) and
  ``[plant_options]`` (its builder's options);
- the base motion, one of: ``[[segments]]`` of tones (``start_s``, ``frequencies_hz``,
  ``amplitudes``; each segment scaled to ``peak_g`` or ``peak_m_s2`` when given), a band-limited
  random base ``broadband = {band_hz = [f1, f2], rms_m_s2 = ...}`` with ``targets_hz``, or a
  recorded base ``base = {file = "flight.csv", channel = "base_accel"}`` (a recording in the
  sysid formats, path relative to the TOML file, in m/s^2, at the plant's rate) with
  ``targets_hz``, or ``harmonics`` of a tracked fundamental (``fundamental_hz``, or
  ``fundamental_channel`` of the recording in Hz);
- ``[[disturbances]]`` added to the base and not targets (``frequency_hz``, ``amplitude_g`` or
  ``amplitude_m_s2``);
- base pitch for a multichannel plant (base in heave and pitch, e.g. ``rig-twin-pitch``): a
  segment's ``pitch_amplitudes_rad_s2`` (one per tone, rad/s^2, never scaled by ``peak_*``)
  and ``pitch_phase_deg`` (one per tone, default 0: the pitch tone's phase lead over the heave
  tone of the same frequency, whose phase comes from the seed); segments without them have no
  pitch. Not with ``harmonics``;
- ``error_sensors`` (a multichannel plant's error sensors, e.g. ``["seat_pan_front",
  "seat_pan_rear"]``; default none);
- a road instead of tones: ``[road]`` with ``class`` (ISO 8608, A-H) and ``speed_m_s``, and
  ``targets_hz``: the base is the cab-floor acceleration of :mod:`design.road` (its quarter-car
  truck on a profile of that class at that speed, seeded), a random base like ``broadband``;
  with ``vehicle = "half-car"`` (default ``"quarter-car"``) the floor at the seat of its
  half-car truck, heave and pitch (the base pitch, for a multichannel plant), on the same
  profile;
- ``error_sensor`` (default ``error``), ``switch_on_s``, ``duration_s``, ``evaluate_s`` (the
  steady window at the end of each segment), ``secondary_taps`` (FIR length of the benchmark's
  identification).

Unknown keys are errors. ``base_signal(scenario, seed, fs_hz)`` builds the base acceleration,
the measured fundamental track and the segment bounds (and the base pitch, when the scenario has
one); ``base_signal_multichannel`` the (n, 2) [heave, pitch] base of a multichannel plant. Tone
phases and broadband noise come from ``seed`` (numpy ``default_rng``; the pitch draws nothing),
so a run is a pure function of its inputs.
"""

from __future__ import annotations

import functools
import itertools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.signal

from seatbase.errors import InputError
from seatbase.files import read_text
from seatbase.shipped import datasets_dir
from seatbase.units import GRAVITY_M_S2

TOP_KEYS = {"description", "plant", "plant_options", "segments", "error_sensor", "switch_on_s",
            "duration_s", "evaluate_s", "secondary_taps", "peak_g", "peak_m_s2", "harmonics",
            "fundamental_hz", "fundamental_channel", "targets_hz", "broadband", "base",
            "disturbances", "error_sensors", "road"}

ROAD_VEHICLES = ("quarter-car", "half-car")


@dataclass(frozen=True)
class Segment:
    """A stretch of the run: its start, its tones (Hz) and their relative amplitudes."""

    start_s: float
    frequencies_hz: tuple[float, ...]
    amplitudes: tuple[float, ...]
    pitch_amplitudes_rad_s2: tuple[float, ...] = ()   # () : no base pitch
    pitch_phase_deg: tuple[float, ...] = ()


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
    peak_m_s2: float | None = None          # scale each segment to this peak, else as given
    disturbances: tuple[tuple[float, float], ...] = ()   # (frequency_hz, amplitude m/s^2)
    broadband_band_hz: tuple[float, float] | None = None
    broadband_rms_m_s2: float = 0.0
    harmonics: tuple[float, ...] | None = None   # targets: harmonics of a measured fundamental
    evaluate_s: float = 10.0                  # steady window at the end of each segment
    secondary_taps: int = 128
    recorded_base: tuple[str, str] | None = None    # (recording file, channel)
    fundamental_channel: str | None = None   # the recording's fundamental (Hz), harmonics mode
    error_sensors: tuple[str, ...] = ()      # a multichannel plant's error sensors
    road: tuple[str, float] | None = None    # (ISO 8608 class, speed m/s): design.road's floor
    road_vehicle: str = "quarter-car"        # or "half-car": heave and pitch at the seat

    @property
    def random_base(self) -> bool:
        """True for a random base (band-limited noise or a road): attenuation by spectra."""
        return self.broadband_band_hz is not None or self.road is not None

    @property
    def targets_per_segment(self) -> list[tuple[float, ...]]:
        """Target frequencies of each segment."""
        return [s.frequencies_hz for s in self.segments]


# ----------------------------------------------------------------------------- reading
def _number(value, where: str, *, positive=False, nonneg=False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{where}: expected a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number) or (positive and number <= 0) or (nonneg and number < 0):
        kind = "> 0" if positive else (">= 0" if nonneg else "finite")
        raise InputError(f"{where}: must be {kind}, got {value!r}")
    return number


def _numbers(value, where: str, **kwargs) -> tuple[float, ...]:
    if not isinstance(value, list) or not value:
        raise InputError(f"{where}: expected a non-empty list of numbers")
    return tuple(_number(v, f"{where}[{i}]", **kwargs) for i, v in enumerate(value))


def _table(value, where: str, known: set[str], required: set[str]) -> dict:
    if not isinstance(value, dict):
        raise InputError(f"{where}: expected a table")
    unknown = sorted(set(value) - known)
    if unknown:
        raise InputError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(sorted(known))})")
    missing = sorted(required - set(value))
    if missing:
        raise InputError(f"{where}: key {missing[0]!r} is missing")
    return value


def _segments(raw: dict, where: str) -> tuple[Segment, ...]:
    out = []
    for i, item in enumerate(raw.get("segments") or []):
        w = f"{where}: segments[{i}]"
        seg = _table(item, w, {"start_s", "frequencies_hz", "amplitudes",
                               "pitch_amplitudes_rad_s2", "pitch_phase_deg"},
                     {"start_s", "frequencies_hz"})
        freqs = _numbers(seg["frequencies_hz"], f"{w}.frequencies_hz", positive=True)
        amps = (_numbers(seg["amplitudes"], f"{w}.amplitudes", nonneg=True)
                if "amplitudes" in seg else (1.0,) * len(freqs))
        if len(amps) != len(freqs):
            raise InputError(f"{w}: amplitudes and frequencies_hz differ in length")
        out.append(Segment(_number(seg["start_s"], f"{w}.start_s", nonneg=True), freqs, amps,
                           *_pitch(seg, w, len(freqs))))
    if any(b.start_s <= a.start_s for a, b in itertools.pairwise(out)):
        raise InputError(f"{where}: segments must start at increasing times")
    if out and out[0].start_s != 0.0:
        raise InputError(f"{where}: the first segment must start at 0 s")
    return tuple(out)


def _pitch(seg: dict, where: str, n_tones: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """A segment's (pitch amplitudes rad/s^2, pitch phases deg), () for none."""
    if "pitch_amplitudes_rad_s2" not in seg:
        if "pitch_phase_deg" in seg:
            raise InputError(f"{where}: pitch_phase_deg: needs pitch_amplitudes_rad_s2")
        return (), ()
    amps = _numbers(seg["pitch_amplitudes_rad_s2"], f"{where}.pitch_amplitudes_rad_s2",
                    nonneg=True)
    phases = (_numbers(seg["pitch_phase_deg"], f"{where}.pitch_phase_deg")
              if "pitch_phase_deg" in seg else (0.0,) * n_tones)
    if not len(amps) == len(phases) == n_tones:
        raise InputError(f"{where}: pitch_amplitudes_rad_s2 and pitch_phase_deg need one value "
                         "per tone of frequencies_hz")
    return amps, phases


def _disturbances(raw: dict, where: str) -> tuple[tuple[float, float], ...]:
    out = []
    for i, item in enumerate(raw.get("disturbances") or []):
        w = f"{where}: disturbances[{i}]"
        d = _table(item, w, {"frequency_hz", "amplitude_g", "amplitude_m_s2"}, {"frequency_hz"})
        if ("amplitude_g" in d) == ("amplitude_m_s2" in d):
            raise InputError(f"{w}: give one of amplitude_g, amplitude_m_s2")
        amplitude = (_number(d["amplitude_g"], f"{w}.amplitude_g", nonneg=True) * GRAVITY_M_S2
                     if "amplitude_g" in d
                     else _number(d["amplitude_m_s2"], f"{w}.amplitude_m_s2", nonneg=True))
        out.append((_number(d["frequency_hz"], f"{w}.frequency_hz", positive=True), amplitude))
    return tuple(out)


def _base_motion(raw: dict, where: str, folder: Path) -> dict:
    """The fields of the base motion: tones, broadband or a recorded base (exactly one)."""
    kinds = [k for k in ("segments", "broadband", "base", "road") if k in raw]
    if len(kinds) != 1:
        raise InputError(f"{where}: give exactly one of segments, broadband, base, road")
    fields: dict = {}
    if kinds[0] == "segments":
        fields["segments"] = _segments(raw, where)
        if "targets_hz" in raw:
            raise InputError(f"{where}: targets_hz: the segments' tones are the targets")
    else:
        if "targets_hz" not in raw:
            raise InputError(f"{where}: targets_hz: is missing (frequencies to report)")
        targets = _numbers(raw["targets_hz"], f"{where}: targets_hz", positive=True)
        fields["segments"] = (Segment(0.0, targets, (0.0,) * len(targets)),)
    if kinds[0] == "broadband":
        bb = _table(raw["broadband"], f"{where}: broadband", {"band_hz", "rms_m_s2"},
                    {"band_hz", "rms_m_s2"})
        band = _numbers(bb["band_hz"], f"{where}: broadband.band_hz", positive=True)
        if len(band) != 2 or band[0] >= band[1]:
            raise InputError(f"{where}: broadband.band_hz: expected [low, high] with low < high")
        fields["broadband_band_hz"] = band
        fields["broadband_rms_m_s2"] = _number(bb["rms_m_s2"], f"{where}: broadband.rms_m_s2",
                                               positive=True)
    if kinds[0] == "base":
        base = _table(raw["base"], f"{where}: base", {"file", "channel"}, {"file", "channel"})
        path = (folder / str(base["file"])).resolve()
        if not path.is_file():
            raise InputError(f"{where}: base.file: {path} not found")
        fields["recorded_base"] = (str(path), str(base["channel"]))
    if kinds[0] == "road":
        from design.road import check_class

        table = _table(raw["road"], f"{where}: road", {"class", "speed_m_s", "vehicle"},
                       {"class", "speed_m_s"})
        fields["road"] = (check_class(table["class"]),
                          _number(table["speed_m_s"], f"{where}: road.speed_m_s", positive=True))
        vehicle = table.get("vehicle", "quarter-car")
        if vehicle not in ROAD_VEHICLES:
            raise InputError(f"{where}: road.vehicle: must be one of {', '.join(ROAD_VEHICLES)}"
                             f", got {vehicle!r}")
        fields["road_vehicle"] = vehicle
    return fields


def _harmonics(raw: dict, where: str, fields: dict) -> dict:
    out: dict = {}
    if "harmonics" not in raw:
        for key in ("fundamental_hz", "fundamental_channel"):
            if key in raw:
                raise InputError(f"{where}: {key}: only with harmonics")
        return out
    out["harmonics"] = _numbers(raw["harmonics"], f"{where}: harmonics", positive=True)
    if any(s.pitch_amplitudes_rad_s2 for s in fields["segments"]):
        raise InputError(f"{where}: harmonics: base pitch needs explicit frequencies_hz")
    if "fundamental_channel" in raw:
        if "recorded_base" not in fields:
            raise InputError(f"{where}: fundamental_channel: needs a recorded base")
        out["fundamental_channel"] = str(raw["fundamental_channel"])
    elif "fundamental_hz" in raw:
        f0 = _number(raw["fundamental_hz"], f"{where}: fundamental_hz", positive=True)
        out["segments"] = tuple(Segment(s.start_s, tuple(h * f0 for h in out["harmonics"]),
                                        s.amplitudes if len(s.amplitudes) == len(out["harmonics"])
                                        else (1.0,) * len(out["harmonics"]))
                                for s in fields["segments"])
    return out


def parse_scenario(raw: dict, name: str, where: str, folder: Path) -> Scenario:
    """A :class:`Scenario` from a parsed SCENARIO.toml (``where`` names it in errors)."""
    _table(raw, where, TOP_KEYS, {"description"})
    fields = _base_motion(raw, where, folder)
    fields.update(_harmonics(raw, where, fields))
    if "peak_g" in raw and "peak_m_s2" in raw:
        raise InputError(f"{where}: give one of peak_g, peak_m_s2")
    if "peak_g" in raw:
        peak_g = _number(raw["peak_g"], f"{where}: peak_g", positive=True)
        fields["peak_m_s2"] = peak_g * GRAVITY_M_S2
    elif "peak_m_s2" in raw:
        fields["peak_m_s2"] = _number(raw["peak_m_s2"], f"{where}: peak_m_s2", positive=True)
    options = raw.get("plant_options") or {}
    if not isinstance(options, dict):
        raise InputError(f"{where}: plant_options: expected a table")
    sensors = raw.get("error_sensors", [])
    if not isinstance(sensors, list) or not all(isinstance(v, str) and v for v in sensors):
        raise InputError(f"{where}: error_sensors: expected a list of sensor names")
    taps = raw.get("secondary_taps", 128)
    if isinstance(taps, bool) or not isinstance(taps, int) or taps < 2:
        raise InputError(f"{where}: secondary_taps: expected an integer >= 2, got {taps!r}")
    scenario = Scenario(
        name=name, description=str(raw["description"]), plant=str(raw.get("plant", "rig-twin")),
        plant_options={k: tuple(v) if isinstance(v, list) else v for k, v in options.items()},
        error_sensor=str(raw.get("error_sensor", "error")),
        switch_on_s=_number(raw.get("switch_on_s", 5.0), f"{where}: switch_on_s", nonneg=True),
        duration_s=_number(raw.get("duration_s", 30.0), f"{where}: duration_s", positive=True),
        evaluate_s=_number(raw.get("evaluate_s", 10.0), f"{where}: evaluate_s", positive=True),
        secondary_taps=taps, disturbances=_disturbances(raw, where),
        error_sensors=tuple(sensors), **fields)
    if scenario.switch_on_s >= scenario.duration_s:
        raise InputError(f"{where}: switch_on_s must be before the end (duration_s)")
    if scenario.segments[-1].start_s >= scenario.duration_s:
        raise InputError(f"{where}: segments: the last segment starts after the end")
    return scenario


def load_scenario(path: str | Path) -> Scenario:
    """Read a SCENARIO.toml (its name is the file name without ``.toml``)."""
    path = Path(path)
    try:
        raw = tomllib.loads(read_text(path))
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"{path}: not valid TOML ({error})") from None
    return parse_scenario(raw, path.stem, str(path), path.parent)


@functools.cache
def shipped_scenarios() -> dict[str, Scenario]:
    """The shipped suite, ``datasets/scenarios/*.toml``, by name (sorted)."""
    folder = datasets_dir() / "scenarios"
    return {p.stem: load_scenario(p) for p in sorted(folder.glob("*.toml"), key=lambda p: p.stem)}


def get_scenario(name_or_path: str) -> Scenario:
    """A shipped scenario by name, or a SCENARIO.toml file; else a one-line InputError."""
    suite = shipped_scenarios()
    if name_or_path in suite:
        return suite[name_or_path]
    if str(name_or_path).lower().endswith(".toml"):
        return load_scenario(name_or_path)
    raise InputError(f"unknown scenario {name_or_path!r} (known: {', '.join(suite)}, all; "
                     "or a SCENARIO.toml file)")


# ----------------------------------------------------------------------------- signals
@dataclass(frozen=True)
class Excitation:
    """Base acceleration (m/s^2), the measured fundamental (Hz, NaN if none), per sample; the
    base pitch acceleration (rad/s^2) when the scenario has one, else None."""

    base_m_s2: np.ndarray
    fundamental_hz: np.ndarray
    segment_bounds: tuple[tuple[int, int], ...]
    base_pitch_rad_s2: np.ndarray | None = None


def _recorded(scenario: Scenario, n: int, fs_hz: float) -> tuple[np.ndarray, np.ndarray]:
    from sysid.lab_files import read_measurement

    path, channel = scenario.recorded_base
    channels = [channel] + ([scenario.fundamental_channel] if scenario.fundamental_channel
                            else [])
    recording = read_measurement(path, channels)
    if abs(recording.fs_hz - fs_hz) > 1e-9 * fs_hz:
        raise InputError(f"{path}: sampled at {recording.fs_hz:g} Hz, the plant runs at "
                         f"{fs_hz:g} Hz")
    base = recording.channel(channel)
    if base.size < n:
        raise InputError(f"{path}: {base.size / fs_hz:g} s of {channel!r}, the scenario needs "
                         f"{scenario.duration_s:g} s (duration_s)")
    fundamental = np.full(n, np.nan)
    if scenario.fundamental_channel:
        fundamental = np.asarray(recording.channel(scenario.fundamental_channel)[:n], float)
    return np.asarray(base[:n], dtype=float), fundamental


def _road_base(scenario: Scenario, n: int, fs_hz: float, road_seed: int):
    """The road's (heave m/s^2, pitch rad/s^2 or None) floor motion (:mod:`design.road`)."""
    from design.road import floor_acceleration, floor_motion

    road_class, speed = scenario.road
    if scenario.road_vehicle == "half-car":
        motion = floor_motion(road_class, speed, n / fs_hz, fs_hz, road_seed)
        return motion[:, 0].copy(), motion[:, 1].copy()
    return floor_acceleration(road_class, speed, n / fs_hz, fs_hz, road_seed), None


def base_signal(scenario: Scenario, seed: int, fs_hz: float = 1000.0) -> Excitation:
    """Build the scenario's base acceleration for ``seed`` (pure function)."""
    nyquist = 0.5 * fs_hz
    for seg in scenario.segments:
        for f in seg.frequencies_hz:
            if f >= nyquist:
                raise InputError(f"scenario {scenario.name}: {f:g} Hz is at or above the "
                                 f"Nyquist frequency {nyquist:g} Hz")
    rng = np.random.default_rng(int(seed))
    n = round(scenario.duration_s * fs_hz)
    t = np.arange(n) / fs_hz
    base = np.zeros(n)
    pitch = np.zeros(n) if any(s.pitch_amplitudes_rad_s2 for s in scenario.segments) else None
    fundamental = np.full(n, np.nan)
    bounds = []
    starts = [round(s.start_s * fs_hz) for s in scenario.segments] + [n]
    tones = (scenario.broadband_band_hz is None and scenario.recorded_base is None
             and scenario.road is None)
    for seg, lo, hi in zip(scenario.segments, starts[:-1], starts[1:], strict=True):
        bounds.append((lo, hi))
        if not tones:
            continue
        phases = rng.uniform(0, 2 * np.pi, len(seg.frequencies_hz))
        tt = t[lo:hi]
        part = sum(a * np.sin(2 * np.pi * f * tt + p)
                   for f, a, p in zip(seg.frequencies_hz, seg.amplitudes, phases, strict=True))
        if scenario.peak_m_s2 is not None:
            part = part * (scenario.peak_m_s2 / np.max(np.abs(part)))
        base[lo:hi] = part
        if seg.pitch_amplitudes_rad_s2:
            pitch[lo:hi] = sum(a * np.sin(2 * np.pi * f * tt + p + np.radians(d))
                               for f, a, p, d in zip(seg.frequencies_hz,
                                                     seg.pitch_amplitudes_rad_s2, phases,
                                                     seg.pitch_phase_deg, strict=True))
        if scenario.harmonics is not None:
            fundamental[lo:hi] = seg.frequencies_hz[0] / scenario.harmonics[0]
    if scenario.recorded_base is not None:
        base, fundamental = _recorded(scenario, n, fs_hz)
    if scenario.road is not None:
        base, pitch = _road_base(scenario, n, fs_hz, int(rng.integers(2**31)))
    for f, a in scenario.disturbances:
        base += a * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
    if scenario.broadband_band_hz is not None:
        sos = scipy.signal.butter(4, scenario.broadband_band_hz, btype="band", fs=fs_hz,
                                  output="sos")
        noise = scipy.signal.sosfilt(sos, rng.standard_normal(n + 5000))[5000:]
        base += noise * (scenario.broadband_rms_m_s2 / np.std(noise))
    return Excitation(base, fundamental, tuple(bounds), pitch)


def base_signal_multichannel(scenario: Scenario, seed: int, fs_hz: float = 1000.0) -> np.ndarray:
    """The (n, 2) base of a plant moving in heave and pitch: column 0 the heave (m/s^2,
    ``base_signal(...).base_m_s2``), column 1 the pitch (rad/s^2: the segments' pitch tones or
    a half-car road's pitch; zeros without either)."""
    excitation = base_signal(scenario, seed, fs_hz)
    pitch = (np.zeros_like(excitation.base_m_s2) if excitation.base_pitch_rad_s2 is None
             else excitation.base_pitch_rad_s2)
    return np.column_stack([excitation.base_m_s2, pitch])
