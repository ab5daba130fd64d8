"""Feedforward lead-lag plus PI feedback (thesis chapter 6, eq. 6.1, Table 6.2).

    u(n) = G_ff x(n) - (Kp e(n) + Ki I(n)),  G_ff(z) = K (z - Tz) / (z - Tp),  I(n) = I(n-1) + e(n)

with x the base accelerometer (reference) and e the error (convention e = d + S u). The
integrator is frozen at a sample where the command saturates and would grow (anti-windup).

Design rule (``settings`` "rule"), at the design frequency f0 (the first target frequency):
the ideal feedforward is G = -P(f0) / S(f0) (from the identified primary and secondary taps).
A continuous lead-lag Kc (1 + s/wz) / (1 + s/wp) with its phase extremum at f0 supplies
arg G (after taking out a sign so that |phase| <= 80 deg), wz = wm / sqrt(a), wp = wm sqrt(a),
a = (1 + sin phi) / (1 - sin phi), Kc = |G| / sqrt(a); it is discretised by
``scipy.signal.bilinear`` with frequency pre-warping at f0, so G_ff(f0) = G exactly.
PI: Kp = kappa / |S(f0)| with kappa = 0.5, Ki = Kp 2 pi (f0 / 10) / fs (integral corner a
decade below f0); kappa is halved until the loop with the S_hat FIR is stable (roots of
(1 - z^-1) + S_hat(z) (Kp (1 - z^-1) + Ki) inside the unit circle).
``settings`` "table-6.2" uses the thesis's rig values for f0 in 2, 4, 6, 8 Hz as printed;
"section-6.3.2" the values of the five-harmonic test (lead (z - 0.995)/(z - 0.001), gain 800,
P 1, I 0.1). The thesis's gains act on the xPC's volts: with error and reference in another
unit (m/s^2), ``input_v_per_unit`` (V per unit of the inputs) multiplies K, Kp and Ki.

Kind-specific ``params``: [8] K, [9] Tz, [10] Tp, [11] Kp, [12] Ki.
Kind-specific ``state``: [2] x(n-1), [3] feedforward output y_ff(n-1), [4] integrator I.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
import scipy.signal

from design.controllers import rules
from design.controllers.common import (
    P_UMAX,
    clip,
    finite_number,
    first_reference,
    header_params,
    reference_inputs,
    response_at,
    trip,
    weights_bad,
)
from design.controllers.registry import ControllerKind, DesignOptions, register_controller
from seatbase.errors import InputError
from seatbase.kernel_cache import cached_kernel
from seatbase.shipped import dataset_path

CODE = 5  # kernel code of ffpi (params[0])

FF_K, FF_TZ, FF_TP, FF_KP, FF_KI = 8, 9, 10, 11, 12
ST_XPREV, ST_YFF, ST_INT = 2, 3, 4
MAX_PHASE_RAD = math.radians(80.0)
SECTION_6_3_2 = (0.995, 0.001, 800.0, 1.0, 0.1)   # thesis 6.3.2: zero, pole, K, P, I
SETTINGS = ("rule", "table-6.2", "section-6.3.2")


@cached_kernel()
def ffpi_kernel(state, params, errors, reference, frequency_hz, commands_out):
    """Feedforward lead-lag + PI: the kernel (array interface, the (1, 1) case)."""
    commands_out[0] = ffpi_sample(state, params, errors[0], first_reference(reference),
                                 frequency_hz)


@cached_kernel()
def ffpi_sample(state, params, error, reference, frequency_hz):
    """One sample of the feedforward lead-lag + PI: one error in, the limited command out."""
    x, ok = reference_inputs(state, params, error, reference)
    if not ok:
        trip(state, params, ST_XPREV, ST_INT + 1)
    y_ff = params[FF_TP] * state[ST_YFF] + params[FF_K] * (x - params[FF_TZ] * state[ST_XPREV])
    state[ST_XPREV] = x
    state[ST_YFF] = y_ff
    e = error if ok else 0.0
    integral = state[ST_INT] + e
    u = y_ff - (params[FF_KP] * e + params[FF_KI] * integral)
    limit = params[P_UMAX]
    if abs(u) > limit and abs(integral) > abs(state[ST_INT]):
        integral = state[ST_INT]
        u = y_ff - (params[FF_KP] * e + params[FF_KI] * integral)
    state[ST_INT] = integral
    if weights_bad(state, params, ST_XPREV, ST_INT + 1):
        trip(state, params, ST_XPREV, ST_INT + 1)
        return 0.0
    return clip(params, u)


def build(coefficients: dict, fs_hz: float, limits: dict, where: str):
    """Return (params, state, integrator (lo, hi)) for a ``ffpi`` controller."""
    lead = coefficients.get("lead_lag")
    pi = coefficients.get("pi")
    if not isinstance(lead, dict):
        raise InputError(f"{where}.lead_lag: is missing")
    if not isinstance(pi, dict):
        raise InputError(f"{where}.pi: is missing")
    k = finite_number(lead.get("gain"), f"{where}.lead_lag.gain")
    tz = finite_number(lead.get("zero"), f"{where}.lead_lag.zero")
    tp = finite_number(lead.get("pole"), f"{where}.lead_lag.pole")
    if not abs(tp) < 1.0:
        raise InputError(f"{where}.lead_lag.pole: {tp:g} is not inside the unit circle (unstable)")
    kp = finite_number(pi.get("kp"), f"{where}.pi.kp", nonneg=True)
    ki = finite_number(pi.get("ki"), f"{where}.pi.ki", nonneg=True)
    params = np.array([*header_params(CODE, fs_hz, limits), k, tz, tp, kp, ki])
    return params, np.zeros(5), (ST_XPREV, ST_INT + 1)


@functools.cache
def table_6_2() -> dict[float, tuple[float, float, float, float, float]]:
    """Thesis Table 6.2 as printed, from ``datasets/table_6_2_ffpi.csv``: for each design
    frequency (Hz), the lead-lag zero and pole, the feedforward gain, P and I."""
    table = pd.read_csv(dataset_path("table_6_2_ffpi.csv"))
    return {float(r.frequency_hz): (float(r.lead_zero), float(r.lead_pole),
                                    float(r.feedforward_gain), float(r.pi_p), float(r.pi_i))
            for r in table.itertuples(index=False)}


def lead_lag_for(target: complex, f0_hz: float, fs_hz: float) -> tuple[float, float, float]:
    """Return (K, Tz, Tp) of the bilinear (pre-warped) lead-lag with G_ff(f0) = ``target``."""
    sign = 1.0
    phase = float(np.angle(target))
    if abs(phase) > 0.5 * math.pi:
        sign = -1.0
        phase = phase - math.pi if phase > 0 else phase + math.pi
    phase = max(-MAX_PHASE_RAD, min(MAX_PHASE_RAD, phase))
    a = (1.0 + math.sin(phase)) / (1.0 - math.sin(phase))
    wm = 2.0 * fs_hz * math.tan(math.pi * f0_hz / fs_hz)
    wz = wm / math.sqrt(a)
    wp = wm * math.sqrt(a)
    kc = sign * abs(target) / math.sqrt(a)
    b, den = scipy.signal.bilinear([kc * a, kc * a * wz], [1.0, wp], fs=fs_hz)
    return float(b[0]), float(-b[1] / b[0]), float(-den[1])


def pi_loop_stable(taps: np.ndarray, kp: float, ki: float) -> bool:
    """True when u = -(Kp e + Ki sum e) around the S_hat FIR is a stable loop."""
    s = np.asarray(taps, dtype=float)
    poly = np.zeros(s.size + 1)
    poly[0] += 1.0
    poly[1] -= 1.0
    poly[: s.size] += s * (kp + ki)
    poly[1 : s.size + 1] -= s * kp
    poly = np.trim_zeros(poly, "b")
    if poly.size < 2:
        return True
    return bool(np.max(np.abs(np.roots(poly))) < 1.0)


def design_ffpi(secondary, primary, frequencies_hz, *, settings: str = "rule",
                input_v_per_unit: float = 1.0) -> tuple[dict, dict]:
    """Return (coefficients, notes) of a FF+PI controller (see the module docstring).

    ``input_v_per_unit`` (V per unit of error and reference) scales the thesis's settings.
    """
    fs = float(secondary.fs_hz)
    taps = np.asarray(secondary.taps, dtype=float)
    if frequencies_hz is None:
        raise InputError("frequencies_hz: ffpi needs a design frequency")
    f = rules.check_frequencies(frequencies_hz, fs, "frequencies_hz")
    f0 = float(f[0])
    if settings == "table-6.2":
        rows = table_6_2()
        if f0 not in rows:
            printed = ", ".join(f"{f:g}" for f in rows)
            raise InputError(f"frequencies_hz: Table 6.2 has no row for {f0:g} Hz ({printed})")
        tz, tp, k, kp, ki = rows[f0]
        notes = {"rule": "thesis Table 6.2 (rig values as printed)"}
    elif settings == "section-6.3.2":
        tz, tp, k, kp, ki = SECTION_6_3_2
        notes = {"rule": "thesis 6.3.2 five-harmonic settings (as printed)"}
    elif settings == "rule":
        if primary is None:
            raise InputError("primary: ffpi needs --primary (the feedforward is -P/S)")
        if float(primary.fs_hz) != fs:
            raise InputError("primary: fs_hz differs from the secondary path's")
        s0 = complex(response_at(taps, fs, f0)[0])
        rules.check_gain(taps, fs, [f0], "frequencies_hz")
        p0 = complex(response_at(np.asarray(primary.taps, dtype=float), fs, f0)[0])
        k, tz, tp = lead_lag_for(-p0 / s0, f0, fs)
        kappa = 0.5
        for _ in range(30):
            kp = kappa / abs(s0)
            ki = kp * 2.0 * math.pi * (f0 / 10.0) / fs
            if pi_loop_stable(taps, kp, ki):
                break
            kappa *= 0.5
        else:
            kp, ki = 0.0, 0.0
        notes = {"rule": "lead-lag matched to -P/S at f0 (bilinear, pre-warped); PI kappa rule",
                 "kappa": kappa, "target_response": [(-p0 / s0).real, (-p0 / s0).imag]}
    else:
        raise InputError(f"settings: must be one of {', '.join(SETTINGS)}, got {settings!r}")
    if settings != "rule":
        scale = finite_number(input_v_per_unit, "input_v_per_unit", positive=True)
        k, kp, ki = k * scale, kp * scale, ki * scale
        notes["input_v_per_unit"] = scale
    coefficients = {
        "design_frequency_hz": f0,
        "settings": settings,
        "lead_lag": {"gain": k, "zero": tz, "pole": tp},
        "pi": {"kp": kp, "ki": ki},
    }
    return coefficients, notes


# ----------------------------------------------------------------------------- registry
@dataclass(frozen=True)
class FfpiOptions(DesignOptions):
    """Design options of the feedforward + PI controller (chapter 6).

    Attributes
    ----------
    frequencies_hz : the design frequency (the first is used).
    settings : "rule" (lead-lag matched to -P/S, PI by the kappa rule), "table-6.2" or
        "section-6.3.2" (the thesis's rig settings).
    input_v_per_unit : V per unit of error and reference for the thesis's settings (their
        gains act on the xPC's volts; 1.0: the inputs are in V).
    """

    frequencies_hz: tuple[float, ...] | None = None
    settings: str = "rule"
    input_v_per_unit: float = 1.0


def design(secondary, primary, options: FfpiOptions) -> tuple[dict, dict]:
    """Registry entry: :func:`design_ffpi` with ``options``."""
    return design_ffpi(secondary, primary, options.frequencies_hz, settings=options.settings,
                       input_v_per_unit=options.input_v_per_unit)


def _default_weight_limit(coefficients: dict, options: FfpiOptions) -> float:
    ki = coefficients["pi"]["ki"]
    return max(1e3 * options.command_limit, 1e3 * options.error_limit,
               10.0 * options.command_limit / ki if ki > 0 else 0.0)


KIND = register_controller(ControllerKind(
    name="ffpi", code=CODE, build=build, design=design, options=FfpiOptions, kernel=ffpi_kernel,
    uses_reference=True, tracks_frequency=lambda options: False,
    default_weight_limit=_default_weight_limit,
    benchmark_options=lambda scenario, plant, base_rms_m_s2: FfpiOptions(
        command_limit=float(plant.command_limit),
        frequencies_hz=tuple(scenario.segments[0].frequencies_hz)),
    coefficients_schema={"$ref": "#/$defs/ffpi"},
    description="feedforward (lead-lag on the base accelerometer) + PI feedback (chapter 6)",
))
