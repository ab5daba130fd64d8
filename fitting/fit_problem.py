"""The fit of one model to one dataset as a nonlinear programme in CasADi/IPOPT.

The decision variables are the logarithms of the parameters (bounds become box bounds on them);
every derivative is exact (CasADi automatic differentiation, IPOPT with the exact Hessian).
The response at each frequency is the solution of the real form of the complex linear system
of :mod:`fitting.model_response`, so one symbolic expression covers every model.

Phase branch cut: a model phase is computed as ``ref + atan2(Im(H e^{-j ref}), Re(H e^{-j ref}))``
with ``ref`` the aligned unwrapped phase (see :func:`fitting.gof.aligned_phase_deg`) at the
current iterate, a constant of the NLP. After each solve ``ref`` is recomputed at the solution
and the NLP re-solved until the phases (i.e. their 360-degree offsets) stop changing.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import casadi as ca
import numpy as np

from fitting.compiled import compiled
from fitting.data import FUNCTIONS, ResponseData
from fitting.gof import aligned_phase_deg, model_curves
from fitting.model_response import assemble, frequency_response, response_real
from fitting.models import Bound, ModelSpec

IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "print_time": False,
    "ipopt.sb": "yes",
    "ipopt.max_iter": 400,
    "ipopt.tol": 1e-9,
    "ipopt.acceptable_tol": 1e-6,
}
#: IPOPT tolerance of the least-squares form (the benchmark's objective).
LEAST_SQUARES_TOL = 1e-11
MAX_PHASE_ROUNDS = 6


class FitProblem:
    """Residuals and GOFs of one model on one dataset, built once, reused per start and round.

    The residuals at one frequency (one per curve) and their Jacobian in the log-parameters are
    small SX functions (straight-line code); ``map`` evaluates them over the frequencies inside
    a thin MX graph, so building and every evaluation stay cheap. The 360-degree phase
    references are NLP parameters ``p``, so one solver serves every start and re-solve.
    The least-squares solver (the benchmark's) and the model responses used for the phase
    references run as compiled C cached on disk (:mod:`fitting.compiled`).
    """

    def __init__(self, spec: ModelSpec, data: ResponseData, bounds: Mapping[str, Bound]):
        self.spec = spec
        self.data = data
        self.names = spec.parameter_names
        self.bounds = bounds
        self.keys = data.keys
        self.phase_keys = tuple(k for k in self.keys if k.endswith("phase"))
        n = len(self.names)
        nf = data.frequency_hz.size
        u = ca.SX.sym("u", n)
        w = ca.SX.sym("w")
        ref = ca.SX.sym("ref", len(self.phase_keys))
        measured = ca.SX.sym("measured", len(self.keys))
        scale = ca.SX.sym("scale", len(self.keys))
        values = {name: ca.exp(u[i]) for i, name in enumerate(self.names)}
        response = response_real(assemble(spec, values, zero=0.0), w)
        rows = {"stht": 0, "dpmi": 2, "apm": 4}
        residuals = []
        for i, key in enumerate(self.keys):
            function, part = key.split("_")
            re, im = response[rows[function]], response[rows[function] + 1]
            if part == "mag":
                computed = ca.sqrt(re**2 + im**2)
            else:
                r = ref[self.phase_keys.index(key)]
                rr = ca.cos(np.pi / 180 * r)
                ri = ca.sin(np.pi / 180 * r)
                # H * exp(-j ref): its angle is the model phase relative to ref
                computed = r + 180 / np.pi * ca.atan2(im * rr - re * ri, re * rr + im * ri)
            residuals.append((measured[i] - computed) / scale[i])
        residual = ca.vertcat(*residuals)
        inputs = [u, w, ref, measured, scale]
        point = ca.Function("residual_point", inputs, [residual])
        jacobian = ca.jacobian(residual, u)
        point_jac = ca.Function("residual_point_jac", inputs, [jacobian])
        self._point_sx = (inputs, residual, jacobian)
        # symbolic NLP variables: x (MX) and the phase references p = vec(ref) (MX)
        self.u = ca.MX.sym("u", n)
        self.ref = ca.MX.sym("ref", len(self.phase_keys), nf)
        args = [
            self.u,
            ca.DM(2 * np.pi * data.frequency_hz).T,
            self.ref,
            ca.DM(np.array([data.curves[k] for k in self.keys])),
            ca.DM([abs(float(np.mean(data.curves[k]))) * np.sqrt(nf - 2) for k in self.keys]),
        ]
        self._point_args = args
        # the complex responses at x for the phase references (compiled: several times faster
        # than the numpy model, and called twice per solve)
        response_point = compiled(ca.Function("fit_response", [u, w], [response]))
        self._response = response_point.map(nf)
        #: residual matrix, one row per curve, one column per frequency
        self.residual_matrix = point.map(nf)(*args)
        #: its Jacobian, one row per curve, [d r(f_1)/du, ..., d r(f_nf)/du] side by side
        self.jacobian_blocks = point_jac.map(nf)(*args)
        self.gof_expr = 1 - ca.sqrt(ca.sum2(self.residual_matrix**2))
        self.lbx = np.log([bounds[nm].lower for nm in self.names])
        self.ubx = np.log([bounds[nm].upper for nm in self.names])
        self._solvers: dict = {}

    def _stacked(self, index: Sequence[int], scale: np.ndarray) -> tuple[ca.MX, ca.MX]:
        """Residual vector (curve-major) of the curves ``index``, each scaled, and its Jacobian."""
        weight = ca.diag(ca.DM(scale))
        residual = ca.mtimes(weight, self.residual_matrix[list(index), :])
        blocks = ca.mtimes(weight, self.jacobian_blocks[list(index), :])
        # blocks.T is (n nf) x k; column-major reshape to n x (nf k) gives J^T, curve-major
        jac_t = ca.reshape(blocks.T, self.u.numel(), -1)
        return ca.vec(residual.T), jac_t.T

    def residual_jacobian(self, x: np.ndarray, ref: np.ndarray) -> tuple[ca.DM, ca.DM]:
        """Normalised residuals and their Jacobian in log-parameters (AD) at ``x``.

        Parameters
        ----------
        x : np.ndarray
            Log-parameters (natural logarithm of the SI values), in ``names`` order.
        ref : np.ndarray
            Phase references (deg), one row per phase key, one column per frequency.

        Returns
        -------
        tuple of casadi.DM
            The residual vector (curve-major, unweighted) and its Jacobian d r / d x.
        """
        if "jacobian" not in self._solvers:
            index = range(len(self.keys))
            residual, jac = self._stacked(index, np.ones(len(self.keys)))
            self._solvers["jacobian"] = ca.Function(
                "residual_jacobian", [self.u, self.ref], [residual, jac]
            )
        return self._solvers["jacobian"](x, ref)

    def solver(
        self,
        selection: tuple[str, ...],
        weights: tuple[float, ...],
        constrained: bool,
        least_squares: bool = False,
    ):
        """IPOPT solver maximising the weighted mean GOF of ``selection`` (cached).

        With ``least_squares`` it minimises ``0.5 sum_k w_k (1 - GOF_k)^2`` instead, i.e. half
        the weighted sum of squared normalised residuals (the form a least-squares solver uses),
        with IPOPT given the Gauss-Newton Hessian ``J^T J`` of the AD residual Jacobian ``J``.

        Parameters
        ----------
        selection : tuple of str
            The GOF keys in the objective.
        weights : tuple of float
            One weight per key of ``selection`` (normalised to sum 1 for the mean GOF).
        constrained : bool
            Add every curve's GOF as a constraint ``g`` (bounds given at solve time).
        least_squares : bool, optional
            Use the least-squares form (tolerance :data:`LEAST_SQUARES_TOL`).

        Returns
        -------
        casadi.Function
            The IPOPT ``nlpsol`` of x (log-parameters) and p (the phase references).

        Raises
        ------
        ValueError
            If both ``least_squares`` and ``constrained`` are set.
        """
        key = (selection, weights, constrained, least_squares)
        if key not in self._solvers:
            index = [self.keys.index(k) for k in selection]
            wv = np.asarray(weights) / np.sum(weights)
            options = dict(IPOPT_OPTIONS)
            p = ca.vec(self.ref)
            if least_squares:
                if constrained:
                    raise ValueError("least-squares fits are unconstrained")
                # converged to where a least-squares solver's own tolerances stop (scipy's
                # trf at its defaults lands about 5e-10 lower than IPOPT at tol 1e-9)
                options["ipopt.tol"] = LEAST_SQUARES_TOL
                weight = np.zeros(len(self.keys))
                weight[index] = np.sqrt(weights)
                functions = self._least_squares_functions(weight)
                objective = functions["value"](self.u, p)
                options["grad_f"] = ca.Function(
                    "nlp_grad_f", [self.u, p], functions["gradient"](self.u, p),
                    ["x", "p"], ["f", "grad_f_x"],
                )
                options["hess_lag"] = _gauss_newton_hessian(functions["gauss_newton"], self.u, p)
            else:
                objective = -ca.dot(ca.DM(wv), self.gof_expr[index])
            nlp = {"x": self.u, "p": p, "f": objective}
            if constrained:
                nlp["g"] = self.gof_expr
            self._solvers[key] = ca.nlpsol("fit", "ipopt", nlp, options)
        return self._solvers[key]

    def _least_squares_functions(self, weight: np.ndarray) -> dict[str, ca.Function]:
        """Functions of (x, p): ``value`` ``0.5 |r|^2``, ``gradient`` (it, ``J^T r``) and
        ``gauss_newton`` (upper triangle of ``J^T J``), ``r`` the residuals times ``weight``.

        Each is the sum over the frequencies of a per-frequency SX function compiled to C and
        cached (:mod:`fitting.compiled`; the SX virtual machine if no compiler works). The data
        are inputs of those functions, so the compiled code serves any dataset of the model.
        """
        inputs, residual, jacobian = self._point_sx
        sqrt_weight = ca.SX.sym("sqrt_weight", len(self.keys))
        jac = ca.mtimes(ca.diag(sqrt_weight), jacobian)
        value = 0.5 * ca.sumsqr(sqrt_weight * residual)
        point_inputs = [*inputs, sqrt_weight]
        point = {  # name: outputs, with jac_<name>?
            # the jacobian: CasADi differentiates the NLP's objective once at setup
            "value": ([value], True),
            # reverse mode: a few times the cost of the value, far less than J
            "gradient": ([value, ca.gradient(value, inputs[0])], False),
            "gauss_newton": ([ca.triu(ca.mtimes(jac.T, jac))], False),
        }
        nf = self.data.frequency_hz.size
        shared = [0, 4, 5]  # u, scale, weight: the same at every frequency
        args = [*self._point_args, ca.DM(weight)]
        p = ca.vec(self.ref)
        functions = {}
        for name, (outputs, with_jacobian) in point.items():
            function = ca.Function(f"fit_ls_{name}", point_inputs, outputs)
            fast = compiled(function, with_jacobian)
            if fast is function and name == "gauss_newton":
                # on the SX virtual machine one dense MX product of the J blocks (curve-major)
                # is twice as fast as J^T J in SX (compiled, the SX sum is twice as fast)
                blocks = ca.Function("fit_ls_jacobian", point_inputs, [jac])
                blocks = blocks.map("jacobian_map", "serial", nf, shared, []).call(args)[0]
                jac_t = ca.reshape(blocks.T, self.u.numel(), -1)
                functions[name] = [ca.triu(ca.mtimes(jac_t, jac_t.T))]
                continue
            summed = list(range(len(outputs)))
            functions[name] = fast.map(f"{name}_map", "serial", nf, shared, summed).call(args)
        return {
            name: ca.Function(f"fit_ls_{name}_x_p", [self.u, p], outputs)
            for name, outputs in functions.items()
        }

    def normalised_residuals(self, x: np.ndarray) -> np.ndarray:
        """Residuals of every curve divided by ``|mean| sqrt(N - 2)`` (numpy; GOF_k = 1 - |r_k|).

        Parameters
        ----------
        x : np.ndarray
            Log-parameters, in ``names`` order.

        Returns
        -------
        np.ndarray
            The residuals of the curves present, concatenated curve by curve (dimensionless).
        """
        response = frequency_response(self.spec, self.parameters(x), self.data.frequency_hz)
        curves = model_curves(response, self.data)
        nf = self.data.frequency_hz.size
        parts = []
        for key in self.keys:
            measured = self.data.curves[key]
            parts.append((measured - curves[key]) / (abs(np.mean(measured)) * np.sqrt(nf - 2)))
        return np.concatenate(parts)

    def parameters(self, x: np.ndarray) -> dict[str, float]:
        """The parameter values of the log-parameters ``x``.

        Parameters
        ----------
        x : np.ndarray
            Log-parameters, in ``names`` order.

        Returns
        -------
        dict of str to float
            Parameter name -> ``exp(x_i)`` (SI units).
        """
        return {name: float(np.exp(v)) for name, v in zip(self.names, x, strict=True)}

    def _responses(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Complex STHT, DPMI, APM at ``x`` over the data's frequencies (the NLP's expressions)."""
        parts = np.asarray(self._response(x, self._point_args[1]))
        return {f: parts[2 * i] + 1j * parts[2 * i + 1] for i, f in enumerate(FUNCTIONS)}

    def reference_phases(self, x: np.ndarray) -> np.ndarray:
        """Aligned unwrapped model phases (deg) at ``x``, one row per phase key.

        Parameters
        ----------
        x : np.ndarray
            Log-parameters, in ``names`` order.

        Returns
        -------
        np.ndarray
            (phase keys, frequencies) phases in degrees, aligned with
            :func:`fitting.gof.aligned_phase_deg`.
        """
        response = self._responses(x)
        rows = [
            aligned_phase_deg(response[k.split("_")[0]], self.data.curves[k])
            for k in self.phase_keys
        ]
        return np.array(rows).reshape(len(self.phase_keys), self.data.frequency_hz.size)

    def solve(
        self,
        x0: np.ndarray,
        selection,
        weights,
        lbg: np.ndarray | None = None,
        least_squares: bool = False,
    ) -> tuple[np.ndarray, dict]:
        """Solve from ``x0``, re-solving while the phase offsets change; return x and stats.

        At most :data:`MAX_PHASE_ROUNDS` solves; the phase references are recomputed at each
        solution (module docstring).

        Parameters
        ----------
        x0 : np.ndarray
            Starting log-parameters (clipped to the log-bounds).
        selection : sequence of str
            The GOF keys in the objective.
        weights : sequence of float
            One weight per key of ``selection``.
        lbg : np.ndarray or None, optional
            Lower bounds of every curve's GOF (fractions; -inf for none); None: unconstrained.
        least_squares : bool, optional
            Use the least-squares form of :meth:`solver`.

        Returns
        -------
        x : np.ndarray
            The solution's log-parameters, inside the log-bounds.
        stats : dict
            ``status`` (IPOPT's return status), ``iterations`` (summed over the rounds) and
            ``success``.
        """
        solver = self.solver(tuple(selection), tuple(weights), lbg is not None, least_squares)
        x = np.clip(np.asarray(x0, dtype=float), self.lbx, self.ubx)
        iterations, status = 0, "not run"
        for _ in range(MAX_PHASE_ROUNDS):
            ref = self.reference_phases(x)
            args = {"x0": x, "p": ref.ravel(order="F"), "lbx": self.lbx, "ubx": self.ubx}
            if lbg is not None:
                args["lbg"] = lbg
                args["ubg"] = np.inf
            solution = solver(**args)
            stats = solver.stats()
            iterations += int(stats.get("iter_count", 0))
            status = str(stats.get("return_status", "unknown"))
            # IPOPT relaxes bounds by ~1e-8; keep the reported parameters inside them
            x = np.clip(np.asarray(solution["x"]).ravel(), self.lbx, self.ubx)
            if self._phases_agree(x, ref):
                break
        return x, {"status": status, "iterations": iterations, "success": stats["success"]}

    def _phases_agree(self, x: np.ndarray, ref: np.ndarray) -> bool:
        """True when the NLP's phases at ``x`` (relative to ``ref``) equal the aligned ones."""
        if not self.phase_keys:
            return True
        response = self._responses(x)
        for row, key in enumerate(self.phase_keys):
            h = response[key.split("_")[0]]
            nlp_phase = ref[row] + np.degrees(np.angle(h * np.exp(-1j * np.radians(ref[row]))))
            aligned = aligned_phase_deg(h, self.data.curves[key])
            if not np.allclose(nlp_phase, aligned, atol=1e-6, rtol=0):
                return False
        return True


def _gauss_newton_hessian(triu_jtj: ca.Function, u: ca.MX, p: ca.MX) -> ca.Function:
    """IPOPT's Hessian of the Lagrangian for ``0.5 |r|^2``: ``lam_f J^T J`` (upper triangle)."""
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", 0)
    hess = lam_f * triu_jtj(u, p)
    return ca.Function(
        "nlp_hess_l", [u, p, lam_f, lam_g], [hess],
        ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"],
    )
