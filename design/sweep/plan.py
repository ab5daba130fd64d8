"""Design of experiments: a checked :class:`~design.sweep.spec.Sweep` -> its resolved cases.

``full-factorial``: every combination of the factors' levels, for each controller, over the
factors that apply to it. ``random`` / ``latin-hypercube``: ``samples`` points of the unit
cube, one coordinate a factor (``numpy.random.default_rng(seed)`` / ``scipy.stats.qmc.
LatinHypercube(rng=seed)``), each mapped through the factor (a level index, or the quantile
function of a continuous one), then one case per controller over the factors that apply to it.

A case key is the first 32 hex digits of the SHA-256 of the case's canonical JSON (sorted keys,
shortest round-trip floats), so it names the resolved inputs, not their place in the sweep:
the same inputs give the same key in any sweep, and any change of an input gives another key.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass

import numpy as np
from scipy.stats import qmc

from design.sweep.spec import Sweep


@dataclass(frozen=True)
class Case:
    """One resolved case: its key, its canonical JSON (what a worker runs) and its factor
    column values (None where a factor does not apply to the controller)."""

    key: str
    payload: str
    controller: str
    factors: tuple[tuple[str, object], ...]


@dataclass(frozen=True)
class Plan:
    """The cases of a sweep in order, and a fingerprint of the whole set."""

    cases: tuple[Case, ...]
    fingerprint: str


def case_key(payload: str) -> str:
    """The stable key of a case's canonical JSON."""
    return hashlib.sha256(payload.encode("utf-8")).hexdigest()[:32]


def canonical(case: dict) -> str:
    """Canonical JSON of a case (sorted keys, no spaces, -0.0 written as 0.0)."""
    clean = {k: (0.0 if isinstance(v, float) and v == 0.0 else v) for k, v in case.items()}
    return json.dumps(clean, sort_keys=True, separators=(",", ":"), allow_nan=False)


def make_plan(sweep: Sweep) -> Plan:
    """Resolve every case of ``sweep`` (duplicates, e.g. a controller that ignores a factor in
    a sampled design, are kept once)."""
    base = {"plant": sweep.plant, "scenario": sweep.scenario,
            "seed": 0 if sweep.seed is None else sweep.seed, **dict(sweep.options)}
    points = _points(sweep)
    cases: dict[str, Case] = {}
    for point in points:
        for controller in sweep.controllers:
            inputs = dict(base, controller=controller)
            for factor, u in zip(sweep.factors, point, strict=True):
                if controller in factor.controllers:
                    inputs.update(factor.inputs_at(u))
            payload = canonical(inputs)
            key = case_key(payload)
            if key not in cases:
                columns = tuple((c, inputs.get(c)) for c in sweep.factor_columns)
                cases[key] = Case(key, payload, controller, columns)
    digest = hashlib.sha256()
    for key in sorted(cases):
        digest.update(key.encode())
    digest.update(json.dumps(sweep.factor_columns).encode())
    return Plan(tuple(cases.values()), digest.hexdigest())


def _points(sweep: Sweep):
    """Unit-cube coordinates of the design points, one per factor (level i of n at
    (i + 0.5) / n in a full-factorial design)."""
    if sweep.design == "full-factorial":
        axes = [[(i + 0.5) / len(f.levels) for i in range(len(f.levels))] for f in sweep.factors]
        return list(itertools.product(*axes))
    d = len(sweep.factors)
    if d == 0:
        return [()] * sweep.samples
    if sweep.design == "random":
        u = np.random.default_rng(sweep.seed).random((sweep.samples, d))
    else:
        u = qmc.LatinHypercube(d, rng=np.random.default_rng(sweep.seed)).random(sweep.samples)
    return [tuple(float(x) for x in row) for row in u]
