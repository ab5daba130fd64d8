"""The numba kernel of the ``rig-twin-pitch`` plant and its flat state and parameter layouts.

The model is the rig twin's (:mod:`design.plants.rig_twin_kernel`) with the seat pan a rigid body
in heave z (at its centre) and pitch theta, both relative to the base, which itself moves in
heave and pitch (the kernel's ``base`` = [heave acceleration (m/s^2), pitch acceleration
(rad/s^2)]). A point at x along the pan (forward positive) moves by z + x theta. On the pan act:
two suspension units at x_sf, x_sr, each with half of the spring, of the viscous damper and of
the Dahl friction of the rig twin (one Dahl state each, on its own velocity); the front and the
rear actuator at x_af, x_ar, each with its own converter delay, force limits, thermal fold-back
and current-loop lag (and on the validated twin its D/A, drive gain, force noise and a backlash
dead zone of half the rig twin's, which is for both actuators together); end stops at each
actuator's position; the guide friction of the validated twin at x_g (the rear sliders); the
occupant (heave only) at x_o, in relative coordinates r = z_body - z_base(x_o). The linear part
is sampled exactly (ZOH) with the non-linear force and moment held over a step, as in the rig
twin. The bookkeeping block keeps each actuator's stroke velocity z' + x_a theta' (m/s, the pan
relative to the base at x_a, positive upward like the force) for the drive power model
(``Plant.actuator_states``). Sensors (absolute vertical accelerations through the
anti-aliasing filter, noise and quantisation): the pan's front and rear edge (x_pf, x_pr),
pelvis, shoulder, head; then the pan centre's heave (m/s^2) and pitch (rad/s^2) computed from
the two measured edge signals (:func:`design.plants.bounce_pitch.heave_pitch`). Output order:
:data:`SENSORS`.

The drive input (D/A, gain, force noise) is the rig twin's own function
(:func:`design.plants.rig_twin_kernel._drive_input`): for it, the parameter head repeats the rig
twin's ``RP_*`` slots (force values per actuator) and the bookkeeping block keeps the rig twin's
``RX_SAT``, ``RX_RNG`` and ``RX_WG`` offsets.
"""

from __future__ import annotations

import math

import numpy as np

from design.noise import gaussian_pair
from design.plants.rig_twin_kernel import (
    RP_AAF,
    RP_ARRAYS,
    RP_CSTOP,
    RP_DELTA,
    RP_DELTA_G,
    RP_DT,
    RP_FB,
    RP_FC,
    RP_FG,
    RP_HEAD,
    RP_KSTOP,
    RP_N,
    RP_NOISE,
    RP_NSUB,
    RP_PELVIS,
    RP_Q,
    RP_REAL,
    RP_SHOULDER,
    RP_TAUTH,
    RP_TRAVEL,
    RX_COUNT,
    RX_RNG,
    RX_STOP,
    RX_UPREV,
    RX_WG,
    _drive_input,
    force_limited,
)
from seatbase.kernel_cache import cached_kernel

SENSORS = ("seat_pan_front", "seat_pan_rear", "seat_pan_heave", "seat_pan_pitch", "pelvis",
           "shoulder", "head")

# ---------------------------------------------------------------- layout
# pstate: z = [x (m), u (N_INPUTS)], then the bookkeeping block (BX_*, RX_* offsets), then m
# scratch values. x = [z, theta, z', theta', r_1..r_n, r'_1..r'_n, F_front, F_rear] (m = 6 + 2n);
# u = [base heave (m/s^2), base pitch (rad/s^2), force demand front, rear (N), non-linear force
# (N) and moment (N m) on the pan], held over a step.
XS_Z = 0
XS_TH = 1
XS_VZ = 2
XS_VTH = 3
XS_BODY = 4
N_INPUTS = 6
# bookkeeping (offsets from the block's start): RX_UPREV (front command waiting in the
# converter), RX_COUNT, RX_SAT, RX_STOP, RX_RNG, RX_WG as in the rig twin; slots 4-11 hold the
# rig twin's filter states there, here:
BX_VSTROKE = 4       # stroke velocity of the front and rear actuator (m/s), z' + x_a theta'
# (the pan relative to the base at the actuator; stored for the drive power model, read by
# nothing in the kernel); slots 6-11 are not used. Then:
BX_UPREV_REAR = 15   # rear command waiting in the converter
BX_W = 16            # Dahl states of the front and rear suspension unit (-1..1)
BX_TH = 18           # thermal mean-square force of the front and rear actuator (N^2)
BX_AAF = 20          # 5 filtered sensors x 2 filter states
BX_NMISC = 30
# pparams: the rig twin's head RP_0..RP_ARRAYS-1 (forces per actuator: RP_FPEAK, RP_FCONT,
# RP_GAIN, RP_FNOISE, RP_FB; RP_FC the whole suspension's friction at the pan, RP_MC_*,
# RP_SCALE*, RP_DRIFT unused), then the positions (m) and the derived-sensor weights:
BP_X = RP_ARRAYS     # x_af, x_ar, x_sf, x_sr, x_g, x_pf, x_pr, x_o
BP_X_ACT = BP_X
BP_X_SUS = BP_X + 2
BP_X_GUIDE = BP_X + 4
BP_X_SENSOR = BP_X + 5
BP_X_OCC = BP_X + 7
BP_HEAVE_W = BP_X + 8   # heave = w_f front + w_r rear; pitch = w_p (front - rear)
BP_PITCH_W = BP_X + 10
BP_ARRAYS = BP_X + 11
# From BP_ARRAYS: A (m x m, continuous), B (m x N_INPUTS), [Ad | Bd] (m x (m + N_INPUTS)) of one
# sub-step, row-major.
_FASTMATH = {"reassoc", "contract"}


def misc_offset(n_bodies: int) -> int:
    """Index of the bookkeeping block in a ``rig-twin-pitch`` ``pstate``.

    Parameters
    ----------
    n_bodies : int
        Number of the occupant's coordinates.

    Returns
    -------
    int
        The block's first index.
    """
    return 6 + 2 * n_bodies + N_INPUTS


def state_size(n_bodies: int) -> int:
    """Length of the ``rig-twin-pitch`` ``pstate`` for an occupant of ``n_bodies``.

    Parameters
    ----------
    n_bodies : int
        Number of the occupant's coordinates.

    Returns
    -------
    int
        The state length.
    """
    return misc_offset(n_bodies) + BX_NMISC + 6 + 2 * n_bodies


@cached_kernel(fastmath=_FASTMATH, inline="always")
def _force_demand(pstate, pparams, misc, k, command):
    """Actuator ``k`` (0 front, 1 rear): the validated drive input, the converter's one-sample
    delay, then the force limits (peak, thermal fold-back); counts the samples at the limit."""
    ith = misc + BX_TH + k
    if pparams[RP_REAL] > 0.0:
        command = _drive_input(pstate, pparams, misc, ith, command)
    slot = misc + (RX_UPREV if k == 0 else BX_UPREV_REAR)
    demand = pstate[slot]
    pstate[slot] = command
    return force_limited(pstate, pparams, misc, ith, demand)


@cached_kernel(fastmath=_FASTMATH, inline="always")
def _nonlinear_load(pstate, pparams, m, misc):
    """(force N, moment N m, end stop touched) of the non-linear elements on the pan at the
    current state: end stops at the actuators, suspension friction, guide friction and
    backlash (the last two on the validated twin only)."""
    z = pstate[XS_Z]
    th = pstate[XS_TH]
    vz = pstate[XS_VZ]
    vth = pstate[XS_VTH]
    travel = pparams[RP_TRAVEL]
    real = pparams[RP_REAL] > 0.0
    fz = 0.0
    mt = 0.0
    in_stop = False
    for k in range(2):
        xa = pparams[BP_X_ACT + k]
        d = z + xa * th
        f = 0.0
        if d > travel:
            f = -pparams[RP_KSTOP] * (d - travel) - pparams[RP_CSTOP] * (vz + xa * vth)
            in_stop = True
        elif d < -travel:
            f = -pparams[RP_KSTOP] * (d + travel) - pparams[RP_CSTOP] * (vz + xa * vth)
            in_stop = True
        if real:
            fb = pparams[RP_FB]
            f -= min(max(pstate[m - 2 + k], -fb), fb)
        f_unit = -0.5 * pparams[RP_FC] * pstate[misc + BX_W + k]
        fz += f + f_unit
        mt += xa * f + pparams[BP_X_SUS + k] * f_unit
    if real:
        fg = -pparams[RP_FG] * pstate[misc + RX_WG]
        fz += fg
        mt += pparams[BP_X_GUIDE] * fg
    return fz, mt, in_stop


@cached_kernel(fastmath=_FASTMATH, inline="always")
def _dahl(w, v, delta, dt):
    """The Dahl state after a step at velocity ``v`` (exact for constant v)."""
    sgn = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
    return sgn + (w - sgn) * math.exp(-abs(v) / delta * dt)


@cached_kernel(fastmath=_FASTMATH, inline="always")
def _substeps(pstate, pparams, m, misc):
    """Advance the linear part, the friction and the thermal states over one sample; return
    whether an end stop was touched."""
    mz = m + N_INPUTS
    xn = misc + BX_NMISC
    nsub = int(pparams[RP_NSUB])
    dt = pparams[RP_DT] / nsub
    o_g = BP_ARRAYS + m * m + m * N_INPUTS
    touched = False
    for _sub in range(nsub):
        fz, mt, in_stop = _nonlinear_load(pstate, pparams, m, misc)
        touched = touched or in_stop
        pstate[m + 4] = fz
        pstate[m + 5] = mt
        for i in range(m):
            row = o_g + i * mz
            s0 = 0.0
            for j in range(mz):
                s0 += pparams[row + j] * pstate[j]
            pstate[xn + i] = s0
        for i in range(m):
            pstate[i] = pstate[xn + i]
        vz = pstate[XS_VZ]
        vth = pstate[XS_VTH]
        for k in range(2):
            iw = misc + BX_W + k
            pstate[iw] = _dahl(pstate[iw], vz + pparams[BP_X_SUS + k] * vth,
                               pparams[RP_DELTA], dt)
            fa = pstate[m - 2 + k]
            ith = misc + BX_TH + k
            pstate[ith] += (fa * fa - pstate[ith]) * (dt / pparams[RP_TAUTH])
        if pparams[RP_REAL] > 0.0:
            iwg = misc + RX_WG
            pstate[iwg] = _dahl(pstate[iwg], vz + pparams[BP_X_GUIDE] * vth,
                                pparams[RP_DELTA_G], dt)
    return touched


@cached_kernel(fastmath=_FASTMATH, inline="always")
def _row_rate(pstate, pparams, m, row):
    """Row ``row`` of A x + B u at the current state and held inputs (continuous)."""
    o_a = BP_ARRAYS
    o_b = o_a + m * m
    s = 0.0
    for j in range(m):
        s += pparams[o_a + row * m + j] * pstate[j]
    for j in range(N_INPUTS):
        s += pparams[o_b + row * N_INPUTS + j] * pstate[m + j]
    return s


@cached_kernel(fastmath=_FASTMATH, inline="always")
def _sensors(pstate, pparams, n, m, misc, outputs_out):
    """The five measured accelerations (filtered, noisy, quantised) and the derived heave and
    pitch of the pan centre, in the order of :data:`SENSORS`."""
    a_z = pstate[m]
    a_th = pstate[m + 1]
    qz = _row_rate(pstate, pparams, m, XS_VZ)
    qth = _row_rate(pstate, pparams, m, XS_VTH)
    x_o = pparams[BP_X_OCC]
    noise = pparams[RP_NOISE]
    q = pparams[RP_Q]
    g = np.zeros(6)
    if noise > 0.0:
        for i in range(3):
            g[2 * i], g[2 * i + 1] = gaussian_pair(pstate, misc + RX_RNG)
    measured = np.zeros(5)
    for c in range(5):
        if c < 2:
            xp = pparams[BP_X_SENSOR + c]
            raw = a_z + xp * a_th + qz + xp * qth
        else:
            body = (pparams[RP_PELVIS], pparams[RP_SHOULDER], pparams[RP_HEAD])[c - 2]
            raw = a_z + x_o * a_th + _row_rate(pstate, pparams, m, XS_BODY + n + int(body))
        z1 = misc + BX_AAF + 2 * c
        yv = pparams[RP_AAF] * raw + pstate[z1]
        pstate[z1] = pparams[RP_AAF + 1] * raw - pparams[RP_AAF + 3] * yv + pstate[z1 + 1]
        pstate[z1 + 1] = pparams[RP_AAF + 2] * raw - pparams[RP_AAF + 4] * yv
        yv += noise * g[c]
        if q > 0.0:
            yv = q * np.floor(yv / q + 0.5)
        measured[c] = yv
    outputs_out[0] = measured[0]
    outputs_out[1] = measured[1]
    outputs_out[2] = pparams[BP_HEAVE_W] * measured[0] + pparams[BP_HEAVE_W + 1] * measured[1]
    outputs_out[3] = pparams[BP_PITCH_W] * (measured[0] - measured[1])
    for c in range(3):
        outputs_out[4 + c] = measured[2 + c]


@cached_kernel(fastmath=_FASTMATH)
def bounce_pitch_kernel(pstate, pparams, base, commands, outputs_out):
    """Advance rig-twin-pitch one sample.

    Parameters
    ----------
    pstate : np.ndarray
        Flat float64 plant state (mutated in place).
    pparams : np.ndarray
        Flat float64 plant constants.
    base : np.ndarray
        (2,) base motion of sample n: [heave (m/s^2), pitch (rad/s^2)], held over [n, n+1).
    commands : np.ndarray
        (2,) commands [front, rear] of sample n (the plant's command unit).
    outputs_out : np.ndarray
        Receives the sensors at n+1, in the order of :data:`SENSORS`.
    """
    n = int(pparams[RP_N])
    m = 6 + 2 * n
    misc = m + N_INPUTS
    demand_front = _force_demand(pstate, pparams, misc, 0, commands[0])
    demand_rear = _force_demand(pstate, pparams, misc, 1, commands[1])
    pstate[m] = base[0]
    pstate[m + 1] = base[1]
    pstate[m + 2] = demand_front
    pstate[m + 3] = demand_rear
    if _substeps(pstate, pparams, m, misc):
        pstate[misc + RX_STOP] += 1.0
    for k in range(2):
        pstate[misc + BX_VSTROKE + k] = pstate[XS_VZ] + pparams[BP_X_ACT + k] * pstate[XS_VTH]
    pstate[misc + RX_COUNT] += 1.0
    _sensors(pstate, pparams, n, m, misc, outputs_out)
