"""Speed of the CasADi/IPOPT joint fit against scipy.optimize.least_squares, one process.

Both minimise the same least-squares objective, ``0.5 sum r^2`` over the normalised residuals
of the six vertical curves of Table 3.1 (``r = (y_m - y_c) / (|mean y_m| sqrt(N - 2))``, so
``sum_k (1 - GOF_k)^2``), in the same log-parameters, inside the same Table 3.3 bounds, from the
same seeded starts. CasADi: IPOPT (tol 1e-9, as the library's fits) with the AD gradient and
the Gauss-Newton Hessian J^T J of the AD residual Jacobian (per-frequency SX functions mapped
over the frequencies), the symbolic model and solver built once (time counted) and reused
across starts, phase offsets as NLP parameters fixed per solve and re-solved until they settle.
scipy: trust-region reflective ('trf') with 2-point finite differences and its default
tolerances on the numpy model of the library (the phase unwrapped and aligned on every
evaluation). The starts are run alternately (CasADi start i, then scipy start i) so that both
see the same load on a shared machine. The objective of each best result is recomputed with the
same numpy residual function.

The per-frequency value, gradient and Gauss-Newton functions are compiled C cached on disk
(:mod:`fitting.compiled`: built once per machine, like numba's ``cache=True``). The cache is
primed explicitly before timing, so the headline ``speedup`` is the steady state of every run
after the first (warm cache: building = loading the libraries). ``speedup_cold`` is the first run
on a machine: the same solves plus the build timed once into an empty temporary cache (code
generation and gcc included).

Usage: python benchmarks/fit_speed.py [--starts N] [--seed S]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np
from scipy.optimize import least_squares

from fitting.compare import target_data
from fitting.compiled import CACHE_ENV
from fitting.fit import start_points
from fitting.fit_problem import FitProblem
from fitting.models import load_model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    spec = load_model("gan2015-vertical")
    data = target_data("vertical")
    keys, weights = data.keys, (1.0,) * len(data.keys)

    def build() -> FitProblem:
        problem = FitProblem(spec, data, spec.bounds)  # symbolic model and solver, built once
        problem.solver(keys, weights, False, least_squares=True)
        return problem

    saved = os.environ.get(CACHE_ENV)
    with tempfile.TemporaryDirectory() as empty:
        os.environ[CACHE_ENV] = empty
        t0 = time.perf_counter()
        build()
        cold_build_s = time.perf_counter() - t0
    if saved is None:
        del os.environ[CACHE_ENV]
    else:
        os.environ[CACHE_ENV] = saved
    build()  # prime the cache (compiles only if this machine has not yet)
    t0 = time.perf_counter()
    problem = build()
    build_s = time.perf_counter() - t0
    starts = start_points(spec.bounds, problem.names, args.starts, args.seed)

    def objective(x: np.ndarray) -> float:
        r = problem.normalised_residuals(x)
        return 0.5 * float(r @ r)

    casadi_s, scipy_s = build_s, 0.0
    casadi_best, scipy_best, evaluations = np.inf, np.inf, 0
    for x0 in starts:
        t0 = time.perf_counter()
        x, _ = problem.solve(x0, keys, weights, least_squares=True)
        casadi_s += time.perf_counter() - t0
        casadi_best = min(casadi_best, objective(x))

        t0 = time.perf_counter()
        result = least_squares(
            problem.normalised_residuals, x0, bounds=(problem.lbx, problem.ubx),
            method="trf", jac="2-point",
        )
        scipy_s += time.perf_counter() - t0
        evaluations += result.nfev
        scipy_best = min(scipy_best, objective(result.x))

    print(f"starts: {args.starts} (seed {args.seed}), parameters: {len(problem.names)}")
    casadi_cold_s = casadi_s - build_s + cold_build_s
    print(f"casadi/ipopt: {casadi_s:.3f} s (of which building {build_s:.3f} s, warm cache), "
          f"best objective {casadi_best:.6g}")
    print(f"casadi/ipopt, cold cache: {casadi_cold_s:.3f} s (building {cold_build_s:.3f} s)")
    print(f"scipy trf   : {scipy_s:.3f} s, best objective {scipy_best:.6g} "
          f"({evaluations} residual evaluations, Jacobians not counted)")
    print(
        f"speedup={scipy_s / casadi_s:.1f} speedup_cold={scipy_s / casadi_cold_s:.1f} "
        f"objective_casadi={casadi_best:.12g} objective_scipy={scipy_best:.12g}"
    )


if __name__ == "__main__":
    main()
