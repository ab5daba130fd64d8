"""The benchmark case: a scenario resolved once; cached runs equal uncached ones; the compiled
normal equations of the bound; single- and multichannel cases on one path."""

import dataclasses

import numpy as np
import pytest

from design import benchmark
from design.benchmark import benchmark_case as bc
from design.benchmark.bound import _normal_equations
from design.scenarios import get_scenario
from design.sweep.case import run_case
from seatbase.errors import InputError

SHORT = dataclasses.replace(get_scenario("rig-single-6hz-sp1"), duration_s=16.0,
                            switch_on_s=4.0, evaluate_s=6.0)


def _without_wall(record: dict) -> dict:
    return {k: v for k, v in record.items() if k != "wall_s"}


@pytest.mark.parametrize("controller", ["fxlms", "lqg"])
def test_a_cached_case_equals_an_uncached_one(controller):
    bc.clear_caches()
    fresh = benchmark.run(SHORT, controller, 2)
    assert len(bc.PATHS._values) == 1 and len(bc.BOUNDS._values) == 1
    cached = benchmark.run(SHORT, controller, 2)
    assert _without_wall(cached) == _without_wall(fresh)
    bc.clear_caches()
    assert _without_wall(benchmark.run(SHORT, controller, 2)) == _without_wall(fresh)


def test_a_sweep_case_run_twice_gives_the_same_row():
    case = {"plant": "rig-twin", "scenario": "rig-single-6hz-sp1", "seed": 1,
            "controller": "fxlms", "occupant_mass_kg": 70.0, "tone_hz": 5.0,
            "s_gain_error_db": 2.0}
    bc.clear_caches()
    first = run_case(case)
    assert run_case(case) == first


def test_cases_of_other_tones_share_the_identification_not_the_bound():
    other = dataclasses.replace(SHORT, segments=tuple(
        dataclasses.replace(s, frequencies_hz=(7.0,)) for s in SHORT.segments))
    a, b = benchmark.make_case(SHORT, 0), benchmark.make_case(other, 0)
    assert a.paths_key == b.paths_key and a.key != b.key
    assert benchmark.make_case(SHORT, 1).paths_key != a.paths_key


def test_the_compiled_normal_equations_are_the_convolution_matrix_ones():
    rng = np.random.default_rng(3)
    r, d = rng.standard_normal(900), rng.standard_normal(900)
    lo, hi, taps = 150, 800, 13
    rows = np.array([[r[n - k] if n >= k else 0.0 for k in range(taps)] for n in range(lo, hi)])
    gram, cross = _normal_equations(r, d, lo, hi, taps)
    np.testing.assert_allclose(gram, rows.T @ rows, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(cross, rows.T @ d[lo:hi], rtol=1e-12, atol=1e-9)


def test_a_multichannel_case_is_the_same_kind_of_case():
    case = benchmark.make_case("rig-bounce-pitch", 0)
    assert case.multichannel and case.initial_plant.multichannel
    assert bc.bound(case) is None
    assert bc.table_base(case).shape[1] == len(case.plant.base_names)
    with pytest.raises(InputError, match="error_sensors"):
        benchmark.make_case(dataclasses.replace(case.scenario, error_sensors=()), 0)
    with pytest.raises(InputError, match="multichannel kind"):
        benchmark.design_for(SHORT, "fxlms-mc", 0, 1.0)
