"""Road input per ISO 8608: the displacement PSD of a road class, a profile at a speed, and the
cab-floor acceleration a quarter-car vehicle model puts under the seat (heave), or a half-car
model (heave and pitch at the seat's position).

Road (ISO 8608:1995, waviness w = 2): Gd(n) = Gd(n0) (n / n0)^-2, n in cycles/m, n0 = 0.1
cycles/m, Gd in m^3 (m^2 per cycle/m), with Gd(n0) the geometric mean of the class:
A 16e-6, B 64e-6, C 256e-6, D 1024e-6, E 4096e-6, F 16384e-6, G 65536e-6, H 262144e-6 (each
class a factor 4 above the one before). The PSD is applied over the standard's band of spatial
frequencies ``BAND_CYCLES_PER_M`` = 0.011-2.83 cycles/m (wavelengths 90 m to 0.35 m), zero
outside it.

Profile (the sum of cosines with random phases): for a run of duration T at speed v the
profile is sum_k A_k cos(2 pi n_k x + phi_k) on the grid n_k = k / (v T), k = 1, 2, ..., with
A_k = sqrt(2 Gd(n_k) dn), dn = 1 / (v T), and phi_k uniform in [0, 2 pi) from the seed (numpy
``default_rng``). Sampled in time at fs (x = v t) the sum is an inverse real FFT, so it is
exact and periodic in T; its one-sided PSD over the band is Gd(n) (tested with Welch).

Vehicle (what the seat's base sees): a quarter-car, sprung mass ms on a suspension (ks, cs)
over an unsprung mass mu on a tyre kt, driven by the profile under the tyre; the cab floor is
the sprung mass (the cab taken as rigid on the chassis: no cab suspension). Transfer function
from road displacement to sprung-mass acceleration:

    a_s / z_r = s^2 kt (cs s + ks) / ((ms s^2 + cs s + ks)(mu s^2 + cs s + ks + kt)
                                      - (cs s + ks)^2)

The floor acceleration is each cosine of the profile through this transfer function (its
steady state, exact for the periodic profile). ``HEAVY_TRUCK`` holds the ASSUMED parameters:
the thesis names broadband road vibration of commercial vehicles such as heavy-duty trucks as
the future work this input serves (thesis 9.2, and the Bose Ride truck seat of 2.2), but gives
no vehicle data. The values are a quarter of a loaded two-axle truck, chosen to put the body
bounce at 1.6 Hz and the axle hop at 11.5 Hz with a suspension damping ratio of about 0.25
(heavy trucks: bounce 1.5-3 Hz, axle hop 8-15 Hz); they are not taken from a measured vehicle.

Half-car (pitch plane, :class:`HalfCar`): one side of the truck, a rigid body (sprung mass m,
pitch inertia J about its centre of gravity) on a front and a rear suspension (k, c) at x = a
and x = -b (forward positive, from the centre of gravity; wheelbase a + b), each over an
unsprung mass on a tyre. Both wheels run on the same profile, the rear one ``(a + b) / v``
later (exact on the periodic profile: each line delayed by its phase). Coordinates as the
``rig-twin-pitch`` plant's: heave z upward, pitch theta nose-up, a point at x moves by
z + x theta. The cab floor under the seat (cab rigid on the chassis) is at ``seat_x_m``: its
heave acceleration z'' + x_seat theta'' (m/s^2) and the pitch acceleration theta'' (rad/s^2).
The model's state space (8 states: z, theta, both axles and their velocities) is
:meth:`HalfCar.state_space`, a ``scipy.signal.StateSpace`` from the two road inputs; each line
of the profile goes through its frequency response (steady state, as for the quarter-car).
``HEAVY_TRUCK_HALF`` holds the ASSUMED values: each axle-side is ``HEAVY_TRUCK`` (4500 kg of
body per wheel, the same suspension, axle and tyre), so that with both wheels on the same input
the centre of gravity moves exactly as the quarter-car's sprung mass (tested); a wheelbase of
4.0 m (two-axle trucks: 3.5-5 m) with the centre of gravity at its middle (the quarter-car's
equal corner loads); a pitch radius of gyration of 0.4 wheelbase, J = m (1.6 m)^2, which puts
the body pitch at 2.0 Hz, above the bounce (trucks: pitch 1.5-3 Hz); the seat 0.5 m behind the
front axle (between a cab-over driver, seated over the axle, and a bonneted one, about 1 m
behind it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.signal

from seatbase.errors import InputError

N0_CYCLES_PER_M = 0.1
ROAD_CLASSES = {c: 16e-6 * 4.0**i for i, c in enumerate("ABCDEFGH")}   # Gd(n0), m^3
BAND_CYCLES_PER_M = (0.011, 2.83)


@dataclass(frozen=True)
class QuarterCar:
    """Quarter-car parameters (SI): masses (kg), stiffnesses (N/m), damping (N s/m)."""

    name: str
    sprung_mass_kg: float
    unsprung_mass_kg: float
    suspension_stiffness_n_m: float
    suspension_damping_n_s_m: float
    tyre_stiffness_n_m: float

    def floor_response(self, frequency_hz) -> np.ndarray:
        """Complex a_s / z_r (m/s^2 per m of road) at ``frequency_hz``.

        The transfer function of the module docstring at s = j 2 pi f.

        Parameters
        ----------
        frequency_hz : array_like
            Temporal frequencies in Hz.

        Returns
        -------
        np.ndarray
            Complex response, the shape of ``frequency_hz``.
        """
        s = 2j * np.pi * np.asarray(frequency_hz, dtype=float)
        ms, mu = self.sprung_mass_kg, self.unsprung_mass_kg
        ks, cs, kt = (self.suspension_stiffness_n_m, self.suspension_damping_n_s_m,
                      self.tyre_stiffness_n_m)
        coupling = cs * s + ks
        det = (ms * s**2 + coupling) * (mu * s**2 + coupling + kt) - coupling**2
        return s**2 * kt * coupling / det


# ASSUMED (see the module docstring): body bounce 1.6 Hz, axle hop 11.5 Hz, damping ratio 0.25
HEAVY_TRUCK = QuarterCar("heavy truck (quarter, assumed)", sprung_mass_kg=4500.0,
                         unsprung_mass_kg=500.0, suspension_stiffness_n_m=6.0e5,
                         suspension_damping_n_s_m=2.6e4, tyre_stiffness_n_m=2.0e6)


@dataclass(frozen=True)
class HalfCar:
    """Half-car (pitch plane) parameters (SI): body mass (kg) and pitch inertia (kg m^2); front
    and rear axle positions (m from the centre of gravity, forward positive: the rear one < 0)
    with their suspension (N/m, N s/m), unsprung mass (kg) and tyre (N/m); the seat's position
    (m, same axis)."""

    name: str
    sprung_mass_kg: float
    pitch_inertia_kg_m2: float
    front_x_m: float
    rear_x_m: float
    suspension_stiffness_n_m: tuple[float, float]    # (front, rear)
    suspension_damping_n_s_m: tuple[float, float]
    unsprung_mass_kg: tuple[float, float]
    tyre_stiffness_n_m: tuple[float, float]
    seat_x_m: float

    @property
    def wheelbase_m(self) -> float:
        """Distance between the axles (m).

        Returns
        -------
        float
            ``front_x_m - rear_x_m``.
        """
        return self.front_x_m - self.rear_x_m

    def state_space(self) -> scipy.signal.StateSpace:
        """The half-car's state-space model from the road under the two tyres to the seat's floor.

        States [z, theta, z_front axle, z_rear axle] and their rates; inputs the road under the
        front and the rear tyre (m); outputs the seat's heave acceleration (m/s^2) and the pitch
        acceleration (rad/s^2).

        Returns
        -------
        scipy.signal.StateSpace
            The continuous 8-state, 2-input, 2-output model.
        """
        mass = np.diag([self.sprung_mass_kg, self.pitch_inertia_kg_m2, *self.unsprung_mass_kg])
        # suspension deflections: z + x theta - z_axle at each axle
        links = np.array([[1.0, self.front_x_m, -1.0, 0.0], [1.0, self.rear_x_m, 0.0, -1.0]])
        stiffness = links.T @ np.diag(self.suspension_stiffness_n_m) @ links
        stiffness[2:, 2:] += np.diag(self.tyre_stiffness_n_m)
        damping = links.T @ np.diag(self.suspension_damping_n_s_m) @ links
        road = np.zeros((4, 2))
        road[2:, :] = np.diag(self.tyre_stiffness_n_m)
        inv = np.linalg.inv(mass)
        a = np.block([[np.zeros((4, 4)), np.eye(4)], [-inv @ stiffness, -inv @ damping]])
        b = np.vstack([np.zeros((4, 2)), inv @ road])
        seat = np.array([[1.0, self.seat_x_m, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
        return scipy.signal.StateSpace(a, b, seat @ a[4:], seat @ b[4:])

    def floor_response(self, frequency_hz) -> np.ndarray:
        """Complex response of the seat's floor to the road under each tyre.

        Parameters
        ----------
        frequency_hz : array_like
            Temporal frequencies in Hz.

        Returns
        -------
        np.ndarray
            (n_f, 2 outputs [heave, pitch], 2 inputs [front, rear]) complex response, m/s^2 and
            rad/s^2 per m of road.
        """
        system = self.state_space()
        w = 2 * np.pi * np.atleast_1d(np.asarray(frequency_hz, dtype=float))
        out = np.empty((w.size, 2, 2), dtype=complex)
        for j in range(2):
            num, den = scipy.signal.ss2tf(system.A, system.B, system.C, system.D, input=j)
            for i in range(2):
                out[:, i, j] = scipy.signal.freqs(num[i], den, worN=w)[1]
        return out


# ASSUMED (see the module docstring): each axle-side the quarter-car HEAVY_TRUCK, wheelbase 4 m,
# centre of gravity at its middle, radius of gyration 1.6 m, seat 0.5 m behind the front axle
HEAVY_TRUCK_HALF = HalfCar(
    "heavy truck (half, assumed)", sprung_mass_kg=2 * HEAVY_TRUCK.sprung_mass_kg,
    pitch_inertia_kg_m2=2 * HEAVY_TRUCK.sprung_mass_kg * 1.6**2, front_x_m=2.0, rear_x_m=-2.0,
    suspension_stiffness_n_m=(HEAVY_TRUCK.suspension_stiffness_n_m,) * 2,
    suspension_damping_n_s_m=(HEAVY_TRUCK.suspension_damping_n_s_m,) * 2,
    unsprung_mass_kg=(HEAVY_TRUCK.unsprung_mass_kg,) * 2,
    tyre_stiffness_n_m=(HEAVY_TRUCK.tyre_stiffness_n_m,) * 2, seat_x_m=1.5)


def check_class(road_class) -> str:
    """The road class letter (A-H); one-line InputError otherwise.

    Parameters
    ----------
    road_class : str
        The class as given by the user.

    Returns
    -------
    str
        ``road_class`` itself.

    Raises
    ------
    InputError
        If it is not one of A-H.
    """
    if road_class not in ROAD_CLASSES:
        raise InputError(f"road.class: must be one of {', '.join(ROAD_CLASSES)}, "
                         f"got {road_class!r}")
    return road_class


def displacement_psd(road_class: str, n_cycles_per_m) -> np.ndarray:
    """Gd(n) (m^3) of ``road_class`` at spatial frequencies ``n_cycles_per_m`` (> 0).

    Gd(n) = Gd(n0) (n / n0)^-2 with n0 = 0.1 cycles/m (no band limit applied here).

    Parameters
    ----------
    road_class : str
        ISO 8608 road class, a letter A-H.
    n_cycles_per_m : array_like
        Spatial frequencies in cycles/m (finite, > 0).

    Returns
    -------
    np.ndarray
        The displacement PSD in m^3, the shape of ``n_cycles_per_m``.

    Raises
    ------
    InputError
        If the class is unknown or a spatial frequency is not finite and positive.
    """
    n = np.asarray(n_cycles_per_m, dtype=float)
    if not np.all(np.isfinite(n)) or np.any(n <= 0):
        raise InputError("n_cycles_per_m: spatial frequencies must be finite and > 0")
    return ROAD_CLASSES[check_class(road_class)] * (n / N0_CYCLES_PER_M) ** -2.0


def _check_run(speed_m_s: float, duration_s: float, fs_hz: float) -> int:
    for name, value in (("speed_m_s", speed_m_s), ("duration_s", duration_s),
                        ("fs_hz", fs_hz)):
        if isinstance(value, bool) or not (math.isfinite(value) and value > 0):
            raise InputError(f"road.{name}: must be finite and > 0, got {value!r}")
    n = round(duration_s * fs_hz)
    if n < 4:
        raise InputError(f"road: {duration_s:g} s at {fs_hz:g} Hz is under four samples")
    return n


def _lines(road_class: str, speed_m_s: float, duration_s: float, fs_hz: float, seed: int):
    """(temporal frequencies f_k in Hz, complex line amplitudes A_k exp(j phi_k), samples)."""
    n = _check_run(speed_m_s, duration_s, fs_hz)
    period_s = n / fs_hz
    f = np.arange(n // 2 + 1) / period_s
    spatial = f / speed_m_s
    dn = 1.0 / (speed_m_s * period_s)
    inside = (spatial >= BAND_CYCLES_PER_M[0]) & (spatial <= BAND_CYCLES_PER_M[1])
    inside[-1] &= n % 2 == 1   # the Nyquist line of an even length has no phase: left out
    amplitude = np.zeros(f.size)
    amplitude[inside] = np.sqrt(2.0 * displacement_psd(road_class, spatial[inside]) * dn)
    phases = np.random.default_rng(int(seed)).uniform(0.0, 2.0 * np.pi, f.size)
    return f, amplitude * np.exp(1j * phases), n


def _synthesise(lines: np.ndarray, n: int) -> np.ndarray:
    """sum_k Re(lines_k exp(j 2 pi k m / n)) at m = 0..n-1, by the inverse real FFT."""
    return np.fft.irfft(lines, n) * (n / 2.0)


def profile(road_class: str, speed_m_s: float, duration_s: float, fs_hz: float,
            seed: int = 0) -> np.ndarray:
    """Road elevation (m) under the tyre at t = k / fs for a run at ``speed_m_s`` (seeded).

    The sum of cosines of the module docstring, periodic in the run's length.

    Parameters
    ----------
    road_class : str
        ISO 8608 road class, a letter A-H.
    speed_m_s : float
        Vehicle speed in m/s (> 0).
    duration_s : float
        Length of the run in s (> 0; at least four samples).
    fs_hz : float
        Sampling rate in Hz (> 0).
    seed : int, optional
        Seed of the random phases (numpy ``default_rng``).

    Returns
    -------
    np.ndarray
        (round(duration_s fs_hz),) elevation in m.

    Raises
    ------
    InputError
        If the class is not A-H, a speed, duration or rate is not finite and positive, or the
        run has fewer than four samples.
    """
    _, lines, n = _lines(road_class, speed_m_s, duration_s, fs_hz, seed)
    return _synthesise(lines, n)


def floor_acceleration(road_class: str, speed_m_s: float, duration_s: float, fs_hz: float,
                       seed: int = 0, vehicle: QuarterCar = HEAVY_TRUCK) -> np.ndarray:
    """Cab-floor (sprung-mass) acceleration (m/s^2) at fs of a quarter-car on the road.

    ``vehicle`` drives the road :func:`profile` of the same arguments (same seed, same
    phases); each line goes through :meth:`QuarterCar.floor_response` (steady state).

    Parameters
    ----------
    road_class : str
        ISO 8608 road class, a letter A-H.
    speed_m_s : float
        Vehicle speed in m/s (> 0).
    duration_s : float
        Length of the run in s (> 0; at least four samples).
    fs_hz : float
        Sampling rate in Hz (> 0).
    seed : int, optional
        Seed of the random phases (numpy ``default_rng``).
    vehicle : QuarterCar, optional
        The vehicle (default the assumed :data:`HEAVY_TRUCK`).

    Returns
    -------
    np.ndarray
        (round(duration_s fs_hz),) floor acceleration in m/s^2.

    Raises
    ------
    InputError
        If the class is not A-H, a speed, duration or rate is not finite and positive, or the
        run has fewer than four samples.
    """
    f, lines, n = _lines(road_class, speed_m_s, duration_s, fs_hz, seed)
    return _synthesise(lines * vehicle.floor_response(f), n)


def floor_motion(road_class: str, speed_m_s: float, duration_s: float, fs_hz: float,
                 seed: int = 0, vehicle: HalfCar = HEAVY_TRUCK_HALF) -> np.ndarray:
    """(n, 2) cab-floor motion at the seat of the half-car ``vehicle``.

    On the road :func:`profile` of the same arguments (same seed, same phases) under its front
    tyre, the rear tyre on it ``wheelbase / speed`` later.

    Parameters
    ----------
    road_class : str
        ISO 8608 road class, a letter A-H.
    speed_m_s : float
        Vehicle speed in m/s (> 0).
    duration_s : float
        Length of the run in s (> 0; at least four samples).
    fs_hz : float
        Sampling rate in Hz (> 0).
    seed : int, optional
        Seed of the random phases (numpy ``default_rng``).
    vehicle : HalfCar, optional
        The vehicle (default the assumed :data:`HEAVY_TRUCK_HALF`).

    Returns
    -------
    np.ndarray
        (n, 2): column 0 the heave acceleration (m/s^2), column 1 the pitch acceleration
        (rad/s^2, nose-up positive).

    Raises
    ------
    InputError
        If the class is not A-H, a speed, duration or rate is not finite and positive, or the
        run has fewer than four samples.
    """
    f, lines, n = _lines(road_class, speed_m_s, duration_s, fs_hz, seed)
    response = vehicle.floor_response(f)
    rear = lines * np.exp(-2j * np.pi * f * vehicle.wheelbase_m / speed_m_s)
    return np.column_stack([_synthesise(response[:, i, 0] * lines + response[:, i, 1] * rear, n)
                            for i in range(2)])
