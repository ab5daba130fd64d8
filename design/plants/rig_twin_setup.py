"""Setting up the ``rig-twin`` plant from ``rig_twin.toml``: the file and the occupant.

Reading the TOML file (every value with its source), the occupant (the fitted 5-DOF model,
the test dummy, or the empty seat), its mass schedule and the checks on both; used by
:mod:`design.plants.rig_twin` and :mod:`design.plants.bounce_pitch`.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np

from design.plants.base import Occupant
from fitting.models import MechanicalSystem
from seatbase.errors import InputError
from seatbase.files import read_json

FS_HZ = 1000.0
RIG_TWIN_TOML = Path(__file__).with_name("rig_twin.toml")
OCCUPANT_MASS_RANGE_KG = (40.0, 120.0)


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
