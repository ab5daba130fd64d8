"""A new controller kind and a new plant, each declared in this one module (CONTRIBUTING.md),
run through design, the benchmark, export to CONTROLLER.json and ``Runtime.load`` without
editing any other file."""

from dataclasses import dataclass

import numba
import numpy as np
import pytest

from design import benchmark
from design.controllers import CONTROLLER_KINDS, ControllerKind, DesignOptions
from design.controllers import register_controller as register_controller_kind
from design.controllers.common import (
    P_HEADER,
    S_COUNT,
    S_HEADER,
    clip,
    finite_number,
    header_params,
    response_at,
)
from design.export import load_controller, write_controller
from design.plants import PLANT_KINDS, Plant, PlantKind, register_plant
from design.runtime import Runtime
from design.scenarios import Scenario, Segment

# ------------------------------------------------------------------ a controller kind
TOY_CODE = 90  # a code no built-in kind uses


@numba.njit
def toy_gain_kernel(state, params, errors, reference, frequency_hz, commands_out):
    """Proportional feedback u = -k e (params[P_HEADER] = k), limited like every kind: the
    (1, 1) case of the one kernel interface."""
    state[S_COUNT] += 1.0
    commands_out[0] = clip(params, -params[P_HEADER] * errors[0])


def build_toy_gain(coefficients: dict, fs_hz: float, limits: dict, where: str):
    gain = finite_number(coefficients.get("gain"), f"{where}.gain")
    params = np.array([*header_params(TOY_CODE, fs_hz, limits), gain])
    return params, np.zeros(S_HEADER), (S_HEADER, S_HEADER)


@dataclass(frozen=True)
class ToyGainOptions(DesignOptions):
    """loop_gain: the loop gain k |S_hat(0)| to design for (dimensionless)."""

    loop_gain: float = 5.0


def design_toy_gain(secondary, primary, options: ToyGainOptions):
    dc_gain = abs(complex(response_at(np.asarray(secondary.taps), secondary.fs_hz, 0.0)[0]))
    gain = options.loop_gain / dc_gain
    return {"gain": gain}, {"rule": "k = loop_gain / |S_hat(0)|"}


TOY_GAIN = ControllerKind(
    name="toy-gain", code=TOY_CODE, build=build_toy_gain, design=design_toy_gain,
    options=ToyGainOptions, kernel=toy_gain_kernel, uses_reference=False,
    tracks_frequency=lambda options: False,
    default_weight_limit=lambda coefficients, options: 1.0,
    benchmark_options=lambda scenario, plant, base_rms: ToyGainOptions(
        command_limit=plant.command_limit),
    coefficients_schema={"type": "object", "required": ["gain"],
                         "properties": {"gain": {"type": "number"}}},
    description="proportional feedback (an example kind)",
)

# ------------------------------------------------------------------ a plant
TOY_A, TOY_B = 0.9, 0.1


@numba.njit
def toy_plant_kernel(pstate, pparams, base_accel_m_s2, command, outputs_out):
    """y(n+1) = a y(n) + b (base(n) + command(n)); sensors [error]."""
    pstate[0] = pparams[0] * pstate[0] + pparams[1] * (base_accel_m_s2 + command)
    outputs_out[0] = pstate[0]


def build_toy_plant() -> Plant:
    return Plant(name="toy-plant", code=0, fs_hz=1000.0, sensor_names=("error",),
                 command_unit="m/s^2", command_limit=100.0, kernel=toy_plant_kernel,
                 params=np.array([TOY_A, TOY_B]), initial_state=np.zeros(1),
                 identification_command_rms=1.0)


TOY_PLANT = PlantKind("toy-plant", build_toy_plant, "first-order lag (an example plant)")

TOY_SCENARIO = Scenario("toy-6hz", "6 Hz tone on the toy plant", "toy-plant",
                        segments=(Segment(0.0, (6.0,), (1.0,)),), error_sensor="error",
                        switch_on_s=1.0, duration_s=6.0, evaluate_s=2.0, secondary_taps=64)


@pytest.fixture
def registered():
    register_controller_kind(TOY_GAIN)
    register_plant(TOY_PLANT)
    yield
    CONTROLLER_KINDS.pop(TOY_GAIN.name)
    PLANT_KINDS.pop(TOY_PLANT.name)


def test_new_kind_and_plant_design_benchmark_export_runtime(registered, tmp_path):
    assert "toy-gain" in benchmark.controller_names()
    data = benchmark.simulate_run(TOY_SCENARIO, "toy-gain", seed=0)
    record = data.record
    controller = benchmark.design_for(TOY_SCENARIO, "toy-gain", 0, 1.0)
    gain = controller.config["coefficients"]["gain"]
    # closed loop y(n+1) = (a - b k) y(n) + b base(n): attenuation |1 - (a - bk) z^-1| /
    # |1 - a z^-1| at 6 Hz
    z1 = np.exp(-2j * np.pi * 6.0 / 1000.0)
    expected_db = 20 * np.log10(abs(1 - (TOY_A - TOY_B * gain) * z1) / abs(1 - TOY_A * z1))
    assert record["attenuation_db"]["error"]["6"] == pytest.approx(expected_db, abs=0.2)
    assert expected_db > 10.0
    path = write_controller(tmp_path / "toy.json", controller)
    loaded = load_controller(path)
    assert loaded.options == ToyGainOptions(command_limit=100.0)
    again = benchmark.simulate_run(TOY_SCENARIO, "toy-gain", 0, controller=loaded).record
    assert again["attenuation_db"] == record["attenuation_db"]
    runtime = Runtime.load(path)
    error = np.linspace(-1.0, 1.0, 50)
    np.testing.assert_array_equal(runtime.run(error), np.clip(-gain * error, -100.0, 100.0))


def test_new_kind_and_plant_reach_the_command_line_and_the_schema(registered, tmp_path, capsys):
    from activeseat.cli import main
    from design.export import schema

    with pytest.raises(SystemExit):
        main(["design", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "toy-gain (proportional feedback (an example kind)): loop_gain=float (5.0)" in text
    rule = next(r for r in schema()["allOf"]
                if r["if"]["properties"]["controller"]["const"] == "toy-gain")
    assert rule["then"]["properties"]["design"]["properties"]["options"]["properties"][
        "loop_gain"] == {"type": "number", "default": 5.0}
    out = tmp_path / "toy.csv"
    assert main(["record", "--plant", "toy-plant", "--base-rms", "1", "--duration-s", "0.2",
                 "--out", str(out)]) == 0
    assert "recorded 200 samples of toy-plant" in capsys.readouterr().out
