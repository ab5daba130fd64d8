"""The ``rig-twin`` plant: the active seat of thesis chapter 5 with an occupant.

:func:`rig_twin` turns ``rig_twin.toml`` (every value with its source) and an occupant (the
fitted 5-DOF model, the test dummy, or the empty seat) into a :class:`Plant` whose kernel is
:func:`design.plants.rig_twin_kernel.rig_twin_kernel` (model and layouts documented there).
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import scipy.signal

from design.plants.base import Occupant, Plant, PlantKind, register_plant
from design.plants.rig_twin_kernel import (
    CODE,
    N_INPUTS,
    RP_AAF,
    RP_ARRAYS,
    RP_CSTOP,
    RP_CV,
    RP_DAC_MAX,
    RP_DAC_Q,
    RP_DELTA,
    RP_DELTA_G,
    RP_DRIFT,
    RP_DT,
    RP_FB,
    RP_FC,
    RP_FCONT,
    RP_FG,
    RP_FNOISE,
    RP_FPEAK,
    RP_GAIN,
    RP_HEAD,
    RP_KSTOP,
    RP_MC_RAMP,
    RP_MC_START,
    RP_MS,
    RP_N,
    RP_NOISE,
    RP_NSUB,
    RP_PELVIS,
    RP_Q,
    RP_REAL,
    RP_SCALE0,
    RP_SCALE1,
    RP_SHOULDER,
    RP_TAUACT,
    RP_TAUTH,
    RP_TRAVEL,
    RS_V,
    RX_RNG,
    RX_SAT,
    RX_STOP,
    rig_misc_offset,
    rig_state_size,
    rig_twin_kernel,
)
from design.plants.shaker_table import table_parameters
from design.power import drive_power
from fitting.models import MechanicalSystem
from seatbase.errors import InputError
from seatbase.files import read_json
from seatbase.units import GRAVITY_M_S2

FS_HZ = 1000.0
RIG_SENSORS = ("seat_pan", "pelvis", "shoulder", "head")
RIG_TWIN_TOML = Path(__file__).with_name("rig_twin.toml")
OCCUPANT_MASS_RANGE_KG = (40.0, 120.0)
IDENTIFICATION_COMMAND_RMS_N = 100.0   # white force demand for identifying S (N), ideal twin
REALISMS = ("validated", "ideal")


def rig_linear_system(occupant_mass, damping, stiffness, seat_damping, seat_stiffness,
                      seat_mass_kg: float, spring_n_per_m: float, viscous_n_s_per_m: float,
                      actuator_tau_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Continuous linear part (A, B) of rig-twin in x = [r_s, v_s, r (n), v (n), F].

    Inputs u = [base acceleration, force demand, non-linear force on the pan]. Seat row:
    (-k r_s - c_v v_s + F + u3 + sum(c_i (v_i - v_s) + k_i (r_i - r_s))) / m_s - a_base; body
    rows: M^-1 (c_seat v_s + k_seat r_s - C v - K r) - a_base (relative coordinates, a
    free-floating occupant); F' = (demand - F) / tau.

    Parameters
    ----------
    occupant_mass, damping, stiffness : np.ndarray
        (n, n) occupant mass (kg; all zero for the empty seat), damping (N s/m), stiffness (N/m).
    seat_damping, seat_stiffness : np.ndarray
        (n,) each body's coupling to the seat pan (N s/m, N/m).
    seat_mass_kg, spring_n_per_m, viscous_n_s_per_m : float
        Seat mass m_s (kg), suspension spring k (N/m) and viscous damping c_v (N s/m) at the pan.
    actuator_tau_s : float
        Time constant tau of the actuator force (s).

    Returns
    -------
    a : np.ndarray
        (3 + 2n, 3 + 2n) matrix A of x' = A x + B u.
    b : np.ndarray
        (3 + 2n, 3) matrix B.
    """
    n = occupant_mass.shape[0]
    m = 3 + 2 * n
    a = np.zeros((m, m))
    b = np.zeros((m, N_INPUTS))
    a[0, 1] = 1.0
    a[1, 0] = -(spring_n_per_m + seat_stiffness.sum()) / seat_mass_kg
    a[1, 1] = -(viscous_n_s_per_m + seat_damping.sum()) / seat_mass_kg
    a[1, 2:2 + n] = seat_stiffness / seat_mass_kg
    a[1, 2 + n:2 + 2 * n] = seat_damping / seat_mass_kg
    a[1, m - 1] = 1.0 / seat_mass_kg
    a[2:2 + n, 2 + n:2 + 2 * n] = np.eye(n)
    minv = np.linalg.inv(occupant_mass) if np.any(occupant_mass) else np.zeros((n, n))
    a[2 + n:2 + 2 * n, 0] = minv @ seat_stiffness
    a[2 + n:2 + 2 * n, 1] = minv @ seat_damping
    a[2 + n:2 + 2 * n, 2:2 + n] = -minv @ stiffness
    a[2 + n:2 + 2 * n, 2 + n:2 + 2 * n] = -minv @ damping
    a[m - 1, m - 1] = -1.0 / actuator_tau_s
    b[1, 0] = -1.0
    b[2 + n:2 + 2 * n, 0] = -1.0 if np.any(occupant_mass) else 0.0
    b[m - 1, 1] = 1.0 / actuator_tau_s
    b[1, 2] = 1.0 / seat_mass_kg
    return a, b


def _mass_scaled(a: np.ndarray, n: int, scale: float) -> np.ndarray:
    out = a.copy()
    out[2 + n:2 + 2 * n, :] /= scale
    return out


def read_toml(toml_path: Path) -> dict:
    """Parse a plant's TOML file; InputError (one line) if it is not valid TOML.

    Parameters
    ----------
    toml_path : Path
        The TOML file.

    Returns
    -------
    dict
        Its contents.

    Raises
    ------
    InputError
        If it is not valid TOML.
    """
    try:
        return tomllib.loads(toml_path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"{toml_path}: not valid TOML ({error})") from None


def load_rig_parameters(path=None) -> dict:
    """Read the rig-twin TOML (default: the shipped ``rig_twin.toml`` beside this module).

    Parameters
    ----------
    path : str or Path or None, optional
        Another rig-twin TOML.

    Returns
    -------
    dict
        Its contents.

    Raises
    ------
    InputError
        If it is not valid TOML.
    """
    return read_toml(Path(path) if path is not None else RIG_TWIN_TOML)


def dummy_occupant(config: dict | None = None) -> Occupant:
    """The 55.2 kg three-segment test dummy of thesis 4.1.2 as a vertical mass chain.

    Parameters
    ----------
    config : dict or None, optional
        The parsed ``rig_twin.toml`` (its [dummy]); None: the shipped file.

    Returns
    -------
    Occupant
        ``dummy``: its first segment coupled to the seat, head output the third.

    Raises
    ------
    InputError
        Unless [dummy] gives 3 positive masses and stiffnesses and 3 non-negative dampings.
    """
    dummy = (config or load_rig_parameters())["dummy"]
    m = np.asarray(dummy["mass_kg"], dtype=float)
    k = np.asarray(dummy["stiffness_n_per_m"], dtype=float)
    c = np.asarray(dummy["damping_n_s_per_m"], dtype=float)
    if not (m.size == k.size == c.size == 3) or np.any(m <= 0) or np.any(k <= 0) or np.any(c < 0):
        raise InputError("rig_twin.toml [dummy]: need 3 positive masses, stiffnesses, dampings")

    def chain(values):
        mat = np.zeros((3, 3))
        for i, v in enumerate(values):  # element i joins body i-1 (or the seat) and body i
            mat[i, i] += v
            if i > 0:
                mat[i - 1, i - 1] += v
                mat[i, i - 1] -= v
                mat[i - 1, i] -= v
        return mat

    return Occupant("dummy", _chain_system(tuple(dummy["body_names"]), np.diag(m), chain(c),
                                           chain(k), np.array([c[0], 0.0, 0.0]),
                                           np.array([k[0], 0.0, 0.0])))


def model_occupant(parameters: dict | None = None, config: dict | None = None) -> Occupant:
    """The vertical 5-DOF occupant of fitting/ (default parameters: the shipped joint fit).

    Parameters
    ----------
    parameters : dict or None, optional
        Parameters of the model (SI units); None: the FIT.json named by [occupant] ``fit``.
    config : dict or None, optional
        The parsed ``rig_twin.toml`` (its [occupant]); None: the shipped file.

    Returns
    -------
    Occupant
        The model's :class:`fitting.models.MechanicalSystem`, named after the model.
    """
    from fitting.model_response import mechanical_system
    from fitting.models import load_model
    from seatbase.shipped import dataset_path

    occ = (config or load_rig_parameters())["occupant"]
    spec = load_model(occ["model"])
    if parameters is None:
        fit_path = dataset_path(occ["fit"])
        parameters = read_json(fit_path)["parameters"]
    return Occupant(occ["model"], mechanical_system(spec, parameters))


def _chain_system(body_names, mass, damping, stiffness, seat_damping, seat_stiffness,
                  head_index: int = 2) -> MechanicalSystem:
    """A :class:`MechanicalSystem` from matrices, with the head output of ``head_index``."""
    return MechanicalSystem(body_names, mass, damping, stiffness, seat_damping, seat_stiffness,
                            head_index, np.eye(len(body_names))[head_index])


def _body_index(occupant: Occupant, name: str) -> int:
    names = occupant.system.body_names
    if name not in names:
        raise InputError(f"occupant {occupant.name}: has no body {name!r} for a sensor")
    return names.index(name)


def resolved_occupant(cfg: dict, occupant, occupant_parameters) -> tuple[float, Occupant, bool]:
    """(fs_hz, occupant, empty) of a rig twin built from ``cfg`` (``rig_twin.toml``).

    The converter delay is checked; the empty seat's placeholder occupant stands in when
    ``occupant`` is None.

    Parameters
    ----------
    cfg : dict
        The parsed ``rig_twin.toml``.
    occupant : Occupant or str or None
        ``"model"``, ``"dummy"``, None (empty seat) or an :class:`Occupant`.
    occupant_parameters : dict or None
        Parameters of the model occupant instead of the shipped fit.

    Returns
    -------
    tuple of (float, Occupant, bool)
        Sampling rate (Hz), the occupant, and whether the seat is empty.

    Raises
    ------
    InputError
        If the converter delay is not one sample or the occupant is not one of those.
    """
    fs_hz = float(cfg.get("fs_hz", FS_HZ))
    if int(cfg["measurement"]["converter_delay_samples"]) != 1:
        raise InputError("rig_twin.toml: converter_delay_samples must be 1 (one-sample delay)")
    occ = _resolve_occupant(occupant, occupant_parameters, cfg)
    empty = occ is None
    return fs_hz, _empty_seat() if empty else occ, empty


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


def _resolve_occupant(occupant, occupant_parameters, cfg) -> Occupant | None:
    if occupant == "model":
        return model_occupant(occupant_parameters, cfg)
    if occupant == "dummy":
        return dummy_occupant(cfg)
    if occupant is None or isinstance(occupant, Occupant):
        return occupant
    raise InputError(f"rig-twin: occupant must be 'model', 'dummy' or none, got {occupant!r}")


def _empty_seat() -> Occupant:
    """One massless placeholder occupant decoupled from everything (the empty seat)."""
    return Occupant("empty", _chain_system(("lower_torso", "upper_torso", "head"), np.eye(3),
                                           np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(3),
                                           np.zeros(3)))


def _check_mass(mass_kg: float) -> None:
    lo, hi = OCCUPANT_MASS_RANGE_KG
    if not (math.isfinite(mass_kg) and lo <= mass_kg <= hi):
        raise InputError(f"rig-twin: occupant mass must be within {lo:g}-{hi:g} kg, "
                         f"got {mass_kg}")


def _mass_schedule(occ: Occupant, empty: bool, occupant_mass_kg, mass_change, cfg,
                   fs_hz: float) -> tuple[float, float, float, float]:
    """(scale0, scale1, start sample, ramp samples) of the occupant's mass factor."""
    if empty:
        if mass_change is not None:
            raise InputError("rig-twin: a mass change needs an occupant")
        return 1.0, 1.0, 1e18, 1.0
    nominal = occ.total_mass_kg
    default_mass = nominal if occ.name == "dummy" else float(cfg["occupant"]["default_mass_kg"])
    mass0 = default_mass if occupant_mass_kg is None else float(occupant_mass_kg)
    _check_mass(mass0)
    scale0 = mass0 / nominal
    if mass_change is None:
        return scale0, scale0, 1e18, 1.0
    start_s, mass1, ramp_s = (float(v) for v in mass_change)
    _check_mass(mass1)
    if start_s < 0 or ramp_s <= 0:
        raise InputError("rig-twin: mass change start must be >= 0 s and ramp > 0 s")
    return scale0, mass1 / nominal, start_s * fs_hz, ramp_s * fs_hz


def _check_seat_couplings(occ: Occupant) -> None:
    body = occ.system
    ones = np.ones(body.mass_kg.shape[0])
    c_rows = body.damping_n_s_per_m @ ones
    k_rows = body.stiffness_n_per_m @ ones
    if not (np.allclose(c_rows, body.seat_damping_n_s_per_m, atol=1e-6 * (1 + np.abs(c_rows).max()))
            and np.allclose(k_rows, body.seat_stiffness_n_per_m,
                            atol=1e-6 * (1 + np.abs(k_rows).max()))):
        raise InputError(f"occupant {occ.name}: only seat (driving-point) couplings are supported")


def _scalar_parameters(cfg: dict, occ: Occupant, schedule, damper_drift_per_s: float,
                       measurement_noise: bool, fs_hz: float) -> dict[int, float]:
    """The ``RP_*`` slots before the arrays, from the TOML file (values at the seat pan)."""
    sus, act, meas = cfg["suspension"], cfg["actuator"], cfg["measurement"]
    ratio = float(sus["lever_ratio"])
    scale0, scale1, start, ramp = schedule
    return {
        RP_DT: 1.0 / fs_hz,
        RP_NSUB: float(int(cfg["integration_substeps"])),
        RP_MS: float(sus["seat_mass_kg"]),
        RP_CV: float(sus["damper_viscous_n_s_per_m"]) / ratio**2,
        RP_FC: float(sus["damper_friction_n"]) / ratio,
        RP_DELTA: float(sus["damper_presliding_m"]) * ratio,
        RP_KSTOP: float(sus["end_stop_stiffness_n_per_m"]),
        RP_CSTOP: float(sus["end_stop_damping_n_s_per_m"]),
        RP_TRAVEL: float(sus["end_stop_travel_m"]),
        RP_FPEAK: float(act["count"]) * float(act["peak_force_n"]),
        RP_FCONT: float(act["count"]) * float(act["continuous_force_n"]),
        RP_TAUTH: float(act["thermal_time_constant_s"]),
        RP_TAUACT: 1.0 / (2 * math.pi * float(act["bandwidth_hz"])),
        RP_NOISE: float(meas["noise_rms_m_s2"]) if measurement_noise else 0.0,
        RP_Q: float(meas["quantisation_m_s2"]) if measurement_noise else 0.0,
        RP_N: float(occ.system.mass_kg.shape[0]),
        RP_MC_START: start,
        RP_MC_RAMP: ramp,
        RP_SCALE0: scale0,
        RP_SCALE1: scale1,
        RP_DRIFT: float(damper_drift_per_s),
        RP_PELVIS: float(_body_index(occ, "lower_torso")),
        RP_SHOULDER: float(_body_index(occ, "upper_torso")),
        RP_HEAD: float(occ.system.head_index),
    }


def sensor_volts_per_m_s2(cfg: dict) -> float:
    """The xPC input volts per m/s^2 of an accelerometer channel (validated twin).

    Parameters
    ----------
    cfg : dict
        The parsed ``rig_twin.toml``.

    Returns
    -------
    float
        Sensitivity (V/g) times conditioner gain over g, in V per m/s^2.
    """
    val = cfg["validated"]
    return float(val["sensitivity_v_per_g"]) * float(val["conditioner_gain"]) / GRAVITY_M_S2


def xpc_variance_v2(cfg: dict, key: str) -> float:
    """A noise variance of [validated] given in the xPC signal's unit as the command's V^2.

    The TOML gives it in N^2 per actuator (thesis 5.2.3); it is divided by the drive's N per V
    squared.

    Parameters
    ----------
    cfg : dict
        The parsed ``rig_twin.toml``.
    key : str
        The variance's key in [validated].

    Returns
    -------
    float
        The variance in V^2.
    """
    val = cfg["validated"]
    return float(val[key]) / float(val["drive_gain_n_per_v"]) ** 2


def _realism_parameters(cfg: dict, measurement_noise: bool) -> dict[int, float]:
    """The ``RP_*`` slots of the validated twin's effects (``rig_twin.toml`` [validated],
    [calibration]); the noise and quantisation of the sensors are replaced by its own."""
    val = cfg["validated"]
    vmax = float(val["dac_range_v"])
    adc_step = 2.0 * float(val["adc_range_v"]) / 2.0 ** int(val["adc_bits"])
    return {
        RP_REAL: 1.0,
        RP_GAIN: float(cfg["actuator"]["count"]) * float(val["drive_gain_n_per_v"]),
        RP_DAC_Q: 2.0 * vmax / 2.0 ** int(val["dac_bits"]),
        RP_DAC_MAX: vmax,
        RP_FNOISE: float(val["force_noise_rms_n"]),
        RP_FG: float(val["guide_friction_n"]),
        RP_DELTA_G: float(val["guide_presliding_m"]),
        RP_FB: float(val["backlash_force_n"]),
        RP_Q: adc_step / sensor_volts_per_m_s2(cfg) if measurement_noise else 0.0,
    }


def head_vector(cfg: dict, head: dict[int, float], size: int, fs_hz: float) -> np.ndarray:
    """The first ``size`` parameter slots: the ``head`` slots and the anti-aliasing filter.

    Unit drive gain unless ``head`` gives one; the filter's coefficients at ``RP_AAF``.

    Parameters
    ----------
    cfg : dict
        The parsed ``rig_twin.toml``.
    head : dict of int to float
        ``RP_*`` slot -> value.
    size : int
        Number of slots (``RP_ARRAYS``).
    fs_hz : float
        Sampling rate in Hz (of the 2nd-order Butterworth anti-aliasing filter).

    Returns
    -------
    np.ndarray
        (size,) parameter slots.
    """
    params = np.zeros(size)
    params[RP_GAIN] = 1.0
    for key, value in head.items():
        params[key] = value
    b, a = scipy.signal.butter(2, float(cfg["measurement"]["antialias_cutoff_hz"]), fs=fs_hz)
    params[RP_AAF:RP_AAF + 5] = [b[0], b[1], b[2], a[1], a[2]]
    return params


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


def _parameter_vector(cfg: dict, occ: Occupant, empty: bool, head: dict[int, float],
                      fs_hz: float) -> np.ndarray:
    """Scalars, anti-aliasing filter, continuous (A, B) and the sampled [Ad | Bd] per mass
    factor (layout in :mod:`design.plants.rig_twin_kernel`)."""
    body = occ.system
    n = body.mass_kg.shape[0]
    sus = cfg["suspension"]
    params = head_vector(cfg, head, RP_ARRAYS, fs_hz)
    a_c, b_c = rig_linear_system(
        np.zeros((n, n)) if empty else body.mass_kg, body.damping_n_s_per_m,
        body.stiffness_n_per_m, body.seat_damping_n_s_per_m, body.seat_stiffness_n_per_m,
        float(sus["seat_mass_kg"]), float(sus["spring_n_per_m"]) / float(sus["lever_ratio"])**2,
        head[RP_CV], head[RP_TAUACT],
    )
    sampled = []
    for s in (head[RP_SCALE0], head[RP_SCALE1]):
        ad, bd, *_ = scipy.signal.cont2discrete(
            (_mass_scaled(a_c, n, s), b_c, np.eye(a_c.shape[0]), np.zeros(b_c.shape)),
            head[RP_DT] / head[RP_NSUB], method="zoh")
        sampled.append(np.hstack([ad, bd]).ravel())
    params = np.concatenate([params, a_c.ravel(), b_c.ravel(), *sampled])
    if not np.all(np.isfinite(params)):
        raise InputError("rig-twin: non-finite parameter (check rig_twin.toml and the fit)")
    return params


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
