"""``fxlms-mc-online``: multichannel narrow-band FXLMS with on-line identification of S_hat.

Every actuator j adds its own auxiliary white noise v_j(n), uniform on [-a, a] (variance
a^2 / 3, ``aux_noise_variance`` in command unit^2, the same for every actuator), from its own
xorshift64* generator (:mod:`design.noise`; seeded with the splitmix64 words of
``noise_seed + j``, so the noises are uncorrelated). The n_err x n_cmd S_hat is identified while
the controller cancels by the multi-input FBLMS of :mod:`sysid.adaptive_multi`
(``mfblms_push_deferred(x = v(n), d = e(n))``: error i's model error e_i - sum_j S_hat_ij * v_j
is shared by its paths), and the filtered references and the step rule of
:mod:`design.controllers.fxlms_mc_kernel` use the current S_hat (refreshed after each block).
A diverged FBLMS, or non-finite taps, restore the off-line S_hat (one watchdog event), as in
``fxlms-online``.

``params`` = the ``fxlms-mc`` params (code 12; its S_hat taps = the off-line S0), then at
X = 18 + 3M + n_err n_cmd L: [X] a, [X+1] reserved, [X+2 : X+9] the multi-input FBLMS params,
[X+9 + 2j], [X+10 + 2j] actuator j's seed words. ``state`` = the ``fxlms-mc`` state, then at Y:
[Y + 2j], [Y + 2j + 1] actuator j's generator, [Y + 2 n_cmd + j] its last noise sample,
[Y + 3 n_cmd + i] the error pushed into the FBLMS (0 on a watchdog sample), then the FBLMS state
at Y + 3 n_cmd + n_err (its weights, the current S_hat, 4 slots later).
Per sample: watchdog check of the errors, noises drawn, FBLMS push, S_hat check after a block,
the narrow-band step through the current S_hat, anti-windup and clip of y_j + v_j per actuator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from design.controllers import fxlms, fxlms_mc, online
from design.controllers import fxlms_mc_kernel as kern
from design.controllers.common import (
    P_NCMD,
    P_NERR,
    S_COUNT,
    S_EVENTS,
    clip,
    header_params,
    trip,
    weights_bad,
)
from design.controllers.registry import ControllerKind, register_controller
from design.noise import next_uniform
from design.plants.base import noise_seed_words
from seatbase.errors import InputError
from seatbase.kernel_cache import cached_kernel
from sysid import adaptive_multi

CODE = 12  # kernel code of fxlms-mc-online (params[0])
FB_HEADER = 4


def online_offsets(m_count: int, n_err: int, n_cmd: int, n_taps: int) -> tuple[int, int]:
    """(X, Y): the on-line blocks in ``params`` and ``state``."""
    return (kern.taps_offset(m_count) + n_err * n_cmd * n_taps,
            kern.state_length(m_count, n_err, n_cmd))


@cached_kernel()
def online_mc_kernel(state, params, errors, reference, frequency_hz, commands_out):
    """Multichannel FXLMS with on-line S_hat (multichannel contract): commands_out <- u."""
    n_err = int(params[P_NERR])
    n_cmd = int(params[P_NCMD])
    m_count = int(params[kern.MC_M])
    n_taps = int(params[kern.MC_L])
    t_init = kern.MC_CH + 3 * m_count
    x_off = t_init + n_err * n_cmd * n_taps
    p = n_err * n_cmd
    y_off = kern.ST_W + 2 * m_count * n_cmd + m_count * (8 + 2 * p) + 6 * p + 2 * n_cmd * n_cmd
    lo = kern.ST_W
    hi = kern.ST_W + 2 * m_count * n_cmd
    state[S_COUNT] += 1.0
    ok = kern.errors_ok(params, errors)
    if not ok:
        trip(state, params, lo, hi)
    v0 = y_off + 2 * n_cmd
    d0 = y_off + 3 * n_cmd
    for j in range(n_cmd):
        state[v0 + j] = params[x_off] * (2.0 * next_uniform(state, y_off + 2 * j) - 1.0)
    for i in range(n_err):
        state[d0 + i] = errors[i] if ok else 0.0
    f_state = d0 + n_err
    adaptive_multi.mfblms_push_deferred(state[f_state:], params[x_off + 2 : x_off + 9],
                                  state[v0 : v0 + n_cmd], state[d0 : d0 + n_err])
    taps0 = f_state + FB_HEADER
    bad = state[f_state + 2] != 0.0
    if state[f_state + 1] != state[kern.ST_VERSION]:  # a block completed: taps changed
        for k in range(p * n_taps):
            if not abs(state[taps0 + k]) < math.inf:
                bad = True
    if bad:
        state[S_EVENTS] += 1.0
        for k in range(p * n_taps):
            state[taps0 + k] = params[t_init + k]
        state[f_state + 2] = 0.0
    version = state[f_state + 1]
    if bad:
        version = -1.0 - state[S_EVENTS]
    kern.mc_narrowband_step(state, params, state, taps0, version, errors, frequency_hz, ok,
                            commands_out)
    if weights_bad(state, params, lo, hi):
        trip(state, params, lo, hi)
        for j in range(n_cmd):
            commands_out[j] = clip(params, state[v0 + j])
        return
    for j in range(n_cmd):
        commands_out[j] += state[v0 + j]
    kern.limit_outputs(state, params, commands_out)


def validate_online_mc(coefficients: dict, n_taps: int, where: str) -> dict:
    """Check the on-line block (as ``fxlms-online``'s; one noise variance for all actuators)."""
    block = coefficients.get("online")
    flat = dict(coefficients, secondary_taps=[0.0] * n_taps)
    if not isinstance(block, dict):
        raise InputError(f"{where}.online: is missing")
    return online.validate_online(flat, where)


def build(coefficients: dict, fs_hz: float, limits: dict, where: str):
    """Return (params, state, weights (lo, hi)) for a ``fxlms-mc-online`` controller."""
    checked = fxlms_mc.validate_mc_narrowband(coefficients, fs_hz, where)
    n_err, n_cmd, n_taps = checked["taps"].shape
    extra = validate_online_mc(coefficients, n_taps, where)
    f_params = adaptive_multi.mfblms_new_params(n_taps, n_cmd, n_err, extra["fblms_step"],
                                          extra["fblms_power_forgetting"],
                                          extra["fblms_error_weight"],
                                          extra["fblms_power_floor"])
    seeds = [w for j in range(n_cmd) for w in noise_seed_words(extra["seed"] + j)]
    params = np.array(header_params(CODE, fs_hz, limits) + fxlms_mc.mc_params(checked)
                      + [extra["half_width"], 0.0] + [float(v) for v in f_params] + seeds)
    f_state = np.zeros(adaptive_multi.mfblms_state_length(n_taps, n_cmd, n_err))
    f_state[FB_HEADER : FB_HEADER + checked["taps"].size] = checked["taps"].ravel()
    state = np.concatenate([fxlms_mc.mc_state(checked), seeds, np.zeros(n_cmd + n_err),
                            f_state])
    x_off, y_off = online_offsets(checked["values"].size, n_err, n_cmd, n_taps)
    assert params[x_off + 2] == n_taps and state.size == y_off + 3 * n_cmd + n_err + f_state.size
    return params, state, fxlms_mc.weights_range(checked["values"].size, n_cmd)


def shat_taps(controller) -> np.ndarray:
    """The current S_hat (n_err, n_cmd, L) inside a ``fxlms-mc-online`` controller's state."""
    n_err, n_cmd = controller.channel_counts
    m_count = int(controller.params[kern.MC_M])
    n_taps = int(controller.params[kern.MC_L])
    _, y_off = online_offsets(m_count, n_err, n_cmd, n_taps)
    lo = y_off + 3 * n_cmd + n_err + FB_HEADER
    return controller.state[lo : lo + n_err * n_cmd * n_taps].reshape(n_err, n_cmd, n_taps)


@dataclass(frozen=True)
class McOnlineOptions(fxlms_mc.McNarrowbandOptions):
    """Options of ``fxlms-mc-online`` (beyond :class:`fxlms_mc.McNarrowbandOptions`).

    Attributes
    ----------
    aux_noise_error_rms : r.m.s. of the auxiliary noises' part of the error through S_hat, at
        the error sensor that gets the most (error unit, default 0.02 m/s^2): the variance is
        rms^2 / max_i sum_jk S_hat_ijk^2.
    aux_noise_variance : the noises' variance itself (command unit^2), instead.
    noise_seed : seed of actuator 0's generator (actuator j: noise_seed + j).
    identification_step : FBLMS step mu0 per block (default that of ``fxlms-online``).
    """

    aux_noise_error_rms: float = 0.02
    aux_noise_variance: float | None = None
    noise_seed: int = 1
    identification_step: float = online.DEFAULT_FBLMS_STEP


def design(secondary, primary, options: McOnlineOptions) -> tuple[dict, dict]:
    """Registry entry: the ``fxlms-mc`` design plus the on-line block."""
    coefficients, notes = fxlms_mc.design(secondary, primary, options)
    taps = np.asarray(coefficients["secondary_taps"])
    energy = float(np.max(np.sum(taps**2, axis=(1, 2))))
    block = online.default_online_block(np.ones(taps.shape[2]), 1.0, options.noise_seed)
    block["aux_noise_variance"] = options.aux_noise_error_rms**2 / energy
    coefficients["online"] = online.with_option_overrides(block, options)
    return coefficients, notes


KIND = register_controller(ControllerKind(
    name="fxlms-mc-online", code=CODE, build=build, design=design, options=McOnlineOptions,
    kernel=online_mc_kernel, uses_reference=False,
    tracks_frequency=lambda options: options.harmonics is not None,
    default_weight_limit=lambda coefficients, options: 10.0 * options.command_limit,
    benchmark_options=lambda scenario, plant, base_rms_m_s2: online.at_plant_noise(
        fxlms.benchmark_options(McOnlineOptions, scenario, plant, base_rms_m_s2), plant),
    coefficients_schema={"allOf": [{"$ref": "#/$defs/narrowband_mc"}, {"required": ["online"]}]},
    description="multichannel narrow-band FXLMS with on-line multi-input FBLMS modelling of S",
    channels="multi",
))
