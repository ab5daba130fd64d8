"""The seam between the sweep and the rest of ``design/``: the only module of the sweep that
calls into it.

``run_case(case)`` turns one resolved case (a flat dict of plain values, see below) into one
flat row of metrics; ``resolve_base`` checks the base case of a SWEEP.toml and tells the sweep
what it needs to check the factors. Everything else in ``design.sweep`` (factor parsing, design
of experiments, case keys, Dask execution, Parquet rows, summary, plots) only handles plain
values.

A resolved case has ``plant``, ``scenario``, ``controller`` and ``seed`` (int), and any of the
inputs: ``occupant_mass_kg`` (kg), ``body.<parameter>`` (SI, parameters of the rig's occupant
model over the shipped fit), ``subject`` (a label, not used here), ``tone_hz`` (Hz: the tone
of every segment of a one-tone scenario), ``step_size`` (absolute), ``time_constant_s`` (s),
``effort_weight`` (the weight of command power, :mod:`design.controllers.effort`),
``s_gain_error_db`` (dB) and ``s_phase_error_deg`` (deg): the true secondary path
differs from the designed one by that gain and phase at the first target
(:func:`design.closed_loop.command_path`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

#: Sweep inputs that are design options, and the option field of the controller kind they set.
DESIGN_INPUTS = {"step_size": "step_size", "time_constant_s": "time_constant_s",
                 "effort_weight": "effort_weight"}
DRIFT_INPUTS = ("s_gain_error_db", "s_phase_error_deg")
#: Record entries that are not metrics (the case has them) or not scalars.
NOT_METRICS = ("scenario", "controller", "seed", "segments", "command_unit", "wall_s",
               "comfort_weighting", "power_model")


def scenario_inputs(case: dict) -> tuple:
    """The inputs of a resolved case that make its benchmark case (plant, scenario, occupant,
    tone, seed): every input but the controller, its design options and the secondary-path
    drift. Cases with the same ones share the identification, uncontrolled run and bound."""
    skip = ("controller", *DESIGN_INPUTS, *DRIFT_INPUTS)
    return tuple(sorted((k, v) for k, v in case.items() if k not in skip))


def design_inputs(controller: str) -> tuple[str, ...]:
    """The sweep's design inputs that ``controller``'s options take (from the registry)."""
    from design.controllers import controller_kind

    fields = {f.name for f in dataclasses.fields(controller_kind(controller).options)}
    return tuple(k for k, field in DESIGN_INPUTS.items() if field in fields)


@dataclass(frozen=True)
class BaseInfo:
    """What the sweep needs to know of its base case to check the factors."""

    plant: str
    scenario: str
    occupant_model: str | None            # the fitting model of the plant's occupant, if any
    single_tone: bool                     # one fixed tone per segment (tone_hz applies)
    design_options: dict[str, tuple[str, ...]]   # per controller: the design inputs it takes


def resolve_base(plant: str | None, scenario: str, controllers: tuple[str, ...]) -> BaseInfo:
    """Check the base case (InputError for an unknown scenario, plant or controller) and
    describe it. ``plant`` (a registered name or a PLANT.toml) replaces the scenario's."""
    from design.benchmark import check_controller, resolve_scenario
    from design.plants.rig_twin import load_rig_parameters

    sc = resolve_scenario(scenario, plant)
    for name in controllers:
        check_controller(name)
    model = load_rig_parameters()["occupant"]["model"] if sc.plant == "rig-twin" else None
    single = (not sc.random_base and sc.harmonics is None
              and sc.recorded_base is None
              and all(len(seg.frequencies_hz) == 1 for seg in sc.segments))
    return BaseInfo(plant or sc.plant, scenario, model, single,
                    {c: design_inputs(c) for c in controllers})


def case_scenario(case: dict):
    """The scenario of a resolved case: its plant, occupant and tones applied."""
    from design.benchmark import resolve_scenario

    plant = case.get("plant")
    base = resolve_scenario(case["scenario"], None if plant in (None, "") else plant)
    options = dict(base.plant_options)
    if "occupant_mass_kg" in case:
        options["occupant_mass_kg"] = float(case["occupant_mass_kg"])
    body = {k.split(".", 1)[1]: float(v) for k, v in case.items() if k.startswith("body.")}
    if body:
        options["occupant_parameters"] = {**_shipped_parameters(), **body}
    segments = base.segments
    if "tone_hz" in case:
        segments = tuple(dataclasses.replace(s, frequencies_hz=(float(case["tone_hz"]),))
                         for s in segments)
    return dataclasses.replace(base, plant_options=options, segments=segments)


def run_case(case: dict) -> dict:
    """Run one resolved case (design plus closed loop) and return its flat row of metrics.

    The scenario is resolved once into a :class:`design.benchmark.BenchmarkCase`, which the
    design and the run take (its identification, uncontrolled run and bound are cached by
    content, so that cases of the same plant and scenario share them). Returns every scalar
    of the benchmark record, nested ones as ``a.b.c`` (for example
    ``attenuation_db.seat_pan.6``, ``wk_rms_after.head``); raises on any failure.
    """
    from design import benchmark
    from design.benchmark.benchmark_case import excitation

    seed = int(case["seed"])
    resolved = benchmark.make_case(case_scenario(case), seed)
    kind = case["controller"]
    rms = float(np.std(excitation(resolved).base_m_s2))
    given = {DESIGN_INPUTS[k]: case[k] for k in design_inputs(kind) if k in case}
    controller = benchmark.design_for(resolved, kind, seed, rms, overrides=given)
    drift = tuple(float(case.get(k, 0.0)) for k in DRIFT_INPUTS)
    record = benchmark.simulate_run(resolved, kind, seed, controller=controller,
                                    secondary_error=drift if any(drift) else None).record
    return flatten_record(record)


def _shipped_parameters() -> dict:
    """The shipped fit's parameter values (the base of ``body.<parameter>`` inputs)."""
    from design.plants.rig_twin import load_rig_parameters
    from seatbase.files import read_json
    from seatbase.shipped import dataset_path

    return dict(read_json(dataset_path(load_rig_parameters()["occupant"]["fit"]))["parameters"])


def flatten_record(record: dict) -> dict:
    """The scalar metrics of a benchmark record, nested dicts flattened as ``a.b``; None (e.g.
    no settling) becomes NaN."""
    out: dict = {}

    def walk(prefix: str, value) -> None:
        if isinstance(value, dict):
            for k, v in value.items():
                walk(f"{prefix}.{k}" if prefix else str(k), v)
        elif value is None:
            out[prefix] = float("nan")
        elif isinstance(value, str):
            out[prefix] = value
        elif isinstance(value, int | float):
            out[prefix] = float(value)

    walk("", {k: v for k, v in record.items() if k not in NOT_METRICS})
    return out
