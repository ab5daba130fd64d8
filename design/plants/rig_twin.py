"""The ``rig-twin`` plant: the active seat of thesis chapter 5 with an occupant.

:func:`rig_twin` turns ``rig_twin.toml`` (every value with its source; read, with the occupant,
by :mod:`design.plants.rig_twin_setup`) and an occupant (the fitted 5-DOF model, the test
dummy, or the empty seat) into a :class:`Plant` whose kernel is
:func:`design.plants.rig_twin_kernel.rig_twin_kernel` (model and layouts documented there); its
parameter vector is assembled by :mod:`design.plants.rig_twin_params`, the validated twin's
realism by :mod:`design.plants.rig_twin_realism`.
"""

from __future__ import annotations

import math

import numpy as np

from design.plants.base import Occupant, Plant, PlantKind, register_plant
from design.plants.rig_twin_kernel import (
    CODE,
    RP_DAC_MAX,
    RP_FCONT,
    RP_FPEAK,
    RP_GAIN,
    RP_NOISE,
    RS_V,
    RX_RNG,
    RX_SAT,
    RX_STOP,
    rig_misc_offset,
    rig_state_size,
    rig_twin_kernel,
)
from design.plants.rig_twin_params import _parameter_vector, _scalar_parameters
from design.plants.rig_twin_realism import (
    _realism_parameters,
    sensor_volts_per_m_s2,
    xpc_variance_v2,
)
from design.plants.rig_twin_setup import (
    _check_seat_couplings,
    _mass_schedule,
    load_rig_parameters,
    resolved_occupant,
)
from design.plants.shaker_table import table_parameters
from design.power import drive_power
from seatbase.errors import InputError

RIG_SENSORS = ("seat_pan", "pelvis", "shoulder", "head")
IDENTIFICATION_COMMAND_RMS_N = 100.0   # white force demand for identifying S (N), ideal twin
REALISMS = ("validated", "ideal")


def checked_realism(cfg: dict, realism: str | None, plant_name: str) -> str:
    """The realism asked for (default: the TOML's ``realism``), one of ``REALISMS``.

    Parameters
    ----------
    cfg : dict
        The parsed ``rig_twin.toml``.
    realism : str or None
        ``"validated"``, ``"ideal"`` or None.
    plant_name : str
        The plant's name for the error message.

    Returns
    -------
    str
        The realism.

    Raises
    ------
    InputError
        If it is not one of :data:`REALISMS`.
    """
    realism = str(cfg.get("realism", "validated")) if realism is None else realism
    if realism not in REALISMS:
        raise InputError(f"{plant_name}: realism must be one of {', '.join(REALISMS)}, "
                         f"got {realism!r}")
    return realism


def plant_fields(cfg: dict, head: dict[int, float], validated: bool, misc: int,
                 identification_command_rms_n: float) -> dict:
    """The :class:`Plant` fields a rig twin takes from ``rig_twin.toml`` and its head slots.

    Command unit, identification levels, noise, counters, drive power.

    Parameters
    ----------
    cfg : dict
        The parsed ``rig_twin.toml``.
    head : dict of int to float
        The ``RP_*`` slots (its ``RP_NOISE``, m/s^2).
    validated : bool
        The validated twin (command in the TOML's unit, V) rather than the ideal one (N).
    misc : int
        Offset of the twin's bookkeeping states.
    identification_command_rms_n : float
        White force demand for identifying S of the ideal twin (N).

    Returns
    -------
    dict
        Keyword arguments of :class:`Plant`.

    Raises
    ------
    InputError
        If [power] is invalid (:func:`design.power.drive_power`).
    """
    return {
        "command_unit": str(cfg["validated"]["command_unit"]) if validated else "N",
        "identification_command_rms": (
            math.sqrt(xpc_variance_v2(cfg, "identification_noise_variance")) if validated
            else identification_command_rms_n),
        "identification_base_rms": 1.0,
        "sensor_noise_rms": head[RP_NOISE],
        "noise_state_index": misc + RX_RNG,
        "counter_index": {"saturated_samples": misc + RX_SAT, "end_stop_samples": misc + RX_STOP},
        "drive_power": drive_power(cfg["power"], "rig_twin.toml [power]"),
    }


def rig_twin(
    occupant: Occupant | str | None = "model",
    occupant_mass_kg: float | None = None,
    mass_change: tuple[float, float, float] | None = None,
    damper_drift_per_s: float = 0.0,
    measurement_noise: bool = True,
    config: dict | None = None,
    occupant_parameters: dict | None = None,
    realism: str | None = None,
) -> Plant:
    """Build the rig-twin plant.

    Parameters
    ----------
    occupant : Occupant or str or None, optional
        ``"model"`` (5-DOF joint fit), ``"dummy"``, None (empty seat) or an :class:`Occupant`.
    occupant_mass_kg : float or None, optional
        Total occupant mass at the start (masses scaled, 40-120 kg); default from the TOML
        (55 kg) for the model, the dummy's own 55.2 kg for the dummy.
    mass_change : tuple of float or None, optional
        (start_s, mass_kg, ramp_s): the occupant mass ramps to ``mass_kg``.
    damper_drift_per_s : float, optional
        Relative change of the damper forces per second (0.005 = +0.5 %/s).
    measurement_noise : bool, optional
        False switches off accelerometer noise and quantisation.
    config : dict or None, optional
        Parsed TOML (default: ``rig_twin.toml``).
    occupant_parameters : dict or None, optional
        Parameters of the 5-DOF model instead of the shipped fit.
    realism : str or None, optional
        ``"validated"`` (the rig's imperfections of the TOML's [validated], command in V) or
        ``"ideal"`` (the linear-limit twin, command in N); default: the TOML's ``realism``.

    Returns
    -------
    Plant
        The plant, sensors ``seat_pan``, ``pelvis``, ``shoulder``, ``head`` (m/s^2).

    Raises
    ------
    InputError
        For an invalid occupant, mass (outside 40-120 kg), mass change, realism or TOML value.
    """
    cfg = config or load_rig_parameters()
    fs_hz, occ, empty = resolved_occupant(cfg, occupant, occupant_parameters)
    schedule = _mass_schedule(occ, empty, occupant_mass_kg, mass_change, cfg, fs_hz)
    _check_seat_couplings(occ)
    head = _scalar_parameters(cfg, occ, schedule, damper_drift_per_s, measurement_noise, fs_hz)
    realism = checked_realism(cfg, realism, "rig-twin")
    validated = realism == "validated"
    facts = {"realism": realism}
    if validated:
        head.update(_realism_parameters(cfg, measurement_noise))
        val = cfg["validated"]
        facts.update(online_noise_variance=xpc_variance_v2(cfg, "online_noise_variance"),
                     online_time_constant_s=float(val["online_time_constant_s"]),
                     sensor_v_per_m_s2=sensor_volts_per_m_s2(cfg),
                     drive_gain_n_per_v=head[RP_GAIN],
                     xpc_per_command_unit=float(val["drive_gain_n_per_v"]),
                     table=table_parameters(val, cfg["calibration"]["table_delay_wander_rms_s"]),
                     calibrated=dict(cfg["calibration"]))
    n = occ.system.mass_kg.shape[0]
    misc = rig_misc_offset(n)
    count = int(cfg["actuator"]["count"])
    return Plant(
        name="rig-twin",
        code=CODE,
        fs_hz=fs_hz,
        sensor_names=RIG_SENSORS,
        command_limit=head[RP_DAC_MAX] if validated else head[RP_FPEAK],
        kernel=rig_twin_kernel,
        params=_parameter_vector(cfg, occ, empty, head, fs_hz),
        initial_state=np.zeros(rig_state_size(n)),
        online_noise_variance=facts.get("online_noise_variance"),
        online_time_constant_s=facts.get("online_time_constant_s"),
        table=facts.get("table"),
        # both actuators take the same demand: each carries half the force state x[m - 1]
        # and strokes with the pan relative to the base (x[RS_V])
        actuator_states=((2 * n + 2, RS_V, 1.0 / count),) * count,
        **plant_fields(cfg, head, validated, misc, IDENTIFICATION_COMMAND_RMS_N),
        description={
            "occupant": "empty" if empty else occ.name,
            "occupant_mass_kg": 0.0 if empty else schedule[0] * occ.total_mass_kg,
            "mass_change": None if mass_change is None else list(mass_change),
            "damper_drift_per_s": float(damper_drift_per_s),
            "command_limit": head[RP_DAC_MAX] if validated else head[RP_FPEAK],
            "continuous_force_n": head[RP_FCONT],
            **facts,
        },
    )


KIND = register_plant(PlantKind("rig-twin", rig_twin,
                                "the active seat of thesis chapter 5 with an occupant "
                                "(realism: validated, default, or ideal)"))
