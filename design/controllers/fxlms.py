"""Narrow-band FXLMS (thesis section 7.7): one two-weight sub-controller per frequency.

Each sub-controller m synthesises x_m0 = sin(2 pi phi_m), x_m1 = cos(2 pi phi_m) from its own
phase accumulator phi_m (cycles, advanced by f_m / fs after each sample, so a change of the
tracked frequency is phase-continuous). The filtered references (eq. 7.26) come from S_hat's
response at f_m, S_hat(f_m) = a_m + j b_m = sum_k s_k exp(-j w_m k), w_m = 2 pi f_m / fs:

    x'_m0 = a_m x_m0 + b_m x_m1,   x'_m1 = a_m x_m1 - b_m x_m0,

which is S_hat applied to the synthesised sinusoids in steady state. The response is recomputed
only when f_m changes or S_hat changes (the on-line FBLMS completes a block), so the per-sample
cost does not grow with the S_hat length. With the error convention e = d + S u the update is
(eq. 7.39/7.40 and 7.48/7.49, erratum applied)

    w_m0 <- (1 - gamma_m) w_m0 - mu_m(n) x'_m0(n) e(n),  w_m1 likewise with x'_m1,
    u(n) = sum_m w_m0 x_m0(n) + w_m1 x_m1(n),

with gamma_m the ``leakage`` (or set by the ``effort_weight``, a penalty on command power:
:mod:`design.controllers.effort`), mu_m(n) = mu_m (absolute, thesis tables) or, normalised (the
default rule of ``rules``), mu_m(n) = alpha_m / (max(|S_hat(f_m)|^2, |S0(f_m)|^2) + floor) with
S0 the off-line S_hat of ``params``. Off-line both are the same; on line the step never exceeds
the off-line rule when the noisy estimate dips, and shrinks when closed-loop bias inflates
|S_hat| near a tone (which would otherwise raise the loop gain until the notch loop goes
unstable). Frequencies are fixed (``mode`` "fixed") or harmonics h_m of the measured
fundamental passed as ``frequency_hz`` (``mode`` "harmonics"; the last valid fundamental is
held while NaN is passed). A sub-controller whose frequency is not in (0, fs/2) outputs nothing
and does not adapt.

Kind-specific ``params`` (after the 8-slot header, M sub-controllers, L S_hat taps)
    [8] M, [9] L, [10] mode (0 fixed, 1 harmonics), [11] normalised (0/1), [12] floor,
    [13] initial fundamental (NaN if none), [14 + 3m] f_m (Hz) or h_m, [15 + 3m] mu_m or alpha_m,
    [16 + 3m] 1 - gamma_m, [14 + 3M : 14 + 3M + L] S_hat taps S0 (taps[0] multiplies x(n)).
Kind-specific ``state`` (after the 2-slot header)
    [2] fundamental in use (Hz, NaN if none), [3] S_hat version the responses belong to (the
    FBLMS block count; 0 off-line), [4 : 4+M] phases phi_m (cycles, [0, 1)),
    [4+M : 4+3M] weights w_m0, w_m1 interleaved, [4+3M + 4m : 4+3M + 4m + 4] a_m, b_m, the
    step mu_m(n) (normalised or absolute) and the frequency they were computed for (NaN: not
    yet), [4+7M + 5m : 4+7M + 5m + 5] the oscillator: sin and cos of the next sample's phase,
    cos w_m, sin w_m and the phase increment f_m / fs.
Per sample and sub-controller, in order: frequency, response refreshed if needed (sums over
k = 0..L-1 of s_k cos(w k) and -s_k sin(w k), the unit phasor rotated by (cos w, sin w) from
k to k + 1, so a refresh costs two trigonometric calls; the step and the rotation are stored
with it), references, filtered references, weight update (unless the watchdog tripped),
output accumulated over m in order, phase advanced. The references come from the rotation
(s, c) <- (s cos w + c sin w, c cos w - s sin w), not from per-sample sin/cos; they are
recomputed from the phase accumulator (sin, cos of 2 pi phi_m) after a refresh and whenever
the sample count is a multiple of ``RESYNC_SAMPLES`` (128), which bounds the rotation's
rounding drift to about 128 ulp. After the step, ``anti_windup``: while the command exceeds
the actuator limit the weights leak in proportion to the excess (the weight update is not
stopped, so the notch keeps tracking, but the weights cannot wind up past what the actuators
deliver). The C runtime follows the same order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from design.controllers import effort, rules
from design.controllers.common import (
    P_FS,
    P_HEADER,
    P_UMAX,
    S_COUNT,
    S_HEADER,
    TWO_PI,
    clip,
    error_ok,
    finite_array,
    finite_number,
    first_reference,
    header_params,
    steps_and_leakage,
    trip,
    weights_bad,
)
from design.controllers.registry import ControllerKind, DesignOptions, register_controller
from design.controllers.weighting import tone_steps
from seatbase.errors import InputError
from seatbase.kernel_cache import cached_kernel

CODE = 1  # kernel code of fxlms (params[0])

NB_M, NB_L, NB_MODE, NB_NORM, NB_FLOOR, NB_F0 = 8, 9, 10, 11, 12, 13
NB_CH = 14
ST_F0, ST_VERSION, ST_PH = 2, 3, 4
RESYNC_SAMPLES = 128.0
ANTI_WINDUP_GAIN = 0.01


def taps_offset(m_count: int) -> int:
    """Index of the first S_hat tap in ``params``."""
    return NB_CH + 3 * m_count


def weights_range(m_count: int) -> tuple[int, int]:
    """(lo, hi) of the adaptive weights in ``state``."""
    return ST_PH + m_count, ST_PH + 3 * m_count


def state_length(m_count: int) -> int:
    """Length of the narrow-band part of the state."""
    return ST_PH + 12 * m_count


@cached_kernel()
def narrowband_step(state, params, taps, t0, version, error, frequency_hz, update):
    """One narrow-band FXLMS sample; current S_hat = taps[t0 : t0 + L] with ``version``."""
    fs = params[P_FS]
    m_count = int(params[NB_M])
    harmonics = params[NB_MODE] != 0.0
    if harmonics and frequency_hz > 0.0 and frequency_hz < math.inf:
        state[ST_F0] = frequency_hz
    f0 = state[ST_F0]
    nyquist = 0.5 * fs
    w_base = ST_PH + m_count
    r_base = ST_PH + 3 * m_count
    o_base = ST_PH + 7 * m_count
    stale = version != state[ST_VERSION]
    resync = state[S_COUNT] % RESYNC_SAMPLES == 0.0
    y = 0.0
    for m in range(m_count):
        pb = NB_CH + 3 * m
        f = params[pb] * f0 if harmonics else params[pb]
        if not (f > 0.0 and f < nyquist):
            continue
        rb = r_base + 4 * m
        wi = w_base + 2 * m
        ob = o_base + 5 * m
        fresh = stale or f != state[rb + 3]
        if fresh:
            _refresh(state, params, taps, t0, m, f, rb, ob)
        phase = state[ST_PH + m]
        if fresh or resync:
            s = math.sin(TWO_PI * phase)
            c = math.cos(TWO_PI * phase)
        else:
            s = state[ob]
            c = state[ob + 1]
        a = state[rb]
        b = state[rb + 1]
        w_s = state[wi]
        w_c = state[wi + 1]
        if update:
            g = state[rb + 2] * error
            keep = params[pb + 2]
            w_s = keep * w_s - g * (a * s + b * c)
            w_c = keep * w_c - g * (a * c - b * s)
            state[wi] = w_s
            state[wi + 1] = w_c
        y += w_s * s + w_c * c
        cd = state[ob + 2]
        sd = state[ob + 3]
        state[ob] = s * cd + c * sd
        state[ob + 1] = c * cd - s * sd
        phase += state[ob + 4]
        if phase >= 1.0:
            phase -= 1.0
        state[ST_PH + m] = phase
    state[ST_VERSION] = version
    return y


@cached_kernel()
def _refresh(state, params, taps, t0, m, f, rb, ob):
    """Response of S_hat (and S0) at f, the step of sub-controller m and its rotation."""
    fs = params[P_FS]
    n_taps = int(params[NB_L])
    s0 = NB_CH + 3 * int(params[NB_M])
    w = TWO_PI * f / fs
    cw = math.cos(w)
    sw = math.sin(w)
    ck = 1.0
    sk = 0.0
    a = 0.0
    b = 0.0
    a0 = 0.0
    b0 = 0.0
    for k in range(n_taps):
        a += taps[t0 + k] * ck
        b -= taps[t0 + k] * sk
        a0 += params[s0 + k] * ck
        b0 -= params[s0 + k] * sk
        nc = ck * cw - sk * sw
        sk = sk * cw + ck * sw
        ck = nc
    state[rb] = a
    state[rb + 1] = b
    p_now = a * a + b * b
    p_init = a0 * a0 + b0 * b0
    mu = params[NB_CH + 3 * m + 1]
    if params[NB_NORM] != 0.0:
        mu = mu / ((p_now if p_now > p_init else p_init) + params[NB_FLOOR])
    state[rb + 2] = mu
    state[rb + 3] = f
    state[ob + 2] = cw
    state[ob + 3] = sw
    state[ob + 4] = f / fs


@cached_kernel()
def anti_windup(state, params, lo, hi, u):
    """Anti-windup: while the command u exceeds the command limit U, leak the weights.

    state[lo:hi] *= 1 - ANTI_WINDUP_GAIN (|u| - U) / |u|, a leakage in proportion to the
    relative excess (0.01 per sample at an excess of 100 %), so the weights stop growing once
    the actuators saturate and shrink until the command fits; nothing changes while |u| <= U.
    """
    limit = params[P_UMAX]
    size = abs(u)
    if size > limit and size < math.inf:
        shrink = 1.0 - ANTI_WINDUP_GAIN * (size - limit) / size
        for i in range(lo, hi):
            state[i] *= shrink


@cached_kernel()
def fxlms_kernel(state, params, errors, reference, frequency_hz, commands_out):
    """Narrow-band FXLMS: the kernel (array interface, the (1, 1) case)."""
    commands_out[0] = fxlms_sample(state, params, errors[0], first_reference(reference),
                                  frequency_hz)


@cached_kernel()
def fxlms_sample(state, params, error, reference, frequency_hz):
    """One sample of the narrow-band FXLMS: one error in, the limited command out."""
    m_count = int(params[NB_M])
    lo = ST_PH + m_count
    hi = ST_PH + 3 * m_count
    state[S_COUNT] += 1.0
    ok = error_ok(params, error)
    if not ok:
        trip(state, params, lo, hi)
    y = narrowband_step(state, params, params, NB_CH + 3 * m_count, 0.0, error, frequency_hz, ok)
    if weights_bad(state, params, lo, hi):
        trip(state, params, lo, hi)
        return 0.0
    anti_windup(state, params, lo, hi, y)
    return clip(params, y)


# --------------------------------------------------------------- coefficients <-> arrays
def narrowband_channels(coefficients: dict, where: str) -> tuple[int, np.ndarray]:
    """Return (mode code, channel values: Hz or harmonic numbers) from the coefficients."""
    mode = coefficients.get("mode")
    if mode == "fixed":
        values = finite_array(coefficients.get("frequencies_hz"), f"{where}.frequencies_hz")
        return 0, values
    if mode == "harmonics":
        values = finite_array(coefficients.get("harmonics"), f"{where}.harmonics")
        if np.any(values <= 0):
            raise InputError(f"{where}.harmonics: harmonic numbers must be > 0")
        return 1, values
    raise InputError(f"{where}.mode: must be 'fixed' or 'harmonics', got {mode!r}")


def validate_narrowband(coefficients: dict, fs_hz: float, where: str) -> dict:
    """Check the narrow-band coefficients (shapes, finiteness, Nyquist); InputError naming it."""
    mode, values = narrowband_channels(coefficients, where)
    m_count = values.size
    if mode == 0:
        rules.check_frequencies(values, fs_hz, f"{where}.frequencies_hz")
    steps, leak = steps_and_leakage(coefficients, m_count, where, "sub-controllers")
    normalised = coefficients.get("step_normalized")
    if not isinstance(normalised, bool):
        raise InputError(f"{where}.step_normalized: must be true or false")
    if normalised and np.any(steps >= 2.0):
        raise InputError(f"{where}.step_sizes: normalised steps must be < 2 (eq. 7.21)")
    floor = finite_number(
        coefficients.get("normalization_floor"), f"{where}.normalization_floor", positive=True
    )
    taps = finite_array(coefficients.get("secondary_taps"), f"{where}.secondary_taps")
    if not np.any(taps):
        raise InputError(f"{where}.secondary_taps: all zero")
    declared = coefficients.get("secondary_tap_count")
    if declared is not None and declared != taps.size:
        raise InputError(
            f"{where}.secondary_taps: has {taps.size} taps, secondary_tap_count says {declared}"
        )
    f0 = coefficients.get("fundamental_hz")
    f0 = math.nan if f0 is None else finite_number(f0, f"{where}.fundamental_hz", positive=True)
    if mode == 0 and not normalised:
        rules.check_narrowband_steps(steps, taps, fs_hz, values, f"{where}.step_sizes")
    return {"mode": mode, "values": values, "steps": steps, "keep": 1.0 - leak,
            "normalised": normalised, "floor": floor, "taps": taps, "f0": f0}


def narrowband_params(checked: dict) -> list[float]:
    """The kind-specific params slots of a narrow-band controller (layout in the docstring)."""
    values = checked["values"]
    out = [float(values.size), float(checked["taps"].size), float(checked["mode"]),
           1.0 if checked["normalised"] else 0.0, checked["floor"], checked["f0"]]
    for v, mu, keep in zip(values, checked["steps"], checked["keep"], strict=True):
        out += [float(v), float(mu), float(keep)]
    return out + [float(t) for t in checked["taps"]]


def narrowband_state(checked: dict) -> np.ndarray:
    """A fresh narrow-band state (zero weights and histories, phases at 0)."""
    m_count = checked["values"].size
    state = np.zeros(state_length(m_count))
    state[ST_F0] = checked["f0"]
    state[ST_PH + 3 * m_count + 3 : ST_PH + 7 * m_count : 4] = np.nan  # responses not computed yet
    return state


def build(coefficients: dict, fs_hz: float, limits: dict, where: str):
    """Return (params, state, weights (lo, hi)) for a ``fxlms`` controller."""
    checked = validate_narrowband(coefficients, fs_hz, where)
    params = np.array(header_params(CODE, fs_hz, limits) + narrowband_params(checked))
    assert params.size == P_HEADER + 6 + 3 * checked["values"].size + checked["taps"].size
    state = narrowband_state(checked)
    assert state.size >= S_HEADER
    return params, state, weights_range(checked["values"].size)


# ----------------------------------------------------------------------------- design
DEFAULT_LEAKAGE = 1e-6


def _design_frequencies(frequencies_hz, harmonics, fundamental_hz, taps, fs):
    """(design frequencies or None, the option they come from, number of sub-controllers)."""
    if (frequencies_hz is None) == (harmonics is None):
        raise InputError("frequencies_hz: give either frequencies or harmonics (exactly one)")
    if frequencies_hz is not None:
        design_f = rules.check_frequencies(frequencies_hz, fs, "frequencies_hz")
        field = "frequencies_hz"
    else:
        h = np.atleast_1d(np.asarray(harmonics, dtype=float))
        if h.size == 0 or not np.all(np.isfinite(h)) or np.any(h <= 0):
            raise InputError("harmonics: harmonic numbers must be finite and > 0")
        if fundamental_hz is not None:
            design_f = rules.check_frequencies(h * float(fundamental_hz), fs, "harmonics")
        else:
            design_f = None
        field = "harmonics"
    if design_f is not None:
        rules.check_gain(taps, fs, design_f, field)
    m_count = design_f.size if design_f is not None else np.atleast_1d(harmonics).size
    return design_f, m_count


def _step_sizes(step_size, design_f, m_count, taps, fs, time_constant_s, peak2):
    """(steps, normalised, rule text) by the default rule, a thesis table or the user's."""
    if step_size is None:
        alpha = rules.alpha_for_time_constant(time_constant_s, fs)
        rule = ("normalised: mu_k = alpha / |S_hat(f_k)|^2, alpha = 2/(tau fs), "
                f"tau = {time_constant_s:g} s")
        return np.full(m_count, alpha), True, rule
    if isinstance(step_size, str):
        if design_f is None:
            raise InputError("step_size: a thesis table needs fixed frequencies")
        steps = rules.thesis_steps(step_size, design_f)
        rule = f"thesis {step_size}"
    else:
        steps = np.atleast_1d(np.asarray(step_size, dtype=float))
        rule = "absolute step sizes given by the user"
    if design_f is None:
        bound = 2.0 / peak2
        if np.any(steps >= bound) or np.any(steps <= 0):
            raise InputError(
                f"step_size: above the eq. 7.21 stability bound 2/max|S_hat|^2 = {bound:.3g}"
            )
        steps = np.full(m_count, steps[0]) if steps.size == 1 else steps
    else:
        steps = rules.check_narrowband_steps(steps, taps, fs, design_f, "step_size")
    return steps, False, rule


def design_narrowband(
    secondary,
    frequencies_hz=None,
    harmonics=None,
    step_size=None,
    *,
    fundamental_hz=None,
    time_constant_s: float = rules.DEFAULT_TIME_CONSTANT_S,
    leakage: float = DEFAULT_LEAKAGE,
    effort_weight: float | None = None,
    comfort_weighting: str | None = None,
) -> tuple[dict, dict]:
    """Return (coefficients, design notes) of a narrow-band FXLMS on ``secondary``'s taps.

    ``step_size``: None (the rule of ``rules``: normalised, alpha = 2 / (tau fs)), a number or
    one number per frequency (absolute mu, checked against eq. 7.21), or a thesis table name.
    ``effort_weight``: None (the weights leak by ``leakage`` per sample) or rho >= 0, a
    penalty on command power that sets the leakage (:mod:`design.controllers.effort`; needs
    the design frequencies, and ``leakage`` left at its default).

    ``comfort_weighting`` (ISO 2631-1 name): per-tone weights |W(f_k)| on the error
    (:func:`design.controllers.weighting.tone_steps`); with one error sensor a tone's optimum
    is its full cancellation, so only its convergence changes (tau / |W(f_k)|^2).
    """
    fs = float(secondary.fs_hz)
    taps = np.asarray(secondary.taps, dtype=float)
    if taps.size == 0:
        raise InputError("secondary: the path has no taps")
    design_f, m_count = _design_frequencies(frequencies_hz, harmonics, fundamental_hz, taps, fs)
    grid = np.linspace(0.0, 0.5 * fs, 2049)
    peak2 = float(np.max(rules.secondary_gain(taps, fs, grid))) ** 2
    steps, normalised, rule = _step_sizes(step_size, design_f, m_count, taps, fs,
                                          time_constant_s, peak2)
    steps, tone_weights, rule = tone_steps(comfort_weighting, steps, normalised, design_f,
                                           taps, fs, rule)
    leak, effort_notes = effort.narrowband_leakage(leakage, DEFAULT_LEAKAGE, effort_weight,
                                                   steps, normalised, design_f, taps, fs)
    coefficients = {
        "mode": "fixed" if frequencies_hz is not None else "harmonics",
        "step_normalized": normalised,
        "step_sizes": steps,
        "normalization_floor": 1e-4 * peak2,
        "leakage": leak,
        "secondary_tap_count": int(taps.size),
        "secondary_taps": taps,
        "fundamental_hz": None if fundamental_hz is None else float(fundamental_hz),
        "comfort_weighting": comfort_weighting,
        "tone_weights": tone_weights,
    }
    if frequencies_hz is not None:
        coefficients["frequencies_hz"] = design_f
    else:
        coefficients["harmonics"] = np.atleast_1d(np.asarray(harmonics, dtype=float))
    notes = {"step_rule": rule, **effort_notes}
    if design_f is not None:
        gain = rules.secondary_gain(taps, fs, design_f)
        notes["design_frequencies_hz"] = design_f
        notes["secondary_gain_at_frequencies"] = gain
        notes["eq_7_21_bound"] = 2.0 / gain**2
        notes["absolute_steps"] = steps / gain**2 if normalised else steps
    return coefficients, notes


# ----------------------------------------------------------------------------- registry
@dataclass(frozen=True)
class NarrowbandOptions(DesignOptions):
    """Design options of the narrow-band FXLMS (section 7.7).

    Attributes
    ----------
    frequencies_hz : fixed target frequencies (Hz), or
    harmonics : harmonic numbers of a measured fundamental (``frequency_hz`` at run time).
    fundamental_hz : nominal fundamental (Hz) for checks until a measurement arrives.
    step_size : None (the rule of :mod:`rules`), a number or one per target (absolute mu,
        checked against eq. 7.21), or a thesis table name (``rules.thesis_step_sizes()``).
    time_constant_s : convergence time constant of the default rule (s).
    leakage : weight leakage per sample (when ``effort_weight`` is None).
    effort_weight : None, or the weight rho (dimensionless, >= 0) of command power in the
        cost E[e^2] + rho min|S_hat(f_k)|^2 E[u^2]; it sets the leakage (the same weight as
        :class:`design.controllers.lqg.LqgOptions`'s).
    comfort_weighting : None or an ISO 2631-1 weighting name ("Wk", ...): per-tone weights
        |W(f_k)| on the error (steps times |W(f_k)|^2; see :func:`design_narrowband`).
    """

    frequencies_hz: tuple[float, ...] | None = None
    harmonics: tuple[float, ...] | None = None
    fundamental_hz: float | None = None
    step_size: float | tuple[float, ...] | str | None = None
    time_constant_s: float = rules.DEFAULT_TIME_CONSTANT_S
    leakage: float = DEFAULT_LEAKAGE
    effort_weight: float | None = None
    comfort_weighting: str | None = None


def design(secondary, primary, options: NarrowbandOptions) -> tuple[dict, dict]:
    """Registry entry: :func:`design_narrowband` with ``options``."""
    return design_narrowband(secondary, options.frequencies_hz, options.harmonics,
                             options.step_size, fundamental_hz=options.fundamental_hz,
                             time_constant_s=options.time_constant_s, leakage=options.leakage,
                             effort_weight=options.effort_weight,
                             comfort_weighting=options.comfort_weighting)


def benchmark_options(options_type, scenario, plant, base_rms_m_s2: float):
    """Targets of a scenario's first segment (or its harmonics of the tracked fundamental),
    at the plant's command limit."""
    command_limit = float(plant.command_limit)
    first = scenario.segments[0].frequencies_hz
    if scenario.harmonics is not None:
        return options_type(command_limit=command_limit, harmonics=tuple(scenario.harmonics),
                            fundamental_hz=first[0] / scenario.harmonics[0])
    return options_type(command_limit=command_limit, frequencies_hz=tuple(first))


KIND = register_controller(ControllerKind(
    name="fxlms", code=CODE, build=build, design=design, options=NarrowbandOptions,
    kernel=fxlms_kernel, uses_reference=False,
    tracks_frequency=lambda options: options.harmonics is not None,
    default_weight_limit=lambda coefficients, options: 10.0 * options.command_limit,
    benchmark_options=lambda *args: benchmark_options(NarrowbandOptions, *args),
    coefficients_schema={"$ref": "#/$defs/narrowband"},
    description="narrow-band FXLMS on an off-line S_hat (thesis 7.7)",
))
