"""Statistics of a fit's solution: standard errors, correlations and flags of the parameters."""

from __future__ import annotations

import numpy as np

from fitting.fit_problem import FitProblem


def uncertainty(
    problem: FitProblem, x: np.ndarray
) -> tuple[dict[str, float], dict[str, dict[str, float]], dict[str, list[str]]]:
    """Standard errors, correlations and flags from the residual Jacobian at ``x``.

    Residuals are the normalised ones of the GOF (each curve divided by ``|mean| sqrt(N - 2)``),
    so ``cov = s^2 (J^T J)^-1`` with ``s^2 = |r|^2 / (m - n_free)``, in log-parameters, over the
    parameters not on a bound (those are held fixed: standard error 0, flagged). A parameter is
    flagged ``not_identifiable`` when its relative standard error exceeds 100 %.

    Parameters
    ----------
    problem : FitProblem
        The fitted problem (its residuals, Jacobian and log-bounds).
    x : np.ndarray
        The solution's log-parameters, in ``problem.names`` order.

    Returns
    -------
    errors : dict of str to float
        Parameter name -> standard error (SI units of the parameter).
    correlations : dict of str to dict of str to float
        Parameter name -> correlation with each parameter (rounded to 4 decimals).
    flags : dict of str to list of str
        Parameter name -> its flags (``on_lower_bound``, ``on_upper_bound``,
        ``not_identifiable``), only for flagged parameters.
    """
    residual, jac = problem.residual_jacobian(x, problem.reference_phases(x))
    residual = np.asarray(residual).ravel()
    jac = np.asarray(jac)
    names = problem.names
    lower = x <= problem.lbx + 1e-6
    upper = x >= problem.ubx - 1e-6
    free = ~(lower | upper)
    n = len(names)
    cov = np.zeros((n, n))
    if free.any():
        jf = jac[:, free]
        sigma2 = float(residual @ residual) / max(jac.shape[0] - int(free.sum()), 1)
        cov[np.ix_(free, free)] = sigma2 * np.linalg.pinv(jf.T @ jf)
    se_log = np.sqrt(np.maximum(np.diag(cov), 0.0))
    denom = np.where(se_log > 0, se_log, 1.0)
    corr = cov / np.outer(denom, denom)
    np.fill_diagonal(corr, 1.0)
    values = np.exp(x)
    errors, correlations, flags = {}, {}, {}
    for i, name in enumerate(names):
        # delta method: SE(p) = p SE(log p); exact enough for the small SEs that matter
        errors[name] = float(values[i] * se_log[i])
        correlations[name] = {other: round(float(corr[i, j]), 4) for j, other in enumerate(names)}
        flag = []
        if lower[i]:
            flag.append("on_lower_bound")
        if upper[i]:
            flag.append("on_upper_bound")
        if se_log[i] > 1.0:
            flag.append("not_identifiable")
        if flag:
            flags[name] = flag
    return errors, correlations, flags
