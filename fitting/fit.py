"""Fits of model parameters to measured responses: the multistart driver and its objectives.

Each start is a solve of the CasADi/IPOPT programme of :mod:`fitting.fit_problem`; the
standard errors and correlations come from :mod:`fitting.fit_statistics`. The GOF that is
reported is always recomputed with :func:`fitting.gof.gof_table`, not taken from the NLP.

Objectives: ``mean`` maximises the (weighted) mean GOF of the curves present; ``dominate``
maximises it subject to every GOF being at least the reference value (Table 3.5 by default).
GOF is smooth away from a zero residual, so it is maximised directly.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from fitting.data import FUNCTIONS, ResponseData
from fitting.fit_problem import FitProblem
from fitting.fit_statistics import uncertainty
from fitting.gof import gof_table, mean_gof, reference_gof
from fitting.models import Bound, ModelSpec
from seatbase.errors import InputError

#: Margin (GOF fraction) by which a ``dominate`` fit must exceed each reference value.
DOMINATE_MARGIN = 1e-5


@dataclass(frozen=True)
class FitResult:
    """Result of a fit (parameters in SI units, GOF as fractions)."""

    model: str
    mode: str
    objective: str
    parameters: dict[str, float]
    standard_errors: dict[str, float]
    correlations: dict[str, dict[str, float]]
    flags: dict[str, list[str]]
    gof: dict[str, float | None]
    mean_gof: float
    solver: dict
    reference_gof: dict[str, float | None] | None = None
    per_function: dict[str, dict[str, float]] = field(default_factory=dict)

    def to_json(self, data_path: str, data_sha256: str) -> dict:
        """The FIT.json payload.

        Parameters
        ----------
        data_path : str
            Path of the fitted data file, recorded as ``data.path``.
        data_sha256 : str
            SHA-256 of that file, recorded as ``data.sha256``.

        Returns
        -------
        dict
            The result's fields (``reference_gof`` and ``per_function_parameters`` only when set)
            and the ``data`` block.
        """
        payload = {
            "model": self.model,
            "mode": self.mode,
            "objective": self.objective,
            "parameters": self.parameters,
            "standard_errors": self.standard_errors,
            "correlations": self.correlations,
            "flags": self.flags,
            "gof": self.gof,
            "mean_gof": self.mean_gof,
            "solver": self.solver,
            "data": {"path": data_path, "sha256": data_sha256},
        }
        if self.reference_gof is not None:
            payload["reference_gof"] = self.reference_gof
        if self.per_function:
            payload["per_function_parameters"] = self.per_function
        return payload


def start_points(
    bounds: Mapping[str, Bound], names: Sequence[str], starts: int, seed: int
) -> np.ndarray:
    """Starting points in log space: the initial values, then uniform in the log-bounds.

    Parameters
    ----------
    bounds : Mapping[str, Bound]
        Initial value and bounds of each parameter (SI units).
    names : sequence of str
        The parameters, in the order of the columns.
    starts : int
        Number of starting points.
    seed : int
        Seed of the random starting points.

    Returns
    -------
    np.ndarray
        (starts, len(names)) log-parameters; the first row holds the initial values.
    """
    lower = np.log([bounds[n].lower for n in names])
    upper = np.log([bounds[n].upper for n in names])
    initial = np.log([bounds[n].initial for n in names])
    rng = np.random.default_rng(seed)
    random = lower + (upper - lower) * rng.random((max(starts - 1, 0), len(names)))
    return np.vstack([initial[None], random])[:starts]


def fit_model(
    spec: ModelSpec,
    data: ResponseData,
    bounds: Mapping[str, Bound] | None = None,
    mode: str = "joint",
    objective: str = "mean",
    starts: int = 8,
    seed: int = 0,
    weights: Mapping[str, float] | None = None,
    reference: Mapping[str, float | None] | None = None,
) -> FitResult:
    """Fit ``spec`` to ``data`` (see the module docstring); raise InputError for a bad setting.

    Parameters
    ----------
    spec : ModelSpec
        The body model.
    data : ResponseData
        The measured curves.
    bounds : Mapping[str, Bound] or None, optional
        Initial values and bounds (SI units); None: the model's own.
    mode : str, optional
        ``"joint"`` (all curves at once) or ``"thesis"`` (each function on its own, then the
        parameter sets averaged, section 3.5).
    objective : str, optional
        ``"mean"`` (weighted mean GOF) or ``"dominate"`` (the mean subject to every GOF at
        least its reference; ``joint`` mode only).
    starts : int, optional
        Number of multistart starting points (at least 1).
    seed : int, optional
        Seed of the random starting points.
    weights : Mapping[str, float] or None, optional
        Positive weight per GOF key of ``data`` (1 for a key not given).
    reference : Mapping[str, float or None] or None, optional
        Reference GOF (fractions) of ``dominate``; None: Table 3.5's row of the model.

    Returns
    -------
    FitResult
        Parameters, standard errors, correlations, flags, GOF (recomputed with
        :func:`fitting.gof.gof_table`) and solver statistics.

    Raises
    ------
    InputError
        If the model has no bounds and none are given, a parameter has no bound, ``mode``,
        ``objective`` or their combination is invalid, ``starts`` < 1, or a weight names no
        curve of the data or is not positive.
    """
    bounds = bounds if bounds is not None else spec.bounds
    if bounds is None:
        raise InputError(f"model '{spec.name}' has no bounds: give --bounds CSV")
    missing = [n for n in spec.parameter_names if n not in bounds]
    if missing:
        raise InputError(f"bounds: no bounds for parameter(s) {', '.join(missing)}")
    if mode not in ("joint", "thesis"):
        raise InputError(f"--mode must be 'joint' or 'thesis', not {mode!r}")
    if objective not in ("mean", "dominate"):
        raise InputError(f"--objective must be 'mean' or 'dominate', not {objective!r}")
    if mode == "thesis" and objective != "mean":
        raise InputError("--objective dominate needs --mode joint")
    if starts < 1:
        raise InputError("--starts must be at least 1")
    weights = dict(weights or {})
    for key, value in weights.items():
        if key not in data.keys or not value > 0:
            raise InputError(f"weight {key!r}: not a curve of the data or not positive")
    t0 = time.perf_counter()
    problem = FitProblem(spec, data, bounds)
    x_starts = start_points(bounds, problem.names, starts, seed)
    ref_gof = None
    if mode == "thesis":
        x, info, per_function = _fit_thesis(problem, x_starts)
    elif objective == "mean":
        x, info = _multistart(problem, x_starts, data.keys, weights)
        per_function = {}
    else:
        ref_gof = dict(reference) if reference is not None else reference_gof(spec.name)
        x, info = _fit_dominate(problem, x_starts, weights, ref_gof)
        per_function = {}
    parameters = problem.parameters(x)
    table = gof_table(spec, parameters, data)
    errors, correlations, flags = uncertainty(problem, x)
    solver = {
        "name": "ipopt",
        "status": info["status"],
        "iterations": info["iterations"],
        "wall_s": round(time.perf_counter() - t0, 3),
        "starts": starts,
        "seed": seed,
        "successful_starts": info["successful_starts"],
    }
    return FitResult(
        model=spec.name,
        mode=mode,
        objective=objective,
        parameters=parameters,
        standard_errors=errors,
        correlations=correlations,
        flags=flags,
        gof=table,
        mean_gof=mean_gof(table),
        solver=solver,
        reference_gof=ref_gof,
        per_function=per_function,
    )


def _weights(selection: Sequence[str], weights: Mapping[str, float]) -> tuple[float, ...]:
    return tuple(float(weights.get(k, 1.0)) for k in selection)


def _multistart(problem: FitProblem, x_starts, selection, weights) -> tuple[np.ndarray, dict]:
    """Best of the starts by the real (recomputed) weighted GOF of ``selection``."""
    w = _weights(selection, weights)
    best, best_score, info = None, -np.inf, {"iterations": 0, "successful_starts": 0}
    for x0 in x_starts:
        x, stats = problem.solve(x0, selection, w)
        info["iterations"] += stats["iterations"]
        info["successful_starts"] += int(stats["success"])
        table = gof_table(problem.spec, problem.parameters(x), problem.data)
        score = np.average([table[k] for k in selection], weights=w)
        if score > best_score:
            best, best_score, info["status"] = x, score, stats["status"]
    return best, info


def _fit_thesis(problem: FitProblem, x_starts) -> tuple[np.ndarray, dict, dict]:
    """Section 3.5: fit each function on its own, then average the parameter sets."""
    sets, info = {}, {"iterations": 0, "successful_starts": 0, "status": []}
    for function in FUNCTIONS:
        selection = tuple(k for k in problem.keys if k.startswith(function + "_"))
        if not selection:
            continue
        x, stats = _multistart(problem, x_starts, selection, {})
        info["iterations"] += stats["iterations"]
        info["successful_starts"] += stats["successful_starts"]
        info["status"].append(f"{function}: {stats['status']}")
        sets[function] = problem.parameters(x)
    averaged = {n: float(np.mean([s[n] for s in sets.values()])) for n in problem.names}
    x = np.log([averaged[n] for n in problem.names])
    info["status"] = "; ".join(info["status"])
    return x, info, sets


def _fit_dominate(problem: FitProblem, x_starts, weights, ref_gof) -> tuple[np.ndarray, dict]:
    """Maximise the mean GOF s.t. every GOF >= its reference, from the best mean-fit optima."""
    keys = problem.keys
    lbg = np.array(
        [(ref_gof[k] + DOMINATE_MARGIN) if ref_gof.get(k) is not None else -np.inf for k in keys]
    )
    w = _weights(keys, weights)
    candidates, info = [], {"iterations": 0, "successful_starts": 0}
    for x0 in x_starts:
        x, stats = problem.solve(x0, keys, w)
        info["iterations"] += stats["iterations"]
        candidates.append(x)
    best, best_score, best_status = None, -np.inf, "infeasible"
    fallback, fallback_violation = None, np.inf
    for x0 in candidates:
        x, stats = problem.solve(x0, keys, w, lbg=lbg)
        info["iterations"] += stats["iterations"]
        table = gof_table(problem.spec, problem.parameters(x), problem.data)
        values = np.array([table[k] for k in keys])
        violation = float(np.max(np.maximum(lbg - DOMINATE_MARGIN - values, 0.0)))
        if violation == 0.0:
            info["successful_starts"] += 1
            score = np.average(values, weights=w)
            if score > best_score:
                best, best_score, best_status = x, score, stats["status"]
        elif violation < fallback_violation:
            fallback, fallback_violation = x, violation
    if best is None:
        best, best_status = fallback, f"infeasible (max shortfall {fallback_violation:.4f})"
    info["status"] = best_status
    return best, info
