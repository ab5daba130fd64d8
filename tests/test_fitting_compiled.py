"""Compiled, cached CasADi functions: same values as the SX virtual machine, cache reuse, and
the silent fallback to the virtual machine when no compiler works."""

import casadi as ca
import numpy as np
import pytest

import fitting.compiled
from fitting.compiled import compiled
from fitting.fit import start_points
from fitting.fit_problem import FitProblem
from fitting.models import load_model
from seatbase.shipped import dataset_path
from tests.test_fitting_fit import TRUE_3DOF, synthetic


def small_function() -> ca.Function:
    x = ca.SX.sym("x", 3)
    a = ca.SX.sym("a")
    return ca.Function("test_small", [x, a], [ca.sin(x) * a + ca.sumsqr(x)])


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(fitting.compiled.CACHE_ENV, str(tmp_path))
    return tmp_path


def test_compiled_matches_the_virtual_machine_and_is_cached(cache):
    function = small_function()
    fast = compiled(function, jacobian=True)
    assert fast.is_a("External")
    x, a = np.array([0.3, -1.2, 2.0]), 1.7
    np.testing.assert_allclose(fast(x, a), function(x, a), rtol=1e-14, atol=0)
    np.testing.assert_allclose(
        fast.jacobian()(x, a, 0)[0], function.jacobian()(x, a, 0)[0], rtol=1e-14, atol=0
    )
    (library,) = cache.iterdir()
    stamp = library.stat().st_mtime_ns
    again = compiled(small_function(), jacobian=True)
    assert again.is_a("External")
    assert list(cache.iterdir()) == [library] and library.stat().st_mtime_ns == stamp


@pytest.mark.parametrize("compiler", ["no-such-compiler-anywhere", "false"])
def test_falls_back_to_the_virtual_machine(cache, monkeypatch, compiler):
    # "false" exists and exits 1: a failed compilation
    monkeypatch.setattr(fitting.compiled, "COMPILER", compiler)
    function = small_function()
    assert compiled(function) is function
    assert not any(p.suffix == ".so" for p in cache.rglob("*"))


def test_least_squares_fit_is_the_same_with_and_without_compiler(cache, monkeypatch):
    spec = load_model(dataset_path("models/example-3dof-vertical.toml"))
    data = synthetic(spec, TRUE_3DOF)
    x0 = start_points(spec.bounds, spec.parameter_names, 2, 0)[1]
    weights = (1.0,) * len(data.keys)
    results = []
    for compiler in ("gcc", "no-such-compiler-anywhere"):
        monkeypatch.setattr(fitting.compiled, "COMPILER", compiler)
        problem = FitProblem(spec, data, spec.bounds)
        x, stats = problem.solve(x0, data.keys, weights, least_squares=True)
        assert stats["success"]
        r = problem.normalised_residuals(x)
        results.append((x, 0.5 * float(r @ r)))
        assert any(p.suffix == ".so" for p in cache.iterdir())  # compiled by the gcc round
    (x_c, f_c), (x_vm, f_vm) = results
    assert f_c < 1e-10 and f_vm < 1e-10
    np.testing.assert_allclose(x_c, x_vm, rtol=0, atol=1e-6)
