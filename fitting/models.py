"""Lumped-parameter models of the seated human body, declared as data and read from TOML.

A model (:class:`ModelSpec`, read from a TOML file, see ``datasets/models/``) has bodies with
masses, springs and dampers (couplings) between bodies or from a body to the moving base
(``seat`` or ``backrest``, both moving with the excitation), optional pendulum bodies (the
head-neck rotation of the fore-and-aft model) and a head body whose motion is the STHT output.
Its matrices M, C, K and its frequency responses are assembled by :mod:`fitting.model_response`.
"""


from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from seatbase.errors import InputError
from seatbase.files import read_json, read_text
from seatbase.shipped import datasets_dir

BASES = ("seat", "backrest")

Term = str | float | tuple[str, ...]


@dataclass(frozen=True)
class Bound:
    """Initial value and bounds of one parameter (SI units)."""

    initial: float
    lower: float
    upper: float


@dataclass(frozen=True)
class Pendulum:
    """A body that rotates on its parent: translation = parent + length * theta."""

    parent: str
    length: Term
    stiffness: Term
    damping: Term
    gravity: str  # "inverted" (above the pivot), "hanging" or "none"


@dataclass(frozen=True)
class Body:
    """One rigid mass; ``mass`` is a parameter name, a number (kg) or a tuple of names summed."""

    name: str
    mass: Term
    pendulum: Pendulum | None = None


@dataclass(frozen=True)
class Coupling:
    """A parallel spring and damper from ``support`` (a body or the base) to ``body``."""

    support: str
    body: str
    stiffness: Term
    damping: Term
    driving_point: bool


@dataclass(frozen=True)
class ModelSpec:
    """A model declared as data (see the module docstring)."""

    name: str
    direction: str
    description: str
    head: str
    bodies: tuple[Body, ...]
    couplings: tuple[Coupling, ...]
    parameter_names: tuple[str, ...]
    bounds: Mapping[str, Bound] | None
    reference_parameters: Mapping[str, float] | None
    path: str

    @property
    def body_names(self) -> tuple[str, ...]:
        """Names of the bodies (one generalised coordinate each), in declared order.

        Returns
        -------
        tuple of str
            The bodies' names.
        """
        return tuple(b.name for b in self.bodies)


@dataclass(frozen=True)
class MechanicalSystem:
    """Assembled matrices of a model in its generalised coordinates (SI units).

    The base motion z0 enters as ``f = seat_damping * dz0/dt + seat_stiffness * z0``; the
    body's force on the seat is ``sum(seat_damping * (dz - dz0) + seat_stiffness * (z - z0))``
    (for models whose couplings to the base are all driving-point couplings). ``head_output``
    maps the coordinates to the head translation (row ``head_index`` of the identity for a
    model without pendulum).
    """

    body_names: tuple[str, ...]
    mass_kg: np.ndarray
    damping_n_s_per_m: np.ndarray
    stiffness_n_per_m: np.ndarray
    seat_damping_n_s_per_m: np.ndarray
    seat_stiffness_n_per_m: np.ndarray
    head_index: int
    head_output: np.ndarray


# ----------------------------------------------------------------------------- reading


def _models_dir() -> Path:
    return datasets_dir() / "models"


def library() -> tuple[str, ...]:
    """Names of the library models, sorted.

    Every ``datasets/models/*.toml`` except the ``example-*`` files (which document the
    format). A new body model is one TOML file there.

    Returns
    -------
    tuple of str
        The model names (file stems).
    """
    return tuple(sorted(p.stem for p in _models_dir().glob("*.toml")
                        if not p.stem.startswith("example-")))


def read_bounds_csv(path: str | os.PathLike) -> dict[str, Bound]:
    """Read a ``name,initial,lower,upper`` CSV; raise InputError for an inconsistent row.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV of parameter bounds (SI units).

    Returns
    -------
    dict of str to Bound
        Parameter name -> its initial value and bounds.

    Raises
    ------
    InputError
        If the file is missing or unreadable, a column is missing, a value is not a finite
        number, a lower bound is not positive, or lower <= initial <= upper does not hold.
    """
    path = Path(path)
    frame = _read_table(path, ("name", "initial", "lower", "upper"))
    bounds = {}
    for _, row in frame.iterrows():
        name = str(row["name"]).strip()
        bound = Bound(*(_number(path, row[c], c, name) for c in ("initial", "lower", "upper")))
        _check_bound(path, name, bound)
        bounds[name] = bound
    return bounds


def _check_bound(where: Path | str, name: str, bound: Bound) -> None:
    if not bound.lower > 0:
        raise InputError(f"{where}: parameter '{name}' has a non-positive lower bound")
    if bound.lower > bound.upper:
        raise InputError(
            f"{where}: parameter '{name}' has lower bound {bound.lower:g} > upper {bound.upper:g}"
        )
    if not bound.lower <= bound.initial <= bound.upper:
        raise InputError(
            f"{where}: parameter '{name}' initial value {bound.initial:g} is outside its bounds "
            f"[{bound.lower:g}, {bound.upper:g}]"
        )


def _read_table(path: Path, columns: tuple[str, ...]) -> pd.DataFrame:
    try:
        frame = pd.read_csv(path, dtype=str, keep_default_na=False)
    except FileNotFoundError as error:
        raise InputError(f"{path}: file not found") from error
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as error:
        raise InputError(f"{path}: not a readable CSV ({str(error).splitlines()[0]})") from error
    frame.columns = [str(c).strip() for c in frame.columns]
    for column in columns:
        if column not in frame.columns:
            raise InputError(f"{path}: column '{column}' is missing")
    return frame


def _number(path: Path | str, text: Any, column: str, name: str) -> float:
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise InputError(
            f"{path}: column '{column}' of parameter '{name}' is not a number ({text!r})"
        ) from None
    if not math.isfinite(value):
        raise InputError(f"{path}: column '{column}' of parameter '{name}' is not finite")
    return value


def read_parameter_values(path: str | os.PathLike, model: str | None = None) -> dict[str, float]:
    """Read parameter values: a JSON object with a ``parameters`` mapping or a ``name,value`` CSV.

    A CSV with a ``model`` column (Table 3.6) keeps only the rows of ``model``.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.json`` file (e.g. a FIT.json) or a CSV.
    model : str or None, optional
        The model whose rows a CSV with a ``model`` column contributes.

    Returns
    -------
    dict of str to float
        Parameter name -> value (SI units).

    Raises
    ------
    InputError
        If the file is unreadable, a JSON file has no ``parameters`` mapping, a CSV lacks
        ``name`` or ``value``, or a value is not a finite number.
    """

    path = Path(path)
    if path.suffix.lower() == ".json":
        payload = read_json(path)
        if not isinstance(payload, dict) or not isinstance(payload.get("parameters"), dict):
            raise InputError(f"{path}: JSON has no 'parameters' mapping")
        items = payload["parameters"].items()
    else:
        frame = _read_table(path, ("name", "value"))
        if model is not None and "model" in frame.columns:
            frame = frame[frame["model"].str.strip() == model]
        items = zip(frame["name"].str.strip(), frame["value"], strict=True)
    values = {}
    for name, value in items:
        if isinstance(value, bool):
            raise InputError(f"{path}: parameter '{name}' is not a number ({value!r})")
        values[str(name)] = _number(path, value, "value", name)
    return values


def _term(where: str, value: Any, what: str) -> Term:
    if isinstance(value, bool):
        raise InputError(f"{where}: {what} must be a parameter name, a number or a list of names")
    if isinstance(value, int | float):
        if not math.isfinite(value) or value < 0:
            raise InputError(f"{where}: {what} must be a finite non-negative number")
        return float(value)
    if isinstance(value, str) and value.strip():
        return value.strip()
    if isinstance(value, list) and value and all(isinstance(v, str) for v in value):
        return tuple(v.strip() for v in value)
    raise InputError(f"{where}: {what} must be a parameter name, a number or a list of names")


def _names_of(term: Term) -> tuple[str, ...]:
    if isinstance(term, str):
        return (term,)
    if isinstance(term, tuple):
        return term
    return ()


def load_model(name_or_path: str | os.PathLike) -> ModelSpec:
    """Load a library model by name (see :func:`library`) or a model TOML file.

    Parameters
    ----------
    name_or_path : str or os.PathLike
        A library name or the path of a ``.toml`` model file.

    Returns
    -------
    ModelSpec
        The parsed and validated model.

    Raises
    ------
    InputError
        If the name is not in the library and is not a ``.toml`` path, the file is not valid
        TOML, or the model is inconsistent (missing keys, unknown bodies, bad terms or bounds).
    """
    text = str(name_or_path)
    if text in library():
        path = _models_dir() / f"{text}.toml"
    elif text.lower().endswith(".toml"):
        path = Path(text)
    else:
        raise InputError(
            f"unknown model {text!r} (library: {', '.join(library())}; or give a .toml file)"
        )
    try:
        raw = tomllib.loads(read_text(path))
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"{path}: not valid TOML ({error})") from error
    return _parse_model(raw, path)


def _parse_model(raw: dict, path: Path) -> ModelSpec:
    where = str(path)
    for key in ("name", "direction", "head", "bodies", "couplings"):
        if key not in raw:
            raise InputError(f"{where}: key '{key}' is missing")
    direction = raw["direction"]
    if direction not in ("vertical", "fore-and-aft"):
        raise InputError(f"{where}: direction must be 'vertical' or 'fore-and-aft'")
    bodies = []
    for i, item in enumerate(raw["bodies"]):
        if not isinstance(item, dict) or "name" not in item or "mass" not in item:
            raise InputError(f"{where}: body {i + 1} needs a name and a mass")
        name = str(item["name"])
        if name in BASES or name in [b.name for b in bodies]:
            raise InputError(f"{where}: body name '{name}' is reserved or repeated")
        pendulum = None
        if "pendulum" in item:
            pend = item["pendulum"]
            for key in ("parent", "length", "stiffness", "damping"):
                if key not in pend:
                    raise InputError(f"{where}: pendulum of body '{name}' needs '{key}'")
            gravity = pend.get("gravity", "inverted")
            if gravity not in ("inverted", "hanging", "none"):
                raise InputError(f"{where}: pendulum gravity must be inverted, hanging or none")
            pendulum = Pendulum(
                parent=str(pend["parent"]),
                length=_term(where, pend["length"], f"pendulum length of '{name}'"),
                stiffness=_term(where, pend["stiffness"], f"pendulum stiffness of '{name}'"),
                damping=_term(where, pend["damping"], f"pendulum damping of '{name}'"),
                gravity=gravity,
            )
        bodies.append(Body(name, _term(where, item["mass"], f"mass of body '{name}'"), pendulum))
    if not bodies:
        raise InputError(f"{where}: the model has no bodies")
    names = [b.name for b in bodies]
    by_name = {b.name: b for b in bodies}
    for body in bodies:
        if body.pendulum is not None:
            parent = body.pendulum.parent
            if parent not in by_name:
                raise InputError(
                    f"{where}: pendulum of body '{body.name}' refers to undefined body '{parent}'"
                )
            if by_name[parent].pendulum is not None:
                raise InputError(f"{where}: pendulum parent '{parent}' must not be a pendulum")
    couplings = []
    for i, item in enumerate(raw["couplings"]):
        between = item.get("between") if isinstance(item, dict) else None
        if not (isinstance(between, list) and len(between) == 2):
            raise InputError(f"{where}: coupling {i + 1} needs between = [support, body]")
        support, body = (str(x) for x in between)
        for end in (support, body):
            if end not in names and end not in BASES:
                raise InputError(f"{where}: coupling {i + 1} refers to undefined body '{end}'")
        if body in BASES or support == body:
            raise InputError(f"{where}: coupling {i + 1} must end on a body other than its support")
        for key in ("stiffness", "damping"):
            if key not in item:
                raise InputError(f"{where}: coupling {i + 1} needs '{key}'")
        couplings.append(
            Coupling(
                support=support,
                body=body,
                stiffness=_term(where, item["stiffness"], f"stiffness of coupling {i + 1}"),
                damping=_term(where, item["damping"], f"damping of coupling {i + 1}"),
                driving_point=bool(item.get("driving_point", support in BASES)),
            )
        )
    if not any(c.support in BASES for c in couplings):
        raise InputError(f"{where}: no coupling to the seat or backrest (nothing excites it)")
    if not any(c.driving_point for c in couplings):
        raise InputError(f"{where}: no coupling is marked driving_point")
    head = str(raw["head"])
    if head not in names:
        raise InputError(f"{where}: head refers to undefined body '{head}'")
    used: list[str] = []
    for body in bodies:
        used += _names_of(body.mass)
        if body.pendulum is not None:
            p = body.pendulum
            used += _names_of(p.length) + _names_of(p.stiffness) + _names_of(p.damping)
    for c in couplings:
        used += _names_of(c.stiffness) + _names_of(c.damping)
    parameter_names = tuple(dict.fromkeys(used))
    bounds = _model_bounds(raw, path, parameter_names)
    reference = None
    if "reference_parameters" in raw:
        ref_path = path.parent / raw["reference_parameters"]
        table = read_parameter_values(ref_path, model=str(raw["name"]))
        reference = {n: table[n] for n in parameter_names if n in table}
        if len(reference) != len(parameter_names):
            raise InputError(f"{ref_path}: lacks values for model '{raw['name']}'")
    return ModelSpec(
        name=str(raw["name"]),
        direction=direction,
        description=str(raw.get("description", "")),
        head=head,
        bodies=tuple(bodies),
        couplings=tuple(couplings),
        parameter_names=parameter_names,
        bounds=bounds,
        reference_parameters=reference,
        path=str(path),
    )


def _model_bounds(raw: dict, path: Path, names: tuple[str, ...]) -> dict[str, Bound] | None:
    table: dict[str, Bound] = {}
    if "bounds" in raw:
        table.update(read_bounds_csv(path.parent / raw["bounds"]))
    for name, item in raw.get("parameters", {}).items():
        if not isinstance(item, dict):
            raise InputError(f"{path}: [parameters.{name}] must be a table")
        for key in ("initial", "lower", "upper"):
            if key not in item:
                raise InputError(f"{path}: parameter '{name}' needs '{key}'")
        bound = Bound(*(_number(path, item[k], k, name) for k in ("initial", "lower", "upper")))
        _check_bound(path, name, bound)
        table[name] = bound
    if not table:
        return None
    missing = [n for n in names if n not in table]
    if missing:
        raise InputError(f"{path}: no bounds for parameter(s) {', '.join(missing)}")
    return {n: table[n] for n in names}


def thesis_parameters(name: str) -> dict[str, float]:
    """Published parameters of a library model: Table 3.4 (gan2015-*) or Table 3.6 (others).

    Parameters
    ----------
    name : str
        A library model name.

    Returns
    -------
    dict of str to float
        Parameter name -> published value (SI units).

    Raises
    ------
    InputError
        If the model is unknown or has no published parameters.
    """
    spec = load_model(name)
    if spec.reference_parameters is None:
        raise InputError(f"model '{name}' has no published parameters")
    return dict(spec.reference_parameters)


def check_parameters(spec: ModelSpec, parameters: Mapping[str, float], where: str) -> None:
    """Raise InputError unless ``parameters`` gives a finite positive-or-zero value for each.

    Parameters
    ----------
    spec : ModelSpec
        The model whose ``parameter_names`` must all be given.
    parameters : Mapping[str, float]
        Parameter values (SI units); extra names are ignored.
    where : str
        Where the values come from, for the error message.

    Raises
    ------
    InputError
        If a parameter is missing, not finite or negative.
    """
    missing = [n for n in spec.parameter_names if n not in parameters]
    if missing:
        raise InputError(f"{where}: missing parameter(s) {', '.join(missing)} of {spec.name}")
    for n in spec.parameter_names:
        value = parameters[n]
        if not math.isfinite(value) or value < 0:
            raise InputError(f"{where}: parameter '{n}' must be finite and non-negative")
