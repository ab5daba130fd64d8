"""M, C, K of a :class:`fitting.models.ModelSpec` and its frequency responses (numpy, CasADi).

Generalised coordinates: one per body, the translation of an ordinary body or the rotation of
a pendulum body (whose translation is its parent's plus ``length * theta``). With ``B`` the map
from coordinates to body translations, ``M = B^T diag(m) B``, each coupling adds
``k (b_a - b_b)^T (b_a - b_b)`` to K (and c to C), a neck adds its rotational stiffness and the
linearised gravity term to K. With base displacement X0 (complex amplitude), the steady state is
``(K - w^2 M + j w C) q = (k_base + j w c_base) X0`` and

- STHT = head translation / X0 (eq. 3.12, 3.15),
- DPMI = F / (j w X0), APM = F / (-w^2 X0) = DPMI / (j w): complex ratios (eq. 3.13, 3.14,
  3.16, 3.17 print magnitudes only), with F the driving-point force that the supports apply to
  the body through the couplings marked ``driving_point``: ``(k + j w c)(X_support - X_body)``.

:func:`frequency_response` evaluates it with numpy; :func:`response_real` builds the same
response as a real CasADi expression for the fits (:mod:`fitting.fit_problem`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

from fitting.models import BASES, MechanicalSystem, ModelSpec, Term, check_parameters
from seatbase.units import GRAVITY_M_S2


def assemble(spec: ModelSpec, values: Mapping[str, Any], zero: Any = 0.0) -> dict[str, Any]:
    """Assemble M, C, K and the base and output terms as nested lists of scalar expressions.

    Works for floats and for CasADi symbols alike (``values`` maps names to either).

    Parameters
    ----------
    spec : ModelSpec
        The model.
    values : Mapping[str, Any]
        Parameter name -> value (float, SI units) or CasADi symbol.
    zero : Any, optional
        The zero of the scalar type (``0.0`` or a CasADi zero).

    Returns
    -------
    dict of str to list
        ``mass``, ``damping``, ``stiffness`` (n x n lists), ``base_stiffness``,
        ``base_damping`` (n lists: the forcing per unit base displacement/velocity), ``head``
        (n list: head translation per coordinate), ``force`` (list of (k, c, support_row or
        None, body_row) for the driving-point couplings; rows are coordinate-to-translation
        maps).
    """

    def ev(term: Term) -> Any:
        if isinstance(term, float):
            return term
        if isinstance(term, str):
            return values[term]
        total = values[term[0]]
        for name in term[1:]:
            total = total + values[name]
        return total

    n = len(spec.bodies)
    index = {b.name: i for i, b in enumerate(spec.bodies)}
    rows: list[list[Any]] = []
    for i, body in enumerate(spec.bodies):
        row = [zero] * n
        if body.pendulum is None:
            row[i] = 1.0
        rows.append(row)
    for i, body in enumerate(spec.bodies):
        if body.pendulum is not None:
            parent_row = rows[index[body.pendulum.parent]]
            rows[i] = [parent_row[j] for j in range(n)]
            rows[i][i] = ev(body.pendulum.length)

    mass = [[zero] * n for _ in range(n)]
    damping = [[zero] * n for _ in range(n)]
    stiffness = [[zero] * n for _ in range(n)]
    base_k = [zero] * n
    base_c = [zero] * n

    def add_outer(matrix: list[list[Any]], coefficient: Any, u: list[Any]) -> None:
        for a in range(n):
            if _is_zero(u[a]):
                continue
            for b in range(n):
                if not _is_zero(u[b]):
                    matrix[a][b] = matrix[a][b] + coefficient * u[a] * u[b]

    for i, body in enumerate(spec.bodies):
        add_outer(mass, ev(body.mass), rows[i])
        if body.pendulum is not None:
            p = body.pendulum
            stiffness[i][i] = stiffness[i][i] + ev(p.stiffness)
            damping[i][i] = damping[i][i] + ev(p.damping)
            if p.gravity != "none":
                sign = -1.0 if p.gravity == "inverted" else 1.0
                stiffness[i][i] = stiffness[i][i] + sign * ev(body.mass) * ev(p.length) * (
                    GRAVITY_M_S2
                )
    force = []
    for c in spec.couplings:
        k, d = ev(c.stiffness), ev(c.damping)
        body_row = rows[index[c.body]]
        if c.support in BASES:
            u = body_row
            support_row = None
            for a in range(n):
                base_k[a] = base_k[a] + k * u[a]
                base_c[a] = base_c[a] + d * u[a]
        else:
            support_row = rows[index[c.support]]
            u = [body_row[a] - support_row[a] for a in range(n)]
        add_outer(stiffness, k, u)
        add_outer(damping, d, u)
        if c.driving_point:
            force.append((k, d, support_row, body_row))
    return {
        "mass": mass,
        "damping": damping,
        "stiffness": stiffness,
        "base_stiffness": base_k,
        "base_damping": base_c,
        "head": rows[index[spec.head]],
        "force": force,
    }


def _is_zero(value: Any) -> bool:
    return isinstance(value, float | int) and value == 0


def _float_values(spec: ModelSpec, parameters: Mapping[str, float]) -> dict[str, float]:
    check_parameters(spec, parameters, "parameters")
    return {n: float(parameters[n]) for n in spec.parameter_names}


def mechanical_system(spec: ModelSpec, parameters: Mapping[str, float]) -> MechanicalSystem:
    """Assemble the numeric M, C, K (and base coupling, head output) of ``spec``.

    Parameters
    ----------
    spec : ModelSpec
        The model.
    parameters : Mapping[str, float]
        Its parameter values (SI units).

    Returns
    -------
    MechanicalSystem
        The matrices in the model's generalised coordinates (kg, N s/m, N/m).

    Raises
    ------
    InputError
        If a parameter is missing, not finite or negative (:func:`check_parameters`).
    """
    parts = assemble(spec, _float_values(spec, parameters))
    return MechanicalSystem(
        body_names=spec.body_names,
        mass_kg=np.array(parts["mass"], dtype=float),
        damping_n_s_per_m=np.array(parts["damping"], dtype=float),
        stiffness_n_per_m=np.array(parts["stiffness"], dtype=float),
        seat_damping_n_s_per_m=np.array(parts["base_damping"], dtype=float),
        seat_stiffness_n_per_m=np.array(parts["base_stiffness"], dtype=float),
        head_index=spec.body_names.index(spec.head),
        head_output=np.array(parts["head"], dtype=float),
    )


def frequency_response(
    spec: ModelSpec, parameters: Mapping[str, float], frequency_hz: np.ndarray
) -> dict[str, np.ndarray]:
    """Complex STHT (1), DPMI (N s/m) and APM (kg) of ``spec`` at each frequency (vectorised).

    Parameters
    ----------
    spec : ModelSpec
        The model.
    parameters : Mapping[str, float]
        Its parameter values (SI units).
    frequency_hz : np.ndarray
        Frequencies in Hz (positive).

    Returns
    -------
    dict of str to np.ndarray
        ``stht``, ``dpmi`` and ``apm``: complex responses, one per frequency (module docstring).

    Raises
    ------
    InputError
        If a parameter is missing, not finite or negative (:func:`check_parameters`).
    """
    parts = assemble(spec, _float_values(spec, parameters))
    return _response_numpy(parts, np.asarray(frequency_hz, dtype=float))


def _response_numpy(parts: dict[str, Any], frequency_hz: np.ndarray) -> dict[str, np.ndarray]:
    w = 2 * np.pi * frequency_hz
    m = np.array(parts["mass"], dtype=float)
    c = np.array(parts["damping"], dtype=float)
    k = np.array(parts["stiffness"], dtype=float)
    jw = 1j * w[:, None, None]
    a = k[None] + jw * c[None] + jw**2 * m[None]
    b = np.array(parts["base_stiffness"], dtype=float)[None] + 1j * w[:, None] * np.array(
        parts["base_damping"], dtype=float
    )
    q = np.linalg.solve(a, b[..., None])[..., 0]
    head = q @ np.array(parts["head"], dtype=float)
    force = np.zeros_like(w, dtype=complex)
    for kk, cc, support_row, body_row in parts["force"]:
        body = q @ np.array(body_row, dtype=float)
        support = 1.0 if support_row is None else q @ np.array(support_row, dtype=float)
        force = force + (float(kk) + 1j * w * float(cc)) * (support - body)
    dpmi = force / (1j * w)
    return {"stht": head, "dpmi": dpmi, "apm": dpmi / (1j * w)}


def response_real(parts: dict, w: ca.SX) -> ca.SX:
    """Real and imaginary parts of STHT, DPMI, APM at angular frequency ``w`` (6 x 1).

    The complex system ``(K - w^2 M + j w C) q = (k_base + j w c_base)`` is solved by Gaussian
    elimination without pivoting on (real, imaginary) pairs, skipping structural zeros (which
    keeps the expression small). Without pivoting it is safe here: with every body damped, the
    imaginary part ``w C`` is positive definite, so every leading principal minor is nonzero.

    Parameters
    ----------
    parts : dict
        The CasADi terms of :func:`assemble` (``mass``, ``damping``, ``stiffness``,
        ``base_stiffness``, ``base_damping``, ``head``, ``force``).
    w : casadi.SX
        Angular frequency (rad/s).

    Returns
    -------
    casadi.SX
        ``[Re, Im]`` of STHT (1), DPMI (N s/m) and APM (kg), stacked (6 x 1).
    """
    n = len(parts["mass"])
    a = [
        [
            _cx(parts["stiffness"][i][j] - w**2 * parts["mass"][i][j], w * parts["damping"][i][j])
            for j in range(n)
        ]
        for i in range(n)
    ]
    b = [_cx(parts["base_stiffness"][i], w * parts["base_damping"][i]) for i in range(n)]
    for col in range(n):
        pivot = a[col][col]
        for row in range(col + 1, n):
            if _cx_zero(a[row][col]):
                continue
            factor = _cx_div(a[row][col], pivot)
            for j in range(col + 1, n):
                if not _cx_zero(a[col][j]):
                    a[row][j] = _cx_sub(a[row][j], _cx_mul(factor, a[col][j]))
            if not _cx_zero(b[col]):
                b[row] = _cx_sub(b[row], _cx_mul(factor, b[col]))
    q = [(0.0, 0.0)] * n
    for row in reversed(range(n)):
        acc = b[row]
        for j in range(row + 1, n):
            if not _cx_zero(a[row][j]):
                acc = _cx_sub(acc, _cx_mul(a[row][j], q[j]))
        q[row] = _cx_div(acc, a[row][row])

    def combine(row_map: list) -> tuple:
        total = (0.0, 0.0)
        for coefficient, value in zip(row_map, q, strict=True):
            if not (isinstance(coefficient, float | int) and coefficient == 0):
                total = (total[0] + coefficient * value[0], total[1] + coefficient * value[1])
        return total

    stht = combine(parts["head"])
    force = (0.0, 0.0)
    for kk, cc, support_row, body_row in parts["force"]:
        body = combine(body_row)
        support = (1.0, 0.0) if support_row is None else combine(support_row)
        force = _cx_add(force, _cx_mul((kk, w * cc), _cx_sub(support, body)))
    f_re, f_im = force
    # DPMI = F / (j w) ; APM = F / (-w^2)
    return ca.vertcat(stht[0], stht[1], f_im / w, -f_re / w, -f_re / w**2, -f_im / w**2)


def _cx(re, im) -> tuple:
    return (re, im)


def _cx_zero(z: tuple) -> bool:
    return all(isinstance(v, float | int) and v == 0 for v in z) or all(
        isinstance(v, ca.SX) and v.is_zero() for v in z
    )


def _cx_add(x: tuple, y: tuple) -> tuple:
    return (x[0] + y[0], x[1] + y[1])


def _cx_sub(x: tuple, y: tuple) -> tuple:
    return (x[0] - y[0], x[1] - y[1])


def _cx_mul(x: tuple, y: tuple) -> tuple:
    return (x[0] * y[0] - x[1] * y[1], x[0] * y[1] + x[1] * y[0])


def _cx_div(x: tuple, y: tuple) -> tuple:
    d = y[0] * y[0] + y[1] * y[1]
    return ((x[0] * y[0] + x[1] * y[1]) / d, (x[1] * y[0] - x[0] * y[1]) / d)
