"""The ``fxlms-mc`` kind: multichannel narrow-band FXLMS on an off-line S_hat (n_err, n_cmd, L).

Kernel and flat layouts: :mod:`design.controllers.fxlms_mc_kernel`; step rules, conditioning,
stability check and the least-squares optimum: :mod:`design.controllers.mimo_rules`.
Coefficients (CONTROLLER.json): the narrow-band targets of ``fxlms`` (``mode``,
``frequencies_hz`` or ``harmonics``, ``fundamental_hz``, ``leakage``), ``step_rule``
("newton", "normalised" or "absolute"), ``step_sizes`` (alpha of the rule, or absolute mu),
``regularization``, ``normalization_floor``, ``error_count``, ``command_count``,
``secondary_tap_count`` and ``secondary_taps`` (nested n_err x n_cmd x L). The document's
``channels`` block names the errors and the commands (its counts must agree with the taps).
The design's secondary path is any object with ``taps`` (n_err, n_cmd, L) and ``fs_hz`` (and
optionally ``inputs``/``outputs`` names), e.g. :class:`sysid.mimo.MimoPath`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from design.controllers import fxlms, mimo_rules, rules
from design.controllers import fxlms_mc_kernel as kern
from design.controllers.common import finite_number, header_params, steps_and_leakage
from design.controllers.registry import ControllerKind, DesignOptions, register_controller
from seatbase.errors import InputError
from sysid import iso2631

CODE = kern.CODE


def _target_frequencies(mode: int, values: np.ndarray, f0: float) -> np.ndarray | None:
    """The fixed targets, or the harmonics of the nominal fundamental (None if none given)."""
    if mode == 0:
        return values
    return None if math.isnan(f0) else values * f0


def validate_mc_narrowband(coefficients: dict, fs_hz: float, where: str) -> dict:
    """Check the ``fxlms-mc`` coefficients; InputError (one line) naming the field."""
    mode, values = fxlms.narrowband_channels(coefficients, where)
    m_count = values.size
    if mode == 0:
        rules.check_frequencies(values, fs_hz, f"{where}.frequencies_hz")
    steps, leak = steps_and_leakage(coefficients, m_count, where, "tones")
    rule = coefficients.get("step_rule")
    if rule not in kern.RULE_CODES:
        raise InputError(f"{where}.step_rule: must be one of {', '.join(kern.RULE_CODES)}, "
                         f"got {rule!r}")
    if rule != "absolute" and np.any(steps >= 2.0):
        raise InputError(f"{where}.step_sizes: the {rule} rule's alpha must be < 2")
    regularization = finite_number(coefficients.get("regularization"),
                                   f"{where}.regularization", nonneg=True)
    floor = finite_number(coefficients.get("normalization_floor"),
                          f"{where}.normalization_floor", positive=True)
    taps = mimo_rules.declared_taps(coefficients, where)
    f0 = coefficients.get("fundamental_hz")
    f0 = math.nan if f0 is None else finite_number(f0, f"{where}.fundamental_hz", positive=True)
    targets = _target_frequencies(mode, values, f0)
    if targets is not None:
        mimo_rules.check_conditioning(taps, fs_hz, targets, f"{where}.secondary_taps")
        if rule == "absolute":
            mimo_rules.check_stability(taps, taps, fs_hz, targets, steps, rule, regularization,
                                         floor, f"{where}.step_sizes")
    return {"mode": mode, "values": values, "steps": steps, "keep": 1.0 - leak, "rule": rule,
            "regularization": regularization, "floor": floor, "taps": taps, "f0": f0}


def mc_params(checked: dict) -> list[float]:
    """The kind-specific params slots (layout in :mod:`design.controllers.fxlms_mc_kernel`)."""
    n_err, n_cmd, n_taps = checked["taps"].shape
    out = [float(n_err), float(n_cmd), float(checked["values"].size), float(n_taps),
           float(checked["mode"]), float(kern.RULE_CODES[checked["rule"]]),
           checked["regularization"], checked["floor"], checked["f0"], 0.0]
    for v, mu, keep in zip(checked["values"], checked["steps"], checked["keep"], strict=True):
        out += [float(v), float(mu), float(keep)]
    return out + [float(t) for t in checked["taps"].ravel()]


def mc_state(checked: dict) -> np.ndarray:
    """A fresh ``fxlms-mc`` state (zero weights, phases 0, responses not computed yet)."""
    n_err, n_cmd, _ = checked["taps"].shape
    m_count = checked["values"].size
    state = np.zeros(kern.state_length(m_count, n_err, n_cmd))
    state[kern.ST_F0] = checked["f0"]
    b0 = kern.ST_W + 2 * m_count * n_cmd
    block = kern.tone_block(n_err, n_cmd)
    state[b0 + 6 : b0 + m_count * block : block] = np.nan
    return state


def weights_range(m_count: int, n_cmd: int) -> tuple[int, int]:
    """(lo, hi) of the adaptive weights in the state."""
    return kern.ST_W, kern.ST_W + 2 * m_count * n_cmd


def build(coefficients: dict, fs_hz: float, limits: dict, where: str):
    """Return (params, state, weights (lo, hi)) for a ``fxlms-mc`` controller."""
    checked = validate_mc_narrowband(coefficients, fs_hz, where)
    params = np.array(header_params(CODE, fs_hz, limits) + mc_params(checked))
    assert params.size == kern.taps_offset(checked["values"].size) + checked["taps"].size
    return params, mc_state(checked), weights_range(checked["values"].size,
                                                    checked["taps"].shape[1])


# ----------------------------------------------------------------------------- design
def _steps(options, targets, m_count, taps, fs):
    """(rule, steps, rule text) from the options."""
    if options.step_size is not None:
        if targets is None:
            raise InputError("step_size: an absolute step needs fixed frequencies (or "
                             "fundamental_hz)")
        mu = np.atleast_1d(np.asarray(options.step_size, dtype=float))
        mu = np.full(m_count, float(mu[0])) if mu.size == 1 else mu
        if mu.size != m_count or not np.all(np.isfinite(mu)) or np.any(mu <= 0):
            raise InputError(f"step_size: give one positive step or one per tone ({m_count})")
        return "absolute", mu, "absolute step sizes given by the user"
    if options.step_rule not in ("newton", "normalised"):
        raise InputError(f"step_rule: must be 'newton' or 'normalised' (or give step_size), "
                         f"got {options.step_rule!r}")
    alpha = rules.alpha_for_time_constant(options.time_constant_s, fs)
    text = {"newton": "newton: F = S_hat (S_hat^H S_hat + delta I)^-1, delta = "
                      f"{options.regularization:g} trace, mu = alpha",
            "normalised": "normalised: mu = alpha / trace(S_hat^H S_hat)"}[options.step_rule]
    return (options.step_rule, np.full(m_count, alpha),
            f"{text}, alpha = 2/(tau fs), tau = {options.time_constant_s:g} s")


def design_mc_narrowband(secondary, options) -> tuple[dict, dict]:
    """Return (coefficients, design notes) of a ``fxlms-mc`` on ``secondary`` (n_err, n_cmd, L).

    The notes hold, per target, the condition number of S_hat, the eigenvalues of
    S_hat^H S_hat, lambda_eff and the bound of the step rule, and the mode time constants (s).
    """
    fs = float(secondary.fs_hz)
    taps = mimo_rules.check_taps(getattr(secondary, "taps", None), "secondary")
    if (options.frequencies_hz is None) == (options.harmonics is None):
        raise InputError("frequencies_hz: give either frequencies or harmonics (exactly one)")
    if options.frequencies_hz is not None:
        values = rules.check_frequencies(options.frequencies_hz, fs, "frequencies_hz")
        targets = values
    else:
        values = np.atleast_1d(np.asarray(options.harmonics, dtype=float))
        if values.size == 0 or not np.all(np.isfinite(values)) or np.any(values <= 0):
            raise InputError("harmonics: harmonic numbers must be finite and > 0")
        targets = None
        if options.fundamental_hz is not None:
            targets = rules.check_frequencies(values * float(options.fundamental_hz), fs,
                                              "harmonics")
    m_count = values.size
    rule, steps, text = _steps(options, targets, m_count, taps, fs)
    tone_weights = None
    if options.comfort_weighting is not None:
        if targets is None:
            raise InputError("comfort_weighting: needs the design frequencies (frequencies_hz, "
                             "or harmonics with fundamental_hz)")
        tone_weights = iso2631.weighting_gain(options.comfort_weighting, targets)
        steps = steps * tone_weights**2
        text += f"; times |{options.comfort_weighting}(f_k)|^2 (comfort weighting)"
    grid = np.linspace(0.0, 0.5 * fs, 513)
    peak_trace = float(np.max(np.sum(np.abs(mimo_rules.response_matrix(taps, fs, grid)) ** 2,
                                     axis=(1, 2))))
    floor = 1e-6 * peak_trace
    regularization = float(finite_number(options.regularization, "regularization", nonneg=True))
    notes: dict = {"step_rule": text}
    if tone_weights is not None:
        notes.update(comfort_weighting=options.comfort_weighting, tone_weights=tone_weights,
                     objective=f"power of the {options.comfort_weighting}-weighted errors at "
                               "the tones")
    if targets is not None:
        notes["design_frequencies_hz"] = targets
        notes["condition_numbers"] = mimo_rules.check_conditioning(taps, fs, targets,
                                                                     "secondary")
        report = mimo_rules.check_stability(taps, taps, fs, targets, steps, rule,
                                              regularization, floor, "step_size")
        notes["eig_shat_h_shat"] = [np.sort(e.real) for e in report["eig_shat_h_s"]]
        notes["lambda_eff"] = [np.sort(e.real) for e in report["lambda_eff"]]
        notes["step_bound"] = report["step_bound"]
        notes["mode_time_constants_s"] = [np.sort(t) for t in report["mode_time_constants_s"]]
    coefficients = {
        "mode": "fixed" if options.frequencies_hz is not None else "harmonics",
        "step_rule": rule,
        "step_sizes": steps,
        "regularization": regularization,
        "normalization_floor": floor,
        "leakage": np.full(m_count, float(options.leakage)),
        "error_count": int(taps.shape[0]),
        "command_count": int(taps.shape[1]),
        "secondary_tap_count": int(taps.shape[2]),
        "secondary_taps": taps,
        "fundamental_hz": None if options.fundamental_hz is None else float(
            options.fundamental_hz),
    }
    coefficients["frequencies_hz" if options.frequencies_hz is not None else "harmonics"] = values
    return coefficients, notes


@dataclass(frozen=True)
class McNarrowbandOptions(DesignOptions):
    """Design options of the multichannel narrow-band FXLMS.

    Attributes
    ----------
    frequencies_hz, harmonics, fundamental_hz : the targets, as for ``fxlms``.
    step_rule : "newton" (every mode at the time constant, regularised) or "normalised"
        (the trace rule); see :mod:`design.controllers.mimo_rules`.
    step_size : absolute mu (one, or one per tone) instead of a rule; checked against the bound.
    time_constant_s : the rule's convergence time constant tau (s).
    regularization : delta of the newton rule as a fraction of trace(S_hat^H S_hat).
    leakage : weight leakage per sample.
    comfort_weighting : None or an ISO 2631-1 weighting name ("Wk", ...): every error is
        weighted by |W(f_k)| at tone k, so each tone's step is multiplied by |W(f_k)|^2 (the
        gradient of sum_k |W(f_k)|^2 |e_k|^2, as ``fxlms``; the stability check uses the
        weighted steps).
    """

    frequencies_hz: tuple[float, ...] | None = None
    harmonics: tuple[float, ...] | None = None
    fundamental_hz: float | None = None
    step_rule: str = "newton"
    step_size: float | tuple[float, ...] | None = None
    time_constant_s: float = rules.DEFAULT_TIME_CONSTANT_S
    regularization: float = mimo_rules.DEFAULT_REGULARIZATION
    leakage: float = 1e-6
    comfort_weighting: str | None = None


def design(secondary, primary, options: McNarrowbandOptions) -> tuple[dict, dict]:
    """Registry entry: :func:`design_mc_narrowband`."""
    return design_mc_narrowband(secondary, options)


KIND = register_controller(ControllerKind(
    name="fxlms-mc", code=CODE, build=build, design=design, options=McNarrowbandOptions,
    kernel=kern.fxlms_mc_kernel, uses_reference=False,
    tracks_frequency=lambda options: options.harmonics is not None,
    default_weight_limit=lambda coefficients, options: 10.0 * options.command_limit,
    benchmark_options=lambda *args: fxlms.benchmark_options(McNarrowbandOptions, *args),
    coefficients_schema={"$ref": "#/$defs/narrowband_mc"},
    description="multichannel narrow-band FXLMS on an off-line S_hat (n_err x n_cmd)",
    channels="multi",
))
