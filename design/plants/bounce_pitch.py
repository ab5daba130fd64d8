"""The ``rig-twin-pitch`` plant: the rig twin's seat pan in heave and pitch, two actuators.

:func:`rig_twin_pitch` builds a multichannel :class:`Plant` (commands ``command_front``,
``command_rear``; base ``base_heave`` m/s^2, ``base_pitch`` rad/s^2) from ``rig_twin.toml``
(everything the heave-only twin has, with its sources, the drives' power model of its
``[power]`` included) and ``bounce_pitch.toml`` (the geometry and the pitch inertia, each value
assumed with its reason). Kernel and layouts:
:mod:`design.plants.bounce_pitch_kernel`. :func:`heave_pitch` turns the two edge accelerometers
into the pan centre's heave and pitch (the kernel's derived sensors ``seat_pan_heave``,
``seat_pan_pitch`` are exactly that).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.signal

from design.plants.base import Occupant, Plant, PlantKind, register_plant
from design.plants.bounce_pitch_kernel import (
    BP_ARRAYS,
    BP_HEAVE_W,
    BP_PITCH_W,
    BP_X,
    BX_VSTROKE,
    N_INPUTS,
    SENSORS,
    bounce_pitch_kernel,
    misc_offset,
    state_size,
)
from design.plants.rig_twin import IDENTIFICATION_COMMAND_RMS_N, checked_realism, plant_fields
from design.plants.rig_twin_kernel import (
    RP_CV,
    RP_DAC_MAX,
    RP_DT,
    RP_FB,
    RP_FCONT,
    RP_FNOISE,
    RP_FPEAK,
    RP_GAIN,
    RP_MS,
    RP_NSUB,
    RP_TAUACT,
)
from design.plants.rig_twin_params import _scalar_parameters, head_vector
from design.plants.rig_twin_realism import (
    _realism_parameters,
    sensor_volts_per_m_s2,
    xpc_variance_v2,
)
from design.plants.rig_twin_setup import (
    _check_seat_couplings,
    _mass_schedule,
    load_rig_parameters,
    read_toml,
    resolved_occupant,
)
from design.plants.shaker_table import table_parameters
from seatbase.errors import InputError

BOUNCE_PITCH_TOML = Path(__file__).with_name("bounce_pitch.toml")
COMMAND_NAMES = ("command_front", "command_rear")
BASE_NAMES = ("base_heave", "base_pitch")
GEOMETRY_KEYS = ("actuator_front_x_m", "actuator_rear_x_m", "suspension_front_x_m",
                 "suspension_rear_x_m", "guide_x_m", "sensor_front_x_m", "sensor_rear_x_m",
                 "occupant_x_m")


@dataclass(frozen=True)
class PanGeometry:
    """Positions along the pan (m, forward positive, from its centre) and its pitch inertia."""

    pan_length_m: float
    actuator_front_x_m: float
    actuator_rear_x_m: float
    suspension_front_x_m: float
    suspension_rear_x_m: float
    guide_x_m: float
    sensor_front_x_m: float
    sensor_rear_x_m: float
    occupant_x_m: float
    occupant_contact_half_length_m: float
    pitch_inertia_kg_m2: float

    def positions(self) -> list[float]:
        """The positions in the kernel's order (``BP_X`` slots).

        Returns
        -------
        list of float
            The :data:`GEOMETRY_KEYS` positions in m.
        """
        return [getattr(self, key) for key in GEOMETRY_KEYS]


def heave_pitch(front, rear, geometry: PanGeometry):
    """The pan centre's heave and pitch accelerations from the edge sensors.

    A rigid pan: a(x) = heave + x pitch, so pitch = (front - rear) / (x_f - x_r) and
    heave = front - x_f pitch. Works on numbers and arrays alike.

    Parameters
    ----------
    front, rear : float or array_like
        Vertical accelerations (m/s^2) at the front and rear edge sensors.
    geometry : PanGeometry
        The pan (its sensor positions, m).

    Returns
    -------
    heave : float or np.ndarray
        Heave acceleration of the pan centre (m/s^2).
    pitch : float or np.ndarray
        Pitch acceleration (rad/s^2, nose-up positive).
    """
    span = geometry.sensor_front_x_m - geometry.sensor_rear_x_m
    pitch = (np.asarray(front, dtype=float) - np.asarray(rear, dtype=float)) / span
    return np.asarray(front, dtype=float) - geometry.sensor_front_x_m * pitch, pitch


def load_pitch_parameters(path=None) -> dict:
    """Read ``bounce_pitch.toml`` (default: the shipped one beside this module).

    Parameters
    ----------
    path : str or Path or None, optional
        Another bounce-pitch TOML.

    Returns
    -------
    dict
        Its contents.

    Raises
    ------
    InputError
        If it is not valid TOML.
    """
    return read_toml(Path(path) if path is not None else BOUNCE_PITCH_TOML)


def pan_geometry(pitch_cfg: dict, seat_mass_kg: float) -> PanGeometry:
    """The :class:`PanGeometry` of a parsed ``bounce_pitch.toml`` (checked).

    Parameters
    ----------
    pitch_cfg : dict
        The parsed ``bounce_pitch.toml`` ([geometry], optional [pan]).
    seat_mass_kg : float
        Seat (pan) mass in kg; the default pitch inertia is m L^2 / 12.

    Returns
    -------
    PanGeometry
        Positions (m) and pitch inertia (kg m^2).

    Raises
    ------
    InputError
        If a value is not a number, a position or the occupant's contact is off the pan, a
        front position is not ahead of its rear one, or the inertia is not positive.
    """
    geo = pitch_cfg["geometry"]
    values = {}
    for key in ("pan_length_m", "occupant_contact_half_length_m", *GEOMETRY_KEYS):
        value = geo.get(key)
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
                value):
            raise InputError(f"bounce_pitch.toml [geometry]: {key} must be a number")
        values[key] = float(value)
    length = values["pan_length_m"]
    half = 0.5 * length
    contact = values["occupant_contact_half_length_m"]
    if length <= 0 or any(abs(values[k]) > half for k in GEOMETRY_KEYS) or not (
            0 <= contact and abs(values["occupant_x_m"]) + contact <= half):
        raise InputError("bounce_pitch.toml [geometry]: positions and the occupant's contact "
                         f"must lie on the pan (|x| <= {half:g} m)")
    for front, rear in (("actuator_front_x_m", "actuator_rear_x_m"),
                        ("suspension_front_x_m", "suspension_rear_x_m"),
                        ("sensor_front_x_m", "sensor_rear_x_m")):
        if values[front] <= values[rear]:
            raise InputError(f"bounce_pitch.toml [geometry]: {front} must be ahead of {rear}")
    inertia = (pitch_cfg.get("pan") or {}).get("pitch_inertia_kg_m2",
                                                 seat_mass_kg * length**2 / 12.0)
    if not (isinstance(inertia, int | float) and math.isfinite(inertia) and inertia > 0):
        raise InputError("bounce_pitch.toml [pan]: pitch_inertia_kg_m2 must be > 0")
    return PanGeometry(**values, pitch_inertia_kg_m2=float(inertia))


def bounce_pitch_linear_system(occupant_mass, damping, stiffness, seat_damping, seat_stiffness,
                               geometry: PanGeometry, seat_mass_kg: float,
                               spring_n_per_m: float, viscous_n_s_per_m: float,
                               actuator_tau_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Continuous linear part (A, B) in x = [z, theta, z', theta', r (n), r' (n), F_f, F_r].

    Inputs u = [base heave, base pitch, demand front, demand rear, non-linear force and moment
    on the pan]. With e(x) = [1, x]: M_q (q'' + [a_z, alpha]) = -(K_q q + C_q q') + e(x_o)
    (c_seat (r' - e(x_o) q') + k_seat (r - e(x_o) q)) + e(x_af) F_f + e(x_ar) F_r + [f, m],
    M_q = diag(m_s, J), K_q = sum over the two units (k/2) e e^T plus the contact's
    diag(0, a_c^2) sum(k_seat) (the seat coupling spread over x_o +- a_c; C_q alike); body rows:
    M r'' = c_seat e(x_o) q' + k_seat e(x_o) q - C r' - K r - M 1 (a_z + x_o alpha);
    F' = (demand - F) / tau. Spring and viscous damping are the whole suspension's at the pan.

    Parameters
    ----------
    occupant_mass, damping, stiffness : np.ndarray
        (n, n) occupant mass (kg; all zero for the empty seat), damping (N s/m), stiffness (N/m).
    seat_damping, seat_stiffness : np.ndarray
        (n,) each body's coupling to the seat pan (N s/m, N/m).
    geometry : PanGeometry
        Positions along the pan (m) and its pitch inertia (kg m^2).
    seat_mass_kg, spring_n_per_m, viscous_n_s_per_m : float
        Seat mass m_s (kg), suspension spring (N/m) and viscous damping (N s/m) at the pan.
    actuator_tau_s : float
        Time constant tau of each actuator's force (s).

    Returns
    -------
    a : np.ndarray
        (6 + 2n, 6 + 2n) matrix A of x' = A x + B u.
    b : np.ndarray
        (6 + 2n, N_INPUTS) matrix B.
    """
    n = occupant_mass.shape[0]
    m = 6 + 2 * n
    a = np.zeros((m, m))
    b = np.zeros((m, N_INPUTS))
    e_o = np.array([1.0, geometry.occupant_x_m])
    k_q = np.zeros((2, 2))
    for x in (geometry.suspension_front_x_m, geometry.suspension_rear_x_m):
        k_q += 0.5 * np.outer([1.0, x], [1.0, x])
    contact = np.outer(e_o, e_o) + np.diag([0.0, geometry.occupant_contact_half_length_m**2])
    c_q = viscous_n_s_per_m * k_q + seat_damping.sum() * contact
    k_q = spring_n_per_m * k_q + seat_stiffness.sum() * contact
    mq_inv = np.diag([1.0 / seat_mass_kg, 1.0 / geometry.pitch_inertia_kg_m2])
    a[0:2, 2:4] = np.eye(2)
    a[2:4, 0:2] = -mq_inv @ k_q
    a[2:4, 2:4] = -mq_inv @ c_q
    a[2:4, 4:4 + n] = mq_inv @ np.outer(e_o, seat_stiffness)
    a[2:4, 4 + n:4 + 2 * n] = mq_inv @ np.outer(e_o, seat_damping)
    a[2:4, m - 2:m] = mq_inv @ np.array([[1.0, 1.0], [geometry.actuator_front_x_m,
                                                      geometry.actuator_rear_x_m]])
    a[4:4 + n, 4 + n:4 + 2 * n] = np.eye(n)
    minv = np.linalg.inv(occupant_mass) if np.any(occupant_mass) else np.zeros((n, n))
    a[4 + n:4 + 2 * n, 0:2] = minv @ np.outer(seat_stiffness, e_o)
    a[4 + n:4 + 2 * n, 2:4] = minv @ np.outer(seat_damping, e_o)
    a[4 + n:4 + 2 * n, 4:4 + n] = -minv @ stiffness
    a[4 + n:4 + 2 * n, 4 + n:4 + 2 * n] = -minv @ damping
    a[m - 2, m - 2] = a[m - 1, m - 1] = -1.0 / actuator_tau_s
    b[2:4, 0:2] = -np.eye(2)
    if np.any(occupant_mass):
        b[4 + n:4 + 2 * n, 0] = -1.0
        b[4 + n:4 + 2 * n, 1] = -geometry.occupant_x_m
    b[m - 2, 2] = b[m - 1, 3] = 1.0 / actuator_tau_s
    b[2:4, 4:6] = mq_inv
    return a, b


def _parameter_vector(cfg: dict, occ: Occupant, empty: bool, head: dict[int, float],
                      geometry: PanGeometry, mass_factor: float, fs_hz: float) -> np.ndarray:
    """The rig twin's head slots, positions and weights, continuous (A, B) and [Ad | Bd]."""
    body = occ.system
    n = body.mass_kg.shape[0]
    sus = cfg["suspension"]
    params = head_vector(cfg, head, BP_ARRAYS, fs_hz)
    params[BP_X:BP_X + len(GEOMETRY_KEYS)] = geometry.positions()
    span = geometry.sensor_front_x_m - geometry.sensor_rear_x_m
    params[BP_HEAVE_W:BP_HEAVE_W + 2] = [-geometry.sensor_rear_x_m / span,
                                         geometry.sensor_front_x_m / span]
    params[BP_PITCH_W] = 1.0 / span
    a_c, b_c = bounce_pitch_linear_system(
        np.zeros((n, n)) if empty else body.mass_kg * mass_factor, body.damping_n_s_per_m,
        body.stiffness_n_per_m, body.seat_damping_n_s_per_m, body.seat_stiffness_n_per_m,
        geometry, float(sus["seat_mass_kg"]),
        float(sus["spring_n_per_m"]) / float(sus["lever_ratio"]) ** 2, head[RP_CV],
        head[RP_TAUACT])
    ad, bd, *_ = scipy.signal.cont2discrete(
        (a_c, b_c, np.eye(a_c.shape[0]), np.zeros(b_c.shape)), head[RP_DT] / head[RP_NSUB],
        method="zoh")
    params = np.concatenate([params, a_c.ravel(), b_c.ravel(), np.hstack([ad, bd]).ravel()])
    if not np.all(np.isfinite(params)):
        raise InputError("rig-twin-pitch: non-finite parameter (check the TOML files)")
    return params


def _pitch_table(table: dict, arm_m: float) -> dict:
    """The table's pitch channel: the heave channel's wander, distortion and floor of a
    vertical actuator at ``arm_m`` seen in pitch (``bounce_pitch.toml`` [table_pitch])."""
    return {**table, "h2_per_m_s2": table["h2_per_m_s2"] * arm_m,
            "h3_per_m_s2_sq": table["h3_per_m_s2_sq"] * arm_m**2,
            "floor_rms_m_s2": table["floor_rms_m_s2"] / arm_m}


def _head_parameters(cfg: dict, occ: Occupant, schedule, measurement_noise: bool,
                     validated: bool, fs_hz: float) -> dict[int, float]:
    """The rig twin's ``RP_*`` head slots (its own functions), forces per actuator."""
    head = _scalar_parameters(cfg, occ, schedule, 0.0, measurement_noise, fs_hz)
    if validated:
        head.update(_realism_parameters(cfg, measurement_noise))
    count = float(cfg["actuator"]["count"])
    if count != len(COMMAND_NAMES):
        raise InputError("rig_twin.toml [actuator]: rig-twin-pitch needs count = 2")
    _per_actuator(head, count, validated)
    return head


def _per_actuator(head: dict[int, float], count: float, validated: bool) -> None:
    """The rig twin's force values (both actuators together) as one actuator's."""
    for key in (RP_FPEAK, RP_FCONT):
        head[key] /= count
    if validated:
        head[RP_GAIN] /= count
        head[RP_FB] /= count        # the dead zone of the summed force, split evenly
        head[RP_FNOISE] /= math.sqrt(count)   # independent noise in each drive


def _validated_facts(cfg: dict, pitch_cfg: dict, head: dict[int, float]) -> tuple[dict, dict]:
    """The validated twin's table (per base channel) and its facts for the description."""
    val = cfg["validated"]
    heave = table_parameters(val, cfg["calibration"]["table_delay_wander_rms_s"])
    table = {"channels": {"base_heave": heave,
                          "base_pitch": _pitch_table(heave,
                                                     float(pitch_cfg["table_pitch"]["arm_m"]))}}
    return table, {"online_noise_variance": xpc_variance_v2(cfg, "online_noise_variance"),
                   "sensor_v_per_m_s2": sensor_volts_per_m_s2(cfg),
                   "drive_gain_n_per_v": head[RP_GAIN],
                   "xpc_per_command_unit": float(val["drive_gain_n_per_v"]),
                   "calibrated": dict(cfg["calibration"])}


def rig_twin_pitch(
    occupant: Occupant | str | None = "model",
    occupant_mass_kg: float | None = None,
    measurement_noise: bool = True,
    config: dict | None = None,
    pitch_config: dict | None = None,
    occupant_parameters: dict | None = None,
    realism: str | None = None,
) -> Plant:
    """Build the rig-twin-pitch plant (multichannel: see the module docstring).

    Parameters
    ----------
    occupant : Occupant or str or None, optional
        ``"model"`` (5-DOF joint fit), ``"dummy"``, None (empty seat) or an :class:`Occupant`;
        heave only, its force on the pan at ``occupant_x_m``.
    occupant_mass_kg : float or None, optional
        Total occupant mass (masses scaled, 40-120 kg); default as rig-twin.
    measurement_noise : bool, optional
        False switches off accelerometer noise and quantisation.
    config : dict or None, optional
        Parsed ``rig_twin.toml`` (default: the shipped one).
    pitch_config : dict or None, optional
        Parsed ``bounce_pitch.toml`` (default: the shipped one).
    occupant_parameters : dict or None, optional
        Parameters of the 5-DOF model instead of the shipped fit.
    realism : str or None, optional
        ``"validated"`` (commands in V, the rig's imperfections, the table's motion) or
        ``"ideal"`` (linear limit, commands = force demand per actuator in N); default: the
        TOML's.

    Returns
    -------
    Plant
        The multichannel plant: commands :data:`COMMAND_NAMES`, base :data:`BASE_NAMES`,
        sensors :data:`SENSORS`.

    Raises
    ------
    InputError
        For an invalid occupant, mass, realism, actuator count (must be 2) or TOML value.
    """
    cfg = config or load_rig_parameters()
    pitch_cfg = pitch_config or load_pitch_parameters()
    fs_hz, occ, empty = resolved_occupant(cfg, occupant, occupant_parameters)
    _check_seat_couplings(occ)
    schedule = _mass_schedule(occ, empty, occupant_mass_kg, None, cfg, fs_hz)
    realism = checked_realism(cfg, realism, "rig-twin-pitch")
    validated = realism == "validated"
    head = _head_parameters(cfg, occ, schedule, measurement_noise, validated, fs_hz)
    geometry = pan_geometry(pitch_cfg, head[RP_MS])
    facts: dict = {"realism": realism, "geometry": geometry.__dict__.copy()}
    table = None
    if validated:
        table, more = _validated_facts(cfg, pitch_cfg, head)
        facts.update(more)
    n = occ.system.mass_kg.shape[0]
    misc = misc_offset(n)
    limit = head[RP_DAC_MAX] if validated else head[RP_FPEAK]
    return Plant(
        name="rig-twin-pitch",
        code=0,
        fs_hz=fs_hz,
        sensor_names=SENSORS,
        command_limit=limit,
        kernel=bounce_pitch_kernel,
        params=_parameter_vector(cfg, occ, empty, head, geometry, schedule[0], fs_hz),
        initial_state=np.zeros(state_size(n)),
        online_noise_variance=facts.get("online_noise_variance"),
        table=table,
        # each actuator: its own force state x[m - 2 + k] (all of it) and the stroke velocity
        # z' + x_a theta' the kernel keeps for it; the drives of the rig twin's [power]
        actuator_states=tuple((4 + 2 * n + k, misc + BX_VSTROKE + k, 1.0)
                              for k in range(len(COMMAND_NAMES))),
        **plant_fields(cfg, head, validated, misc,
                       IDENTIFICATION_COMMAND_RMS_N / len(COMMAND_NAMES)),
        description={
            "occupant": "empty" if empty else occ.name,
            "occupant_mass_kg": 0.0 if empty else schedule[0] * occ.total_mass_kg,
            "command_limit": limit,
            "continuous_force_n_per_actuator": head[RP_FCONT],
            "identification_base_rms": {
                "base_heave": 1.0,
                "base_pitch": float(pitch_cfg["identification"]["base_pitch_rms_rad_s2"])},
            "units": {"base_pitch": "rad/s^2", "seat_pan_pitch": "rad/s^2"},
            **facts,
        },
        command_names=COMMAND_NAMES,
        base_names=BASE_NAMES,
    )


KIND = register_plant(PlantKind("rig-twin-pitch", rig_twin_pitch,
                                "the rig twin in heave and pitch: front and rear actuator "
                                "driven separately, base in heave and pitch (multichannel)"))
