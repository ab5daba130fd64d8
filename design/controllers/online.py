"""Narrow-band FXLMS with on-line secondary path modelling (thesis sections 7.4.2, 7.5, 7.8).

Auxiliary white noise v(n), uniform on [-a, a] (variance a^2 / 3), is added to the FXLMS
output; S_hat is identified while the controller cancels by the FBLMS kernel of
``sysid.adaptive`` (``fblms_push_deferred(x = v(n), d = e(n))``, its flat state embedded in this
controller's state), and the filtered references are formed through the current S_hat taps.
The noise comes from a xorshift64* generator kept in the state, so the C runtime reproduces it
bit for bit: s ^= s >> 12; s ^= s << 25; s ^= s >> 27; r = s * 0x2545F4914F6CDD1D (mod 2^64);
u = (r >> 11) 2^-53; v = a (2u - 1).

``params`` = the ``fxlms`` params (kind code 2; S_hat taps = the initial, off-line S_hat), then
at X = 14 + 3M + L: [X] a (noise half-width), [X+1] seed high 32 bits, [X+2] seed low 32 bits,
[X+3] reserved, [X+4 : X+9] the FBLMS params of ``sysid.adaptive`` (L, mu0, beta, c, eps).
``state`` = the ``fxlms`` state, then at Y = 4 + 12M: [Y] generator high 32 bits,
[Y+1] low 32 bits, [Y+2] last noise sample, [Y+3] reserved, [Y+4 : ...] the FBLMS state of
``sysid.adaptive`` (its weights, i.e. the current S_hat, at Y+8 : Y+8+L).
Per sample: watchdog check of e, noise drawn, fblms_push_deferred(v, e) (e replaced by 0 if the
watchdog tripped; the model errors are formed at the block end), S_hat checked after each completed
block (non-finite taps or a diverged FBLMS restore the off-line S_hat: one event), the narrow-band
step through the current S_hat (its version is the FBLMS block count, so the responses at the
target frequencies are refreshed after each block), anti-windup of the narrow-band weights on
y + v (``fxlms.anti_windup``), command = clip(y + v).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from design.controllers import fxlms
from design.controllers.common import (
    P_HEADER,
    S_COUNT,
    S_EVENTS,
    clip,
    error_ok,
    finite_number,
    first_reference,
    header_params,
    trip,
    weights_bad,
)
from design.controllers.registry import ControllerKind, register_controller
from design.noise import next_uniform
from seatbase.errors import InputError
from seatbase.kernel_cache import cached_kernel
from sysid import adaptive

CODE = 2  # kernel code of fxlms-online (params[0])

DEFAULT_FBLMS_STEP = 0.003
FBLMS_HEADER = 4  # sysid.adaptive: [0] pos, [1] blocks, [2] diverged, [3] last e'; then weights


@cached_kernel()
def online_kernel(state, params, errors, reference, frequency_hz, commands_out):
    """FXLMS with on-line FBLMS modelling: the kernel (array interface, the (1, 1) case)."""
    commands_out[0] = online_sample(state, params, errors[0], first_reference(reference),
                                   frequency_hz)


@cached_kernel()
def online_sample(state, params, error, reference, frequency_hz):
    """One sample of the FXLMS with on-line FBLMS modelling: the limited command."""
    m_count = int(params[fxlms.NB_M])
    n_taps = int(params[fxlms.NB_L])
    t_init = fxlms.NB_CH + 3 * m_count
    x_off = t_init + n_taps
    y_off = fxlms.ST_PH + 12 * m_count
    lo = fxlms.ST_PH + m_count
    hi = fxlms.ST_PH + 3 * m_count
    state[S_COUNT] += 1.0
    ok = error_ok(params, error)
    if not ok:
        trip(state, params, lo, hi)
    v = params[x_off] * (2.0 * next_uniform(state, y_off) - 1.0)
    state[y_off + 2] = v
    f_state = y_off + 4
    d = error if ok else 0.0
    adaptive.fblms_push_deferred(state[f_state:], params[x_off + 4 : x_off + 9], v, d)
    taps0 = f_state + FBLMS_HEADER
    bad = state[f_state + 2] != 0.0
    if state[f_state + 1] != state[fxlms.ST_VERSION]:  # a block completed: taps changed
        for k in range(n_taps):
            if not abs(state[taps0 + k]) < math.inf:
                bad = True
    if bad:
        state[S_EVENTS] += 1.0
        for k in range(n_taps):
            state[taps0 + k] = params[t_init + k]
        state[f_state + 2] = 0.0
    version = state[f_state + 1]
    if bad:
        version = -1.0 - state[S_EVENTS]  # restored taps: force a refresh of the responses
    y = fxlms.narrowband_step(state, params, state, taps0, version, error, frequency_hz, ok)
    if weights_bad(state, params, lo, hi):
        trip(state, params, lo, hi)
        return clip(params, v)
    fxlms.anti_windup(state, params, lo, hi, y + v)
    return clip(params, y + v)


def validate_online(coefficients: dict, where: str) -> dict:
    """Check the on-line modelling block; InputError naming the field."""
    block = coefficients.get("online")
    if not isinstance(block, dict):
        raise InputError(f"{where}.online: is missing")
    w = f"{where}.online"
    variance = finite_number(block.get("aux_noise_variance"), f"{w}.aux_noise_variance",
                             positive=True)
    seed = block.get("noise_seed")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 < seed < 2**53:
        raise InputError(f"{w}.noise_seed: must be an integer in [1, 2^53), got {seed!r}")
    out = {"half_width": math.sqrt(3.0 * variance), "seed": seed}
    for key, kwargs in (
        ("fblms_step", {"positive": True}),
        ("fblms_power_forgetting", {"nonneg": True}),
        ("fblms_error_weight", {"nonneg": True}),
        ("fblms_power_floor", {"positive": True}),
    ):
        out[key] = finite_number(block.get(key), f"{w}.{key}", **kwargs)
    if out["fblms_power_forgetting"] >= 1.0:
        raise InputError(f"{w}.fblms_power_forgetting: must be in [0, 1)")
    if out["fblms_step"] >= 2.0:
        raise InputError(f"{w}.fblms_step: must be < 2 (normalised LMS bound mu0/2 < 1)")
    n_taps = len(coefficients.get("secondary_taps") or [])
    block_length = block.get("fblms_block_length")
    if block_length != n_taps:
        raise InputError(
            f"{w}.fblms_block_length: {block_length!r} does not equal the {n_taps} S_hat taps"
        )
    if n_taps < 2 or n_taps & (n_taps - 1):
        raise InputError(f"{w}.fblms_block_length: {n_taps} is not a power of two (>= 2)")
    return out


def build(coefficients: dict, fs_hz: float, limits: dict, where: str):
    """Return (params, state, weights (lo, hi)) for a ``fxlms-online`` controller."""
    checked = fxlms.validate_narrowband(coefficients, fs_hz, where)
    extra = validate_online(coefficients, where)
    n_taps = checked["taps"].size
    f_params = adaptive.fblms_new_params(
        n_taps,
        extra["fblms_step"],
        extra["fblms_power_forgetting"],
        extra["fblms_error_weight"],
        extra["fblms_power_floor"],
    )
    seed = extra["seed"]
    params = np.array(
        header_params(CODE, fs_hz, limits)
        + fxlms.narrowband_params(checked)
        + [extra["half_width"], float(seed >> 32), float(seed & 0xFFFFFFFF), 0.0]
        + [float(p) for p in f_params]
    )
    assert params[fxlms.NB_M] == checked["values"].size and params.size > P_HEADER
    f_state = adaptive.fblms_new_state(n_taps)
    f_state[FBLMS_HEADER : FBLMS_HEADER + n_taps] = checked["taps"]
    state = np.concatenate(
        [
            fxlms.narrowband_state(checked),
            [float(seed >> 32), float(seed & 0xFFFFFFFF), 0.0, 0.0],
            f_state,
        ]
    )
    return params, state, fxlms.weights_range(checked["values"].size)


def shat_range(controller_params: np.ndarray) -> tuple[int, int]:
    """(lo, hi) of the current S_hat taps inside a ``fxlms-online`` state."""
    m_count = int(controller_params[fxlms.NB_M])
    n_taps = int(controller_params[fxlms.NB_L])
    lo = fxlms.state_length(m_count) + 4 + FBLMS_HEADER
    return lo, lo + n_taps


def default_online_block(taps: np.ndarray, aux_noise_error_rms: float, noise_seed: int) -> dict:
    """The default on-line modelling settings.

    Noise level: the auxiliary noise is set so that its part of the error has r.m.s.
    ``aux_noise_error_rms`` (error unit) through S_hat: variance = rms^2 / sum(S_hat^2).
    FBLMS: mu0 = 0.003 (per block, the weight error of a bin decays by about 1 - mu0: a time
    constant of about 330 blocks, 43 s with 128 taps at 1 kHz; faster steps let the uncancelled
    vibration corrupt the estimate on the rig twin), power smoothing 0.9, error-power weight c = 10
    (the bins that carry the uncancelled tones get a smaller step; eq. 7.34 taken literally
    normalises by the error power alone, which lets the step grow without bound as the model
    converges and diverges).
    """
    energy = float(np.sum(np.asarray(taps) ** 2))
    return {
        "aux_noise_variance": aux_noise_error_rms**2 / energy,
        "noise_seed": int(noise_seed),
        "fblms_block_length": int(np.asarray(taps).size),
        "fblms_step": DEFAULT_FBLMS_STEP,
        "fblms_power_forgetting": 0.9,
        "fblms_error_weight": 10.0,
        "fblms_power_floor": 1e-12,
    }


# ----------------------------------------------------------------------------- registry
@dataclass(frozen=True)
class OnlineOptions(fxlms.NarrowbandOptions):
    """Design options of FXLMS with on-line secondary-path modelling (section 7.4).

    Attributes (beyond :class:`design.controllers.fxlms.NarrowbandOptions`)
    ----------
    aux_noise_error_rms : r.m.s. of the auxiliary noise's part of the error, through S_hat
        (error unit, default 0.02 m/s^2); its variance is rms^2 / sum(S_hat^2).
    aux_noise_variance : the auxiliary noise's variance itself (command unit^2; e.g. the
        thesis's 0.4 V^2 on the rig), instead of ``aux_noise_error_rms``; None: not used.
    noise_seed : seed of the auxiliary noise generator.
    identification_step : FBLMS step mu0 per block (see :func:`default_online_block`).
    """

    aux_noise_error_rms: float = 0.02
    aux_noise_variance: float | None = None
    noise_seed: int = 1
    identification_step: float = DEFAULT_FBLMS_STEP


def design(secondary, primary, options: OnlineOptions) -> tuple[dict, dict]:
    """Registry entry: the narrow-band design plus the on-line modelling block."""
    coefficients, notes = fxlms.design(secondary, primary, options)
    block = default_online_block(np.asarray(secondary.taps, dtype=float),
                                 options.aux_noise_error_rms, options.noise_seed)
    coefficients["online"] = with_option_overrides(block, options)
    return coefficients, notes


def with_option_overrides(block: dict, options) -> dict:
    """The on-line block with the options' FBLMS step and, when given, their auxiliary-noise
    variance (command unit^2) instead of the default rule's; both checked > 0."""
    block["fblms_step"] = finite_number(options.identification_step, "identification_step",
                                        positive=True)
    if options.aux_noise_variance is not None:
        block["aux_noise_variance"] = finite_number(options.aux_noise_variance,
                                                    "aux_noise_variance", positive=True)
    return block


def with_identification_noise(options: OnlineOptions, variance: float,
                              time_constant_s: float | None = None) -> OnlineOptions:
    """The options at a plant's own (thesis-level) identification noise ``variance``
    (command unit^2) and, when given, the cancellation's time constant for it (the on-line rule
    of :func:`design.controllers.rules.rig_online_time_constant_s`)."""
    options = dataclasses.replace(options, aux_noise_variance=float(variance))
    if time_constant_s is None:
        return options
    return dataclasses.replace(options, time_constant_s=float(time_constant_s))


def at_plant_noise(options: OnlineOptions, plant) -> OnlineOptions:
    """The options at the plant's own on-line identification noise and time constant, when it
    has them (``Plant.online_noise_variance``, ``Plant.online_time_constant_s``: the thesis's
    level and the rig's on-line rule on the validated rig twin)."""
    if plant.online_noise_variance is None:
        return options
    return with_identification_noise(options, plant.online_noise_variance,
                                     plant.online_time_constant_s)


KIND = register_controller(ControllerKind(
    name="fxlms-online", code=CODE, build=build, design=design, options=OnlineOptions,
    kernel=online_kernel, uses_reference=False,
    tracks_frequency=lambda options: options.harmonics is not None,
    default_weight_limit=lambda coefficients, options: 10.0 * options.command_limit,
    benchmark_options=lambda scenario, plant, base_rms_m_s2: at_plant_noise(
        fxlms.benchmark_options(OnlineOptions, scenario, plant, base_rms_m_s2), plant),
    coefficients_schema={"allOf": [{"$ref": "#/$defs/narrowband"}, {"required": ["online"]}]},
    description="narrow-band FXLMS with on-line FBLMS modelling of S (thesis 7.4-7.5)",
))
