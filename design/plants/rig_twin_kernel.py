"""The numba kernel of the ``rig-twin`` plant and its flat state and parameter layouts.

The model (thesis chapter 5; parameters and sources in ``rig_twin.toml``): the seat pan
(effective mass m_s, displacement r_s relative to the base) on the lever suspension: spring
k / ratio^2, damper F_unit(v / ratio) / ratio with the Dahl friction + viscous damper of the TOML
file, end stops at +-30 mm; two actuators in parallel between base and seat pan (force demand in
N -> one-sample converter delay -> peak-force limit, thermal fold-back to the continuous force ->
first-order current-loop lag); the occupant (a ``fitting.models.MechanicalSystem``, relative
coordinates r = z - z_base) sits on the pan: M r'' + C r' + K r = c_seat r_s' + k_seat r_s -
M 1 a_base, and pushes on it with sum(c_seat (r' - r_s') + k_seat (r - r_s)). The linear part is
sampled exactly (zero-order hold, ``integration_substeps`` steps per sample) with the
non-linear force on the pan (friction, end stops) evaluated from the state at the start of a
step and held. The occupant masses are multiplied by a factor that can ramp from one value to
another during a run (mass change); the damper forces can drift linearly in time. Sensors
(absolute accelerations, m/s^2): [seat_pan, pelvis (lower torso), shoulder (upper torso),
head], each through a 2nd-order Butterworth anti-aliasing filter (its 1 kHz bilinear
equivalent), white noise and quantisation. The noise is Gaussian (polar method on the
xorshift64* generator of :mod:`design.noise` kept in ``pstate``), so a run depends on its seed
only.

The validated twin (``RP_REAL`` = 1; ``rig_twin.toml`` [validated]) adds, per sample: the
command through the D/A (range, 16-bit step) and the drive's gain (N per V) with its force
noise (:func:`_drive_input`), and in the non-linear force on the pan the guide friction (a
second Dahl element) and the backlash dead zone of the actuator force. The table's actual
motion (wander, distortion, floor) is not computed here: the base acceleration this kernel
receives is already the table's actual one (:mod:`design.plants.shaker_table`), the same signal the
reference accelerometer on the table measures. With ``RP_REAL`` = 0 none of it runs and no
extra random number is drawn: the ideal twin is bit for bit the twin of before.
"""

from __future__ import annotations

import math

import numpy as np

from design.noise import gaussian_pair
from seatbase.kernel_cache import cached_kernel

CODE = 2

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
# realism = "validated" only (zero and unused in the ideal twin):
RX_WG = 14        # Dahl state of the joint and linear-guide friction (-1..1)
RX_NMISC = 15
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
# realism = "validated" (rig_twin.toml [validated]); RP_REAL = 0 keeps the ideal twin's path
RP_REAL = 29       # 1: the validated twin's effects below are applied, 0: none of them
RP_GAIN = 30       # drive gain: N of total force per command unit (V)
RP_DAC_Q = 31      # D/A quantisation step (command unit), 0 = none
RP_DAC_MAX = 32    # D/A output range +- (command unit)
RP_FNOISE = 33     # drive force noise r.m.s. (N, white)
RP_FG = 34         # joint and linear-guide friction at the pan (N)
RP_DELTA_G = 35    # its Dahl pre-sliding stroke (m)
RP_FB = 36         # backlash: force lost in the joint clearance around a force reversal (N)
RP_ARRAYS = 37
# From RP_ARRAYS: A (m x m, continuous, nominal mass), B (m x 3), then for the mass factors
# scale0 and scale1: [Ad | Bd] (m x (m + 3), row-major) of one sub-step. During a mass ramp the
# sampled matrices are interpolated linearly between the two (exact at both ends).


def rig_misc_offset(n_bodies: int) -> int:
    """Index of the bookkeeping block (``RX_*``) in a rig-twin ``pstate``.

    Parameters
    ----------
    n_bodies : int
        Number of the occupant's coordinates.

    Returns
    -------
    int
        The block's first index.
    """
    return 3 + 2 * n_bodies + N_INPUTS + 2


@cached_kernel(fastmath=_FASTMATH, inline="always")
def _mass_factor(pparams, count):
    """(fraction of the mass ramp done, current occupant mass factor) at sample ``count``."""
    start = pparams[RP_MC_START]
    ramp = pparams[RP_MC_RAMP]
    if count <= start:
        frac = 0.0
    elif count >= start + ramp:
        frac = 1.0
    else:
        frac = (count - start) / ramp
    return frac, pparams[RP_SCALE0] + (pparams[RP_SCALE1] - pparams[RP_SCALE0]) * frac


@cached_kernel(fastmath=_FASTMATH, inline="always")
def _drive_input(pstate, pparams, misc, ith, command):
    """The xPC output to the drives: D/A range and quantisation (command unit), the drive's
    gain to total force (N per command unit) and its white force noise. A sample clipped at
    the D/A range counts as saturated (once: the drive's own limit counts it when the thermal
    fold-back is active)."""
    if not np.isfinite(command):
        return command
    vmax = pparams[RP_DAC_MAX]
    c = min(max(command, -vmax), vmax)
    if c != command and math.sqrt(max(pstate[ith], 0.0)) <= pparams[RP_FCONT]:
        pstate[misc + RX_SAT] += 1.0
    q = pparams[RP_DAC_Q]
    if q > 0.0:
        c = q * np.floor(c / q + 0.5)
    g0, _g1 = gaussian_pair(pstate, misc + RX_RNG)
    return pparams[RP_GAIN] * c + pparams[RP_FNOISE] * g0


@cached_kernel(fastmath=_FASTMATH, inline="always")
def force_limited(pstate, pparams, misc, ith, demand):
    """A drive's force ``demand`` (non-finite: 0) within its limits.

    The peak force, with a thermal fold-back to the continuous force once the thermal state
    ``pstate[ith]`` exceeds it; counts the samples at the limit in ``RX_SAT`` of the
    bookkeeping block at ``misc``.

    Parameters
    ----------
    pstate : np.ndarray
        Flat plant state (its saturation counter is incremented).
    pparams : np.ndarray
        Flat plant constants (``RP_FPEAK``, ``RP_FCONT``, N).
    misc : int
        Index of the bookkeeping block.
    ith : int
        Index of the thermal state (mean square force, N^2).
    demand : float
        The force demand in N.

    Returns
    -------
    float
        The limited force in N.
    """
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
    return demand


@cached_kernel(fastmath=_FASTMATH, inline="always")
def _drive_force_demand(pstate, pparams, misc, ith, command):
    """The converter's one-sample delay, then the drive's force limits (:func:`force_limited`)."""
    demand = pstate[misc + RX_UPREV]
    pstate[misc + RX_UPREV] = command
    return force_limited(pstate, pparams, misc, ith, demand)


@cached_kernel(fastmath=_FASTMATH, inline="always")
def _substeps(pstate, pparams, m, frac, fc, cv_extra):
    """Advance the linear part and the friction and thermal states over one sample
    (``RP_NSUB`` exact ZOH steps with the non-linear force held); return (the non-linear
    force on the pan at the last step, whether an end stop was touched)."""
    mz = m + N_INPUTS
    iw = mz
    ith = mz + 1
    xn = mz + 2 + RX_NMISC
    i_f = m - 1
    nsub = int(pparams[RP_NSUB])
    dt = pparams[RP_DT] / nsub
    inv_delta = 1.0 / pparams[RP_DELTA]
    kstop = pparams[RP_KSTOP]
    cstop = pparams[RP_CSTOP]
    travel = pparams[RP_TRAVEL]
    o_g0 = RP_ARRAYS + m * m + m * N_INPUTS
    o_g1 = o_g0 + m * mz
    # one set of sampled matrices outside a ramp (frac 0: before, frac 1: after)
    o_g = o_g1 if frac >= 1.0 else o_g0
    ramping = 0.0 < frac < 1.0
    in_stop = False
    fnl = 0.0
    real = pparams[RP_REAL] > 0.0
    iwg = mz + 2 + RX_WG
    fg = pparams[RP_FG]
    fb = pparams[RP_FB]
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
        if real:  # guide friction; the force inside +-fb lost in the joints' clearance
            fnl -= fg * pstate[iwg] + min(max(pstate[i_f], -fb), fb)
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
        if real:
            pstate[iwg] = sgn + (pstate[iwg] - sgn) * math.exp(-abs(v) / pparams[RP_DELTA_G] * dt)
        fa = pstate[i_f]
        pstate[ith] += (fa * fa - pstate[ith]) * (dt / pparams[RP_TAUTH])
    return fnl, in_stop


@cached_kernel(fastmath=_FASTMATH, inline="always")
def _sensors(pstate, pparams, n, m, misc, a0, fnl, scale, outputs_out):
    """Absolute accelerations at the new state (rows of A x + B u, body rows divided by the
    mass factor) through the anti-aliasing filters, plus noise and quantisation."""
    o_a = RP_ARRAYS
    o_b = o_a + m * m
    b0 = pparams[RP_AAF]
    b1 = pparams[RP_AAF + 1]
    b2 = pparams[RP_AAF + 2]
    a1 = pparams[RP_AAF + 3]
    a2 = pparams[RP_AAF + 4]
    noise = pparams[RP_NOISE]
    q = pparams[RP_Q]
    g0 = g1 = g2 = g3 = 0.0
    if noise > 0.0:
        g0, g1 = gaussian_pair(pstate, misc + RX_RNG)
        g2, g3 = gaussian_pair(pstate, misc + RX_RNG)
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


@cached_kernel(fastmath=_FASTMATH)
def rig_twin_kernel(pstate, pparams, base_accel_m_s2, command, outputs_out):
    """Advance rig-twin one sample; ``outputs_out`` = [seat_pan, pelvis, shoulder, head].

    Parameters
    ----------
    pstate : np.ndarray
        Flat float64 plant state (mutated in place).
    pparams : np.ndarray
        Flat float64 plant constants.
    base_accel_m_s2 : float
        Base acceleration of sample n (m/s^2), held over [n, n+1).
    command : float
        Command of sample n (the plant's command unit), held over [n, n+1).
    outputs_out : np.ndarray
        Receives the sensor values sampled at n+1.
    """
    n = int(pparams[RP_N])
    m = 3 + 2 * n
    misc = m + N_INPUTS + 2
    count = pstate[misc + RX_COUNT]
    frac, scale = _mass_factor(pparams, count)
    drift = 1.0 + pparams[RP_DRIFT] * count * pparams[RP_DT]
    if drift < 0.1:
        drift = 0.1
    if pparams[RP_REAL] > 0.0:
        command = _drive_input(pstate, pparams, misc, m + N_INPUTS + 1, command)
    demand = _drive_force_demand(pstate, pparams, misc, m + N_INPUTS + 1, command)
    pstate[m] = base_accel_m_s2
    pstate[m + 1] = demand
    fnl, in_stop = _substeps(pstate, pparams, m, frac, pparams[RP_FC] * drift,
                             pparams[RP_CV] * (drift - 1.0))
    pstate[misc + RX_COUNT] = count + 1.0
    if in_stop:
        pstate[misc + RX_STOP] += 1.0
    _sensors(pstate, pparams, n, m, misc, base_accel_m_s2, fnl, scale, outputs_out)


def rig_state_size(n_bodies: int) -> int:
    """Length of the rig-twin ``pstate`` for an occupant with ``n_bodies`` coordinates.

    Parameters
    ----------
    n_bodies : int
        Number of the occupant's coordinates.

    Returns
    -------
    int
        The state length.
    """
    return rig_misc_offset(n_bodies) + RX_NMISC + 3 + 2 * n_bodies


