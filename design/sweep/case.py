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
``lqg_rho``, ``s_gain_error_db`` (dB) and ``s_phase_error_deg`` (deg).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass

from fitting.errors import InputError

#: Design inputs each controller kind takes (the others would be refused by its design).
DESIGN_OPTIONS = {
    "fxlms": ("step_size", "time_constant_s"),
    "fxlms-online": ("step_size", "time_constant_s"),
    "fxlms-broadband": ("step_size",),
    "lqg": ("time_constant_s", "lqg_rho"),
    "ffpi": (),
}
DRIFT_INPUTS = ("s_gain_error_db", "s_phase_error_deg")
#: Record entries that are not metrics (the case has them) or not scalars.
NOT_METRICS = ("scenario", "controller", "seed", "segments", "command_unit", "wall_s")


@dataclass(frozen=True)
class BaseInfo:
    """What the sweep needs to know of its base case to check the factors."""

    plant: str
    scenario: str
    occupant_model: str | None            # the fitting model of the plant's occupant, if any
    single_tone: bool                     # one fixed tone per segment (tone_hz applies)
    design_options: dict[str, tuple[str, ...]]   # per controller: the design inputs it takes


def resolve_base(plant: str | None, scenario: str, controllers: tuple[str, ...]) -> BaseInfo:
    """Check the base case (InputError for an unknown scenario or controller, or a plant that is
    not the scenario's) and describe it."""
    from design.benchmark import check_controller
    from design.plants import load_rig_parameters
    from design.scenarios import get_scenario

    sc = get_scenario(scenario)
    if plant is not None and plant != sc.plant:
        raise InputError(f"plant: scenario {scenario!r} runs on {sc.plant!r}, not {plant!r}")
    for name in controllers:
        check_controller(name)
    model = load_rig_parameters()["occupant"]["model"] if sc.plant == "rig-twin" else None
    single = (sc.broadband_band_hz is None and sc.harmonics is None
              and all(len(seg.frequencies_hz) == 1 for seg in sc.segments))
    return BaseInfo(sc.plant, scenario, model, single,
                    {c: DESIGN_OPTIONS[c] for c in controllers})


def run_case(case: dict) -> dict:
    """Run one resolved case (design plus closed loop) and return its flat row of metrics.

    Returns every scalar of the benchmark record, nested ones as ``a.b.c`` (for example
    ``attenuation_db.seat_pan.6``, ``wk_rms_after.head``); raises on any failure.
    """
    from design import benchmark, scenarios
    from design.controllers import design_controller

    # ---- secondary-path drift: the one place it enters (to be wired by the lead) -------------
    drift = {k: float(case.get(k, 0.0)) for k in DRIFT_INPUTS}
    if any(drift.values()):
        raise NotImplementedError(
            "secondary-path drift (s_gain_error_db, s_phase_error_deg) needs the perturbed true "
            "secondary path (gain and all-pass on the command), not in design/ yet")
    # -------------------------------------------------------------------------------------------
    base = scenarios.get_scenario(case["scenario"])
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
    # today's caches are keyed by scenario name: a name made of everything that differs
    config = json.dumps([base.name, options, [s.frequencies_hz for s in segments]],
                        sort_keys=True, default=list)
    name = f"{base.name}~{hashlib.sha256(config.encode()).hexdigest()[:16]}"
    scenario = dataclasses.replace(base, name=name, plant_options=options, segments=segments)
    seed = int(case["seed"])
    kind = case["controller"]
    scenarios.SCENARIOS[name] = scenario
    try:
        secondary, primary = benchmark.identify_paths(name, seed)
        plant = benchmark.scenario_plant(scenario)
        first = scenario.segments[0].frequencies_hz
        limit = benchmark.COMMAND_LIMIT.get(scenario.plant) or plant.description["force_limit_n"]
        kwargs = {k: case[k] for k in DESIGN_OPTIONS[kind] if k in case}
        if kind in ("fxlms", "fxlms-online") and scenario.harmonics is not None:
            kwargs.update(harmonics=list(scenario.harmonics),
                          fundamental_hz=first[0] / scenario.harmonics[0])
        elif kind != "fxlms-broadband":
            kwargs["frequencies_hz"] = list(first)
        else:
            rms = scenarios.base_signal(scenario, seed, plant.fs_hz).base_m_s2.std()
            kwargs["reference_rms"] = float(rms)
        controller = design_controller(kind, secondary, primary, force_limit_n=float(limit),
                                       **kwargs)
        record = benchmark.simulate_run(name, kind, seed, controller=controller).record
    finally:
        del scenarios.SCENARIOS[name]
    return flatten_record(record)


def _shipped_parameters() -> dict:
    """The shipped fit's parameter values (the base of ``body.<parameter>`` inputs)."""
    from design.plants import load_rig_parameters
    from fitting.files import read_json
    from fitting.shipped import dataset_path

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
