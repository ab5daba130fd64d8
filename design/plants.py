"""Simulated plants for the controller benchmark: ``thesis-sim`` and ``rig-twin``.

Every plant is a numba kernel ``kernel(pstate, pparams, base_accel_m_s2, command,
outputs_out)`` that advances ONE sample: the base acceleration and the command of sample n are
held over [n, n+1) and ``outputs_out`` receives the sensor values sampled at n+1. A closed loop
reads the sensors, computes the command, then calls the kernel (see :mod:`design.closed_loop`).
All state lives in the flat float64 ``pstate`` (mutated in place), all constants in ``pparams``.

thesis-sim (thesis 7.6, 7.8; seed-notes)
    error = P base + S u with P(s) = 75^2 / (s^2 + 2 0.35 75 s + 75^2) and
    S(s) = 1.2 157^2 / (s^2 + 2 0.2 157 s + 157^2) (rad/s), each sampled at 1 kHz through a
    zero-order hold (``scipy.signal.cont2discrete``). Sensors: [error]; command unit "1".

rig-twin (thesis chapter 5, parameters and sources in ``design/rig_twin.toml``)
    Seat pan (effective mass m_s, displacement r_s relative to the base) on the lever
    suspension: spring k / ratio^2, damper F_unit(v / ratio) / ratio with the Dahl friction +
    viscous damper of the TOML file, end stops at +-30 mm; two actuators in parallel between
    base and seat pan (force demand in N -> one-sample converter delay -> peak-force limit,
    thermal fold-back to the continuous force -> first-order current-loop lag); the occupant
    (an ``fitting.models.MechanicalSystem``, relative coordinates r = z - z_base) sits on the
    pan: M r'' + C r' + K r = c_seat r_s' + k_seat r_s - M 1 a_base, and pushes on it with
    sum(c_seat (r' - r_s') + k_seat (r - r_s)). The linear part is sampled exactly (zero-order
    hold, ``integration_substeps`` steps per sample, 1 by default) with the non-linear force on
    the pan (friction, end stops) evaluated from the state at the start of a step and held.
    The occupant masses are multiplied by a factor that can ramp from one value to another
    during a run (mass change); the damper forces can drift linearly in time. Sensors
    (absolute accelerations, m/s^2): [seat_pan, pelvis (lower torso), shoulder (upper torso),
    head], each through a 2nd-order Butterworth anti-aliasing filter (its 1 kHz bilinear
    equivalent), white noise and quantisation. The noise is Gaussian (polar method on an
    xorshift64* generator kept in ``pstate``, seeded by ``Plant.new_state(seed)``), so a run
    depends on its seed only, not on a global generator.

State and parameter layouts are given by the ``RS_*`` / ``RP_*`` indices below.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numba
import numpy as np
import scipy.signal

from design.noise import next_uniform
from fitting.errors import InputError
from fitting.files import read_json
from fitting.models import MechanicalSystem

FS_HZ = 1000.0
PLANT_NAMES = ("thesis-sim", "rig-twin")
RIG_SENSORS = ("seat_pan", "pelvis", "shoulder", "head")
RIG_TWIN_TOML = Path(__file__).with_name("rig_twin.toml")
GRAVITY_M_S2 = 9.80665

# ---------------------------------------------------------------- thesis-sim layout
# pstate: [0:2] P state, [2:4] S state. pparams: A_P (4, row-major), B_P (2), C_P (2),
# A_S (4), B_S (2), C_S (2).
TS_NSTATE = 4
TS_NPARAMS = 24


@numba.njit(cache=True)
def thesis_sim_kernel(pstate, pparams, base_accel_m_s2, command, outputs_out):
    """Advance thesis-sim one sample; ``outputs_out[0]`` = error at the next sample."""
    p0 = pstate[0]
    p1 = pstate[1]
    s0 = pstate[2]
    s1 = pstate[3]
    pstate[0] = pparams[0] * p0 + pparams[1] * p1 + pparams[4] * base_accel_m_s2
    pstate[1] = pparams[2] * p0 + pparams[3] * p1 + pparams[5] * base_accel_m_s2
    pstate[2] = pparams[8] * s0 + pparams[9] * s1 + pparams[12] * command
    pstate[3] = pparams[10] * s0 + pparams[11] * s1 + pparams[13] * command
    outputs_out[0] = (
        pparams[6] * pstate[0]
        + pparams[7] * pstate[1]
        + pparams[14] * pstate[2]
        + pparams[15] * pstate[3]
    )


def thesis_sim_transfer_functions() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Return the continuous P(s) and S(s) of thesis 7.6/7.8 as (num, den) in rad/s."""
    wp, zp = 75.0, 0.35
    ws, zs = 157.0, 0.2
    return {
        "primary": (np.array([wp**2]), np.array([1.0, 2 * zp * wp, wp**2])),
        "secondary": (np.array([1.2 * ws**2]), np.array([1.0, 2 * zs * ws, ws**2])),
    }


def _zoh_2x2(num: np.ndarray, den: np.ndarray, fs_hz: float) -> np.ndarray:
    a, b, c, d = scipy.signal.tf2ss(num, den)
    ad, bd, cd, dd, _ = scipy.signal.cont2discrete((a, b, c, d), 1.0 / fs_hz, method="zoh")
    if abs(float(dd.ravel()[0])) > 0.0:
        raise ValueError("thesis-sim paths must be strictly proper")
    return np.concatenate([ad.ravel(), bd.ravel(), cd.ravel()])


# ---------------------------------------------------------------- rig-twin layout
# pstate: z = [x (m), a_base, demand, f_nl] (the linear states x, length m = 3 + 2n, followed by
# the inputs u held over the step, so that one sub-step is the dot product of each row of
# [Ad | Bd] with the contiguous z), then w (Dahl friction state, -1..1), theta (thermal
# mean-square force, N^2), then RX_NMISC bookkeeping values, then m scratch values (the new x).
# x = [r_s, v_s, r_1..r_n, v_1..v_n, F]: seat pan displacement relative to the base (m) and
# velocity, the occupant's relative coordinates and velocities, the actuator force (N).
# The linear part (suspension spring and viscous damper, occupant, actuator lag) is sampled
# exactly (zero-order hold, ``substeps`` steps per sample) with the inputs
# u = [base acceleration, force demand, non-linear force on the pan] held over a step; the
# non-linear force (Dahl friction, damper drift, end stops) is evaluated from the state at the
# start of each step.
RS_R = 0
RS_V = 1
RS_BODY = 2
RX_UPREV = 0      # command waiting in the converter (one-sample delay)
RX_COUNT = 1      # samples done
RX_SAT = 2        # samples with the force demand above the available force
RX_STOP = 3       # samples in contact with an end stop
RX_AAF = 4        # 4 sensors x 2 filter states (transposed direct form II)
RX_RNG = 12       # noise generator (xorshift64*): high and low 32 bits
RX_NMISC = 14
N_INPUTS = 3
# Re-association only (no "no-NaN" assumptions: the NaN checks must survive).
_FASTMATH = {"reassoc", "contract"}

RP_DT = 0
RP_NSUB = 1
RP_MS = 2          # seat mass (kg)
RP_CV = 3          # viscous damping at the pan (N s/m)
RP_FC = 4          # friction force at the pan (N)
RP_DELTA = 5       # Dahl pre-sliding stroke at the pan (m)
RP_KSTOP = 6
RP_CSTOP = 7
RP_TRAVEL = 8
RP_FPEAK = 9       # total peak force (N)
RP_FCONT = 10      # total continuous force (N)
RP_TAUTH = 11
RP_TAUACT = 12
RP_NOISE = 13      # accelerometer noise r.m.s. (m/s^2)
RP_Q = 14          # quantisation step (m/s^2), 0 = none
RP_N = 15          # number of bodies
RP_MC_START = 16   # sample at which the mass factor starts to ramp
RP_MC_RAMP = 17    # ramp length (samples)
RP_SCALE0 = 18     # mass factor before
RP_SCALE1 = 19     # mass factor after
RP_DRIFT = 20      # relative damper force change per second
RP_PELVIS = 21     # body index of each sensor
RP_SHOULDER = 22
RP_HEAD = 23
RP_AAF = 24        # b0, b1, b2, a1, a2
RP_ARRAYS = 29
# From RP_ARRAYS: A (m x m, continuous, nominal mass), B (m x 3), then for the mass factors
# scale0 and scale1: [Ad | Bd] (m x (m + 3), row-major) of one sub-step. During a mass ramp the
# sampled matrices are interpolated linearly between the two (exact at both ends).


def rig_misc_offset(n_bodies: int) -> int:
    """Index of the bookkeeping block (``RX_*``) in a rig-twin ``pstate``."""
    return 3 + 2 * n_bodies + N_INPUTS + 2


@numba.njit(cache=True)
def _gaussian_pair(pstate, i):
    """Two independent standard normals (Marsaglia's polar method) from the xorshift64* kept in
    pstate[i:i+2] (no sine or cosine: half the cost of Box-Muller)."""
    while True:
        x = 2.0 * next_uniform(pstate, i) - 1.0
        y = 2.0 * next_uniform(pstate, i) - 1.0
        s = x * x + y * y
        if 0.0 < s < 1.0:
            f = math.sqrt(-2.0 * math.log(s) / s)
            return x * f, y * f


@numba.njit(cache=True, fastmath=_FASTMATH)
def rig_twin_kernel(pstate, pparams, base_accel_m_s2, command, outputs_out):
    """Advance rig-twin one sample; ``outputs_out`` = [seat_pan, pelvis, shoulder, head]."""
    n = int(pparams[RP_N])
    m = 3 + 2 * n
    mz = m + N_INPUTS
    iw = mz
    ith = mz + 1
    misc = mz + 2
    i_f = m - 1
    nsub = int(pparams[RP_NSUB])
    dt = pparams[RP_DT] / nsub
    count = pstate[misc + RX_COUNT]
    start = pparams[RP_MC_START]
    ramp = pparams[RP_MC_RAMP]
    if count <= start:
        frac = 0.0
    elif count >= start + ramp:
        frac = 1.0
    else:
        frac = (count - start) / ramp
    scale = pparams[RP_SCALE0] + (pparams[RP_SCALE1] - pparams[RP_SCALE0]) * frac
    drift = 1.0 + pparams[RP_DRIFT] * count * pparams[RP_DT]
    if drift < 0.1:
        drift = 0.1
    fc = pparams[RP_FC] * drift
    cv_extra = pparams[RP_CV] * (drift - 1.0)
    # converter delay, then the drive's force limits (peak, thermal fold-back)
    demand = pstate[misc + RX_UPREV]
    pstate[misc + RX_UPREV] = command
    if not np.isfinite(demand):
        demand = 0.0
    limit = pparams[RP_FPEAK]
    if math.sqrt(max(pstate[ith], 0.0)) > pparams[RP_FCONT]:
        limit = pparams[RP_FCONT]
    if demand > limit:
        demand = limit
        pstate[misc + RX_SAT] += 1.0
    elif demand < -limit:
        demand = -limit
        pstate[misc + RX_SAT] += 1.0
    inv_delta = 1.0 / pparams[RP_DELTA]
    kstop = pparams[RP_KSTOP]
    cstop = pparams[RP_CSTOP]
    travel = pparams[RP_TRAVEL]
    a0 = base_accel_m_s2
    o_a = RP_ARRAYS
    o_b = o_a + m * m
    o_g0 = o_b + m * N_INPUTS
    o_g1 = o_g0 + m * mz
    # one set of sampled matrices outside a ramp (frac 0: before, frac 1: after)
    o_g = o_g1 if frac >= 1.0 else o_g0
    ramping = 0.0 < frac < 1.0
    xn = misc + RX_NMISC
    pstate[m] = a0
    pstate[m + 1] = demand
    in_stop = False
    fnl = 0.0
    for _sub in range(nsub):
        rs = pstate[RS_R]
        vs = pstate[RS_V]
        fstop = 0.0
        if rs > travel:
            fstop = -kstop * (rs - travel) - cstop * vs
            in_stop = True
        elif rs < -travel:
            fstop = -kstop * (rs + travel) - cstop * vs
            in_stop = True
        fnl = -fc * pstate[iw] - cv_extra * vs + fstop
        pstate[m + 2] = fnl
        for i in range(m):
            row = o_g + i * mz
            s0 = 0.0
            for j in range(mz):
                s0 += pparams[row + j] * pstate[j]
            if ramping:
                row1 = o_g1 + i * mz
                s1 = 0.0
                for j in range(mz):
                    s1 += pparams[row1 + j] * pstate[j]
                s0 = s0 + frac * (s1 - s0)
            pstate[xn + i] = s0
        for i in range(m):
            pstate[i] = pstate[xn + i]
        # Dahl friction state, exact for the step's (new) velocity
        v = pstate[RS_V]
        sgn = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
        pstate[iw] = sgn + (pstate[iw] - sgn) * math.exp(-abs(v) * inv_delta * dt)
        fa = pstate[i_f]
        pstate[ith] += (fa * fa - pstate[ith]) * (dt / pparams[RP_TAUTH])
    pstate[misc + RX_COUNT] = count + 1.0
    if in_stop:
        pstate[misc + RX_STOP] += 1.0
    # absolute accelerations at the new state: rows of A x + B u (body rows / mass factor)
    b0 = pparams[RP_AAF]
    b1 = pparams[RP_AAF + 1]
    b2 = pparams[RP_AAF + 2]
    a1 = pparams[RP_AAF + 3]
    a2 = pparams[RP_AAF + 4]
    noise = pparams[RP_NOISE]
    q = pparams[RP_Q]
    g0 = g1 = g2 = g3 = 0.0
    if noise > 0.0:
        g0, g1 = _gaussian_pair(pstate, misc + RX_RNG)
        g2, g3 = _gaussian_pair(pstate, misc + RX_RNG)
    for c in range(4):
        if c == 0:
            row = RS_V
            g = g0
        elif c == 1:
            row = RS_BODY + n + int(pparams[RP_PELVIS])
            g = g1
        elif c == 2:
            row = RS_BODY + n + int(pparams[RP_SHOULDER])
            g = g2
        else:
            row = RS_BODY + n + int(pparams[RP_HEAD])
            g = g3
        s = pparams[o_b + row * N_INPUTS] * a0 + pparams[o_b + row * N_INPUTS + 2] * fnl
        lin = 0.0
        for j in range(m):
            lin += pparams[o_a + row * m + j] * pstate[j]
        if c > 0:
            lin = lin / scale
        raw = lin + s + a0
        z1 = misc + RX_AAF + 2 * c
        yv = b0 * raw + pstate[z1]
        pstate[z1] = b1 * raw - a1 * yv + pstate[z1 + 1]
        pstate[z1 + 1] = b2 * raw - a2 * yv
        yv += noise * g
        if q > 0.0:
            yv = q * np.floor(yv / q + 0.5)
        outputs_out[c] = yv


def rig_state_size(n_bodies: int) -> int:
    """Length of the rig-twin ``pstate`` for an occupant with ``n_bodies`` coordinates."""
    return rig_misc_offset(n_bodies) + RX_NMISC + 3 + 2 * n_bodies


def rig_noise_seed_state(seed: int) -> tuple[float, float]:
    """The noise generator's (high, low) 32-bit words for ``seed`` (splitmix64, never zero)."""
    z = (int(seed) + 0x9E3779B97F4A7C15) & 0xFFFFFFFFFFFFFFFF
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & 0xFFFFFFFFFFFFFFFF
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & 0xFFFFFFFFFFFFFFFF
    z ^= z >> 31
    z = z or 1
    return float(z >> 32), float(z & 0xFFFFFFFF)


def rig_linear_system(occupant_mass, damping, stiffness, seat_damping, seat_stiffness,
                      seat_mass_kg: float, spring_n_per_m: float, viscous_n_s_per_m: float,
                      actuator_tau_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Continuous linear part (A, B) of rig-twin in x = [r_s, v_s, r (n), v (n), F].

    Inputs u = [base acceleration, force demand, non-linear force on the pan]. Seat row:
    (-k r_s - c_v v_s + F + u3 + sum(c_i (v_i - v_s) + k_i (r_i - r_s))) / m_s - a_base; body
    rows: M^-1 (c_seat v_s + k_seat r_s - C v - K r) - a_base (relative coordinates, a
    free-floating occupant); F' = (demand - F) / tau.
    """
    n = occupant_mass.shape[0]
    m = 3 + 2 * n
    a = np.zeros((m, m))
    b = np.zeros((m, N_INPUTS))
    a[0, 1] = 1.0
    a[1, 0] = -(spring_n_per_m + seat_stiffness.sum()) / seat_mass_kg
    a[1, 1] = -(viscous_n_s_per_m + seat_damping.sum()) / seat_mass_kg
    a[1, 2:2 + n] = seat_stiffness / seat_mass_kg
    a[1, 2 + n:2 + 2 * n] = seat_damping / seat_mass_kg
    a[1, m - 1] = 1.0 / seat_mass_kg
    a[2:2 + n, 2 + n:2 + 2 * n] = np.eye(n)
    minv = np.linalg.inv(occupant_mass) if np.any(occupant_mass) else np.zeros((n, n))
    a[2 + n:2 + 2 * n, 0] = minv @ seat_stiffness
    a[2 + n:2 + 2 * n, 1] = minv @ seat_damping
    a[2 + n:2 + 2 * n, 2:2 + n] = -minv @ stiffness
    a[2 + n:2 + 2 * n, 2 + n:2 + 2 * n] = -minv @ damping
    a[m - 1, m - 1] = -1.0 / actuator_tau_s
    b[1, 0] = -1.0
    b[2 + n:2 + 2 * n, 0] = -1.0 if np.any(occupant_mass) else 0.0
    b[m - 1, 1] = 1.0 / actuator_tau_s
    b[1, 2] = 1.0 / seat_mass_kg
    return a, b


def _mass_scaled(a: np.ndarray, n: int, scale: float) -> np.ndarray:
    out = a.copy()
    out[2 + n:2 + 2 * n, :] /= scale
    return out


# ---------------------------------------------------------------- Python side
@dataclass(frozen=True)
class Occupant:
    """A named linear occupant: the fitted biodynamic model's or the dummy's
    :class:`fitting.models.MechanicalSystem` (matrices, seat couplings, body names)."""

    name: str
    system: MechanicalSystem

    @property
    def total_mass_kg(self) -> float:
        """Sum of the masses (the mass carried by the seat)."""
        return float(np.sum(self.system.mass_kg))


@dataclass(frozen=True)
class Plant:
    """A simulated plant: its kernel, constants, initial state and sensor names."""

    name: str
    fs_hz: float
    sensor_names: tuple[str, ...]
    command_unit: str
    kernel: Any
    params: np.ndarray
    initial_state: np.ndarray
    description: dict = field(default_factory=dict)
    noise_state_index: int = -1  # where the noise generator's two words live (-1: no noise)

    def new_state(self, seed: int = 0) -> np.ndarray:
        """Return a fresh initial state (the plant at rest), its noise generator seeded."""
        state = self.initial_state.copy()
        if self.noise_state_index >= 0:
            i = self.noise_state_index
            state[i:i + 2] = rig_noise_seed_state(seed)
        return state

    def sensor_index(self, sensor: str) -> int:
        """Index of a sensor name; unknown names are an InputError."""
        if sensor not in self.sensor_names:
            known = ", ".join(self.sensor_names)
            raise InputError(f"plant {self.name}: unknown sensor {sensor!r} (has: {known})")
        return self.sensor_names.index(sensor)

    def simulate(self, base_accel_m_s2, command, seed: int = 0) -> np.ndarray:
        """Open-loop run: (n,) base acceleration and (n,) command -> (n, sensors) outputs.

        Row k holds the sensors sampled at k (row 0: the plant at rest, before any input).
        """
        base = np.ascontiguousarray(base_accel_m_s2, dtype=float)
        cmd = np.ascontiguousarray(command, dtype=float)
        if base.ndim != 1 or cmd.shape != base.shape:
            raise InputError("simulate: base and command must be 1-D arrays of equal length")
        if not (np.all(np.isfinite(base)) and np.all(np.isfinite(cmd))):
            raise InputError("simulate: base and command must be finite")
        return _open_loop(self.kernel, self.new_state(int(seed)), self.params, base, cmd,
                          len(self.sensor_names))

    def write_recording(self, path, base_accel_m_s2, command, seed: int = 0) -> Path:
        """Simulate and write a rig recording CSV (sysid format): base, command, sensors."""
        from sysid.timeseries import write_recording

        outputs = self.simulate(base_accel_m_s2, command, seed)
        channels = {"base_accel": np.asarray(base_accel_m_s2, dtype=float),
                    "command": np.asarray(command, dtype=float)}
        units = {"base_accel": "m/s^2", "command": self.command_unit}
        for k, name in enumerate(self.sensor_names):
            channels[name] = outputs[:, k]
            units[name] = "m/s^2" if self.command_unit == "N" else "1"
        return write_recording(path, self.fs_hz, channels, units)


@numba.njit(cache=True)
def _open_loop(kernel, pstate, pparams, base, command, n_sensors):
    n = base.size
    out = np.zeros((n, n_sensors))
    y = np.zeros(n_sensors)
    for k in range(n):
        for c in range(n_sensors):
            out[k, c] = y[c]
        kernel(pstate, pparams, base[k], command[k], y)
    return out


def thesis_sim(fs_hz: float = FS_HZ) -> Plant:
    """The thesis-sim plant (error = P base + S u), ZOH-sampled at ``fs_hz``."""
    tfs = thesis_sim_transfer_functions()
    params = np.concatenate(
        [_zoh_2x2(*tfs["primary"], fs_hz), _zoh_2x2(*tfs["secondary"], fs_hz), np.zeros(8)]
    )
    return Plant(
        name="thesis-sim",
        fs_hz=fs_hz,
        sensor_names=("error",),
        command_unit="1",
        kernel=thesis_sim_kernel,
        params=params,
        initial_state=np.zeros(TS_NSTATE),
        description={"primary": "75^2/(s^2+2*0.35*75 s+75^2)",
                     "secondary": "1.2*157^2/(s^2+2*0.2*157 s+157^2)"},
    )


def load_rig_parameters(path=None) -> dict:
    """Read the rig-twin TOML (default: the shipped ``design/rig_twin.toml``)."""
    toml_path = Path(path) if path is not None else RIG_TWIN_TOML
    try:
        return tomllib.loads(toml_path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"{toml_path}: not valid TOML ({error})") from None


def dummy_occupant(config: dict | None = None) -> Occupant:
    """The 55.2 kg three-segment test dummy of thesis 4.1.2 as a vertical mass chain."""
    dummy = (config or load_rig_parameters())["dummy"]
    m = np.asarray(dummy["mass_kg"], dtype=float)
    k = np.asarray(dummy["stiffness_n_per_m"], dtype=float)
    c = np.asarray(dummy["damping_n_s_per_m"], dtype=float)
    if not (m.size == k.size == c.size == 3) or np.any(m <= 0) or np.any(k <= 0) or np.any(c < 0):
        raise InputError("rig_twin.toml [dummy]: need 3 positive masses, stiffnesses, dampings")

    def chain(values):
        mat = np.zeros((3, 3))
        for i, v in enumerate(values):  # element i joins body i-1 (or the seat) and body i
            mat[i, i] += v
            if i > 0:
                mat[i - 1, i - 1] += v
                mat[i, i - 1] -= v
                mat[i - 1, i] -= v
        return mat

    return Occupant("dummy", _chain_system(tuple(dummy["body_names"]), np.diag(m), chain(c),
                                           chain(k), np.array([c[0], 0.0, 0.0]),
                                           np.array([k[0], 0.0, 0.0])))


def model_occupant(parameters: dict | None = None, config: dict | None = None) -> Occupant:
    """The vertical 5-DOF occupant of fitting/ (default parameters: the shipped joint fit)."""
    from fitting.models import load_model, mechanical_system
    from fitting.shipped import dataset_path

    occ = (config or load_rig_parameters())["occupant"]
    spec = load_model(occ["model"])
    if parameters is None:
        fit_path = dataset_path(occ["fit"])
        parameters = read_json(fit_path)["parameters"]
    return Occupant(occ["model"], mechanical_system(spec, parameters))


def _chain_system(body_names, mass, damping, stiffness, seat_damping, seat_stiffness,
                  head_index: int = 2) -> MechanicalSystem:
    """A :class:`MechanicalSystem` from matrices, with the head output of ``head_index``."""
    return MechanicalSystem(body_names, mass, damping, stiffness, seat_damping, seat_stiffness,
                            head_index, np.eye(len(body_names))[head_index])


def _body_index(occupant: Occupant, name: str) -> int:
    names = occupant.system.body_names
    if name not in names:
        raise InputError(f"occupant {occupant.name}: has no body {name!r} for a sensor")
    return names.index(name)


def rig_twin(
    occupant: Occupant | str | None = "model",
    occupant_mass_kg: float | None = None,
    mass_change: tuple[float, float, float] | None = None,
    damper_drift_per_s: float = 0.0,
    measurement_noise: bool = True,
    config: dict | None = None,
    occupant_parameters: dict | None = None,
    fs_hz: float = FS_HZ,
) -> Plant:
    """Build the rig-twin plant.

    Parameters
    ----------
    occupant : "model" (5-DOF joint fit), "dummy", None (empty seat) or an :class:`Occupant`.
    occupant_mass_kg : total occupant mass at the start (masses scaled); default from the TOML
        (55 kg) for the model, the dummy's own 55.2 kg for the dummy.
    mass_change : (start_s, mass_kg, ramp_s): the occupant mass ramps to ``mass_kg``.
    damper_drift_per_s : relative change of the damper forces per second (0.005 = +0.5 %/s).
    measurement_noise : False switches off accelerometer noise and quantisation.
    config : parsed TOML (default: ``design/rig_twin.toml``).
    occupant_parameters : parameters of the 5-DOF model instead of the shipped fit.
    """
    cfg = config or load_rig_parameters()
    if occupant == "model":
        occ = model_occupant(occupant_parameters, cfg)
    elif occupant == "dummy":
        occ = dummy_occupant(cfg)
    elif occupant is None:
        occ = None
    elif isinstance(occupant, Occupant):
        occ = occupant
    else:
        raise InputError(f"rig-twin: occupant must be 'model', 'dummy' or none, got {occupant!r}")
    sus, act, meas = cfg["suspension"], cfg["actuator"], cfg["measurement"]
    ratio = float(sus["lever_ratio"])
    if occ is None:  # empty seat: one massless placeholder body decoupled from everything
        occ = Occupant("empty", _chain_system(("lower_torso", "upper_torso", "head"), np.eye(3),
                                              np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(3),
                                              np.zeros(3)))
        scale0 = 1.0
        empty = True
    else:
        empty = False
        nominal = occ.total_mass_kg
        default_mass = nominal if occ.name == "dummy" else float(cfg["occupant"]["default_mass_kg"])
        mass0 = default_mass if occupant_mass_kg is None else float(occupant_mass_kg)
        _check_mass(mass0)
        scale0 = mass0 / nominal
    body = occ.system
    n = body.mass_kg.shape[0]
    scale1, start, ramp = scale0, 1e18, 1.0
    if mass_change is not None:
        if empty:
            raise InputError("rig-twin: a mass change needs an occupant")
        start_s, mass1, ramp_s = (float(v) for v in mass_change)
        _check_mass(mass1)
        if start_s < 0 or ramp_s <= 0:
            raise InputError("rig-twin: mass change start must be >= 0 s and ramp > 0 s")
        scale1 = mass1 / occ.total_mass_kg
        start, ramp = start_s * fs_hz, ramp_s * fs_hz
    ones = np.ones(n)
    c_rows = body.damping_n_s_per_m @ ones
    k_rows = body.stiffness_n_per_m @ ones
    if not (np.allclose(c_rows, body.seat_damping_n_s_per_m, atol=1e-6 * (1 + np.abs(c_rows).max()))
            and np.allclose(k_rows, body.seat_stiffness_n_per_m,
                            atol=1e-6 * (1 + np.abs(k_rows).max()))):
        raise InputError(f"occupant {occ.name}: only seat (driving-point) couplings are supported")
    b, a = scipy.signal.butter(2, float(meas["antialias_cutoff_hz"]), fs=fs_hz)
    if int(meas["converter_delay_samples"]) != 1:
        raise InputError("rig_twin.toml: converter_delay_samples must be 1 (one-sample delay)")
    head = {
        RP_DT: 1.0 / fs_hz,
        RP_NSUB: float(int(cfg["integration_substeps"])),
        RP_MS: float(sus["seat_mass_kg"]),
        RP_CV: float(sus["damper_viscous_n_s_per_m"]) / ratio**2,
        RP_FC: float(sus["damper_friction_n"]) / ratio,
        RP_DELTA: float(sus["damper_presliding_m"]) * ratio,
        RP_KSTOP: float(sus["end_stop_stiffness_n_per_m"]),
        RP_CSTOP: float(sus["end_stop_damping_n_s_per_m"]),
        RP_TRAVEL: float(sus["end_stop_travel_m"]),
        RP_FPEAK: float(act["count"]) * float(act["peak_force_n"]),
        RP_FCONT: float(act["count"]) * float(act["continuous_force_n"]),
        RP_TAUTH: float(act["thermal_time_constant_s"]),
        RP_TAUACT: 1.0 / (2 * math.pi * float(act["bandwidth_hz"])),
        RP_NOISE: float(meas["noise_rms_m_s2"]) if measurement_noise else 0.0,
        RP_Q: float(meas["quantisation_m_s2"]) if measurement_noise else 0.0,
        RP_N: float(n),
        RP_MC_START: start,
        RP_MC_RAMP: ramp,
        RP_SCALE0: scale0,
        RP_SCALE1: scale1,
        RP_DRIFT: float(damper_drift_per_s),
        RP_PELVIS: float(_body_index(occ, "lower_torso")),
        RP_SHOULDER: float(_body_index(occ, "upper_torso")),
        RP_HEAD: float(body.head_index),
    }
    params = np.zeros(RP_ARRAYS)
    for key, value in head.items():
        params[key] = value
    params[RP_AAF:RP_AAF + 5] = [b[0], b[1], b[2], a[1], a[2]]
    a_c, b_c = rig_linear_system(
        np.zeros((n, n)) if empty else body.mass_kg, body.damping_n_s_per_m,
        body.stiffness_n_per_m, body.seat_damping_n_s_per_m, body.seat_stiffness_n_per_m,
        float(sus["seat_mass_kg"]), float(sus["spring_n_per_m"]) / ratio**2,
        head[RP_CV], head[RP_TAUACT],
    )
    sampled = []
    for s in (scale0, scale1):
        ad, bd, *_ = scipy.signal.cont2discrete(
            (_mass_scaled(a_c, n, s), b_c, np.eye(a_c.shape[0]), np.zeros(b_c.shape)),
            head[RP_DT] / head[RP_NSUB], method="zoh")
        sampled.append(np.hstack([ad, bd]).ravel())
    params = np.concatenate([params, a_c.ravel(), b_c.ravel(), *sampled])
    if not np.all(np.isfinite(params)):
        raise InputError("rig-twin: non-finite parameter (check rig_twin.toml and the fit)")
    return Plant(
        name="rig-twin",
        fs_hz=fs_hz,
        sensor_names=RIG_SENSORS,
        command_unit="N",
        kernel=rig_twin_kernel,
        params=params,
        initial_state=np.zeros(rig_state_size(n)),
        noise_state_index=rig_misc_offset(n) + RX_RNG,
        description={
            "occupant": "empty" if empty else occ.name,
            "occupant_mass_kg": 0.0 if empty else scale0 * occ.total_mass_kg,
            "mass_change": None if mass_change is None else list(mass_change),
            "damper_drift_per_s": float(damper_drift_per_s),
            "force_limit_n": head[RP_FPEAK],
            "continuous_force_n": head[RP_FCONT],
        },
    )


def _check_mass(mass_kg: float) -> None:
    if not (math.isfinite(mass_kg) and 45.0 <= mass_kg <= 100.0):
        raise InputError(f"rig-twin: occupant mass must be within 45-100 kg, got {mass_kg}")


def build_plant(name: str, **options) -> Plant:
    """Build a plant by name (``thesis-sim`` or ``rig-twin``; options go to :func:`rig_twin`)."""
    if name == "thesis-sim":
        if options:
            raise InputError(f"thesis-sim takes no options (got {', '.join(options)})")
        return thesis_sim()
    if name == "rig-twin":
        return rig_twin(**options)
    raise InputError(f"unknown plant {name!r} (known: {', '.join(PLANT_NAMES)})")


def plant_counters(plant: Plant, pstate: np.ndarray) -> dict[str, float]:
    """Counters kept in a rig-twin state: saturated and end-stop samples (zeros otherwise)."""
    if plant.name != "rig-twin":
        return {"saturated_samples": 0.0, "end_stop_samples": 0.0}
    misc = rig_misc_offset(int(plant.params[RP_N]))
    return {"saturated_samples": float(pstate[misc + RX_SAT]),
            "end_stop_samples": float(pstate[misc + RX_STOP])}


def stepped_sine_transmissibility(plant: Plant, frequencies_hz, amplitude_m_s2: float,
                                  sensor: str = "seat_pan", cycles_s: float = 3.0,
                                  force: bool = False) -> np.ndarray:
    """Stepped-sine |output / base| (or |output / force| with ``force``) per frequency.

    Each frequency is a fresh run of ``cycles_s`` seconds; the second half is fitted.
    """
    idx = plant.sensor_index(sensor)
    n = int(cycles_s * plant.fs_hz)
    t = np.arange(n) / plant.fs_hz
    half = slice(n // 2, n)
    out = []
    for f in frequencies_hz:
        drive = amplitude_m_s2 * np.sin(2 * np.pi * f * t)
        base, cmd = (np.zeros(n), drive) if force else (drive, np.zeros(n))
        y = plant.simulate(base, cmd)[:, idx]
        basis = np.column_stack([np.sin(2 * np.pi * f * t[half]), np.cos(2 * np.pi * f * t[half])])
        coef = np.linalg.lstsq(basis, y[half], rcond=None)[0]
        out.append(math.hypot(coef[0], coef[1]) / amplitude_m_s2)
    return np.asarray(out)


CALIBRATION_LEVELS_G = (0.05, 0.1, 0.2, 0.5, 1.0)


def calibration_report(config: dict | None = None) -> dict:
    """Chapter 5 checks of rig-twin: empty-seat transmissibility and the seat with the dummy.

    Stepped sine 1-25 Hz in 0.5 Hz steps (as thesis 5.2.2/5.2.4), no measurement noise. The
    empty seat is reported at each base level of ``CALIBRATION_LEVELS_G`` (the thesis used
    0.05-5 g; the friction of the damper makes the resonance level-dependent); the checks use
    0.1 g. With the dummy: the seat-pan response to the actuator force (111.6 N per actuator,
    thesis 5.2.4) and the base-to-seat-pan transmissibility at 0.1 g.
    """
    cfg = config or load_rig_parameters()
    freqs = np.arange(1.0, 25.01, 0.5)
    empty = rig_twin(occupant=None, measurement_noise=False, config=cfg)
    levels = []
    for level in CALIBRATION_LEVELS_G:
        tr = stepped_sine_transmissibility(empty, freqs, level * GRAVITY_M_S2)
        i = int(np.argmax(tr))
        levels.append({"base_g": level, "resonance_hz": float(freqs[i]),
                       "peak_transmissibility": float(tr[i])})
    check = next(lv for lv in levels if lv["base_g"] == 0.1)
    dummy = rig_twin(occupant="dummy", measurement_noise=False, config=cfg)
    force = stepped_sine_transmissibility(dummy, freqs, 2 * 111.6, force=True)
    trans = stepped_sine_transmissibility(dummy, freqs, 0.1 * GRAVITY_M_S2)
    first_force = _first_peak(freqs, force)
    first_trans = _first_peak(freqs, trans)
    return {
        "empty_seat": levels,
        "empty_resonance_hz": check["resonance_hz"],
        "empty_peak_transmissibility": check["peak_transmissibility"],
        "empty_ok": bool(10.0 <= check["resonance_hz"] <= 14.0
                         and check["peak_transmissibility"] > 2.0),
        "dummy_first_resonance_force_hz": first_force,
        "dummy_first_resonance_transmissibility_hz": first_trans,
        "dummy_peak_transmissibility": float(np.max(trans)),
        "dummy_ok": bool(first_trans < 10.0),
        "thesis": {"empty": "resonance between 10 and 14 Hz, peak transmissibility over 2 "
                            "(5.2.2)", "dummy": "first resonance below 10 Hz (5.2.4)"},
        "parameters": str(RIG_TWIN_TOML.name),
    }


def _first_peak(freqs: np.ndarray, values: np.ndarray) -> float:
    """Frequency of the first local maximum (or the global maximum if none is interior)."""
    for i in range(1, values.size - 1):
        if values[i] > values[i - 1] and values[i] >= values[i + 1]:
            return float(freqs[i])
    return float(freqs[int(np.argmax(values))])
