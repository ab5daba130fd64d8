"""SWEEP.toml: the base case and the factors of a sweep, read and checked in full.

A sweep file names the base case and the factors (see the README section "Sweeps")::

    plant = "rig-twin"                    # optional: the scenario's plant
    scenario = "rig-single-6hz-sp1"
    controllers = ["fxlms", "lqg"]
    design = "full-factorial"             # or "random" / "latin-hypercube" with samples = N
    seed = 0                              # sampling seed; also the run seed without a seed factor
    [options]                             # fixed inputs of every case (any factor name)
    time_constant_s = 1.0
    [factors]
    occupant_mass_kg = { range = [40.0, 120.0], levels = 5 }
    s_gain_error_db = { values = [-6.0, 0.0, 6.0] }
    subject = { csv = "subjects.csv" }    # rows of fitted body-model parameters
    body.k1 = { distribution = "normal", mean = 1.2e5, std = 2e4, bounds = [5e4, 2e5] }

A factor is ``values`` (a list; a bare list is the same), a ``range`` (with ``levels``: evenly
spaced levels; without: continuous, random and Latin-hypercube designs only), a seeded
``distribution`` ("uniform" low/high, "normal" mean/std, "lognormal" median/sigma, each
optionally truncated to ``bounds``; with ``levels``: that many seeded draws) or, for
``subject``, a ``csv`` of parameter sets. ``controllers`` restricts a factor to some of the
sweep's controllers; a design factor (``step_size``, ``time_constant_s``, ``effort_weight``)
applies by default to the controllers that take it. Every value is checked against the
factor's limits here, so that a sweep never starts on input it would refuse case by case.
"""

from __future__ import annotations

import math
import os
import tomllib
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import scipy.stats

from design.sweep.case import BaseInfo, resolve_base
from fitting.models import load_model
from seatbase.errors import InputError
from seatbase.files import read_text

DESIGNS = ("full-factorial", "random", "latin-hypercube")
TOP_KEYS = ("plant", "scenario", "controllers", "design", "seed", "samples", "options",
            "factors")
FACTOR_KEYS = ("values", "range", "levels", "distribution", "csv", "controllers", "seed",
               "bounds", "low", "high", "mean", "std", "median", "sigma")
DISTRIBUTIONS = {"uniform": ("low", "high"), "normal": ("mean", "std"),
                 "lognormal": ("median", "sigma")}
BODY_PREFIX = "body."
SUBJECT = "subject"
#: Fitted parameter sets sit on their bounds to the solver's tolerance (the shipped fit has
#: m4 = 19.9999999 for a bound of 20): a CSV value may exceed a bound by this share of its span.
BOUND_SLACK = 1e-6


@dataclass(frozen=True)
class Limits:
    """What values a factor takes: its unit, inclusive bounds (None: unbounded), whether the
    lower bound is excluded (a strictly positive quantity) and whether it is an integer."""

    unit: str
    lower: float | None = None
    upper: float | None = None
    lower_open: bool = False
    integer: bool = False

    def check(self, where: str, value: float) -> None:
        """Raise InputError unless ``value`` is within the limits."""
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InputError(f"{where}: {value!r} is not a number")
        if self.integer and (not float(value).is_integer() or value < 0):
            raise InputError(f"{where}: {value!r} is not a non-negative integer")
        if not math.isfinite(value):
            raise InputError(f"{where}: {value!r} is not finite")
        low_ok = (self.lower is None or value > self.lower if self.lower_open
                  else self.lower is None or value >= self.lower)
        if not low_ok or (self.upper is not None and value > self.upper):
            raise InputError(f"{where}: {value:g} {self.unit} is outside {self.describe()}")

    def describe(self) -> str:
        """The limits as text, e.g. ``40-120 kg`` or ``> 0 s``."""
        if self.lower is not None and self.upper is not None:
            return f"{self.lower:g}-{self.upper:g} {self.unit}"
        if self.lower is not None:
            return f"{'>' if self.lower_open else '>='} {self.lower:g} {self.unit}"
        return "any value"


#: The factors a sweep knows (besides ``body.<parameter>`` and ``subject``) and their limits.
FACTORS: dict[str, Limits] = {
    "occupant_mass_kg": Limits("kg", 40.0, 120.0),
    "s_gain_error_db": Limits("dB", -20.0, 20.0),
    "s_phase_error_deg": Limits("deg", -180.0, 180.0),
    "tone_hz": Limits("Hz", 0.5, 80.0),
    "step_size": Limits("(absolute step)", 0.0, None, lower_open=True),
    "time_constant_s": Limits("s", 0.0, None, lower_open=True),
    "effort_weight": Limits("(1)", 0.0, None),
    "seed": Limits("(1)", 0.0, None, integer=True),
}
DESIGN_FACTORS = ("step_size", "time_constant_s", "effort_weight")


@dataclass(frozen=True)
class Factor:
    """One factor: discrete ``levels`` or a continuous quantile function ``continuous``.

    ``levels`` are the column values; ``level_inputs[i]`` the case inputs of level i (for
    ``subject``: the label and every ``body.<parameter>`` of its CSV row). ``continuous`` is
    (kind, parameters, bounds) of a distribution ("uniform" for a continuous range).
    """

    name: str
    levels: tuple[Any, ...] | None
    level_inputs: tuple[tuple[tuple[str, Any], ...], ...] | None
    continuous: tuple[str, tuple[float, ...], tuple[float, float] | None] | None
    controllers: tuple[str, ...]
    limits: Limits | None

    @property
    def columns(self) -> tuple[str, ...]:
        """The row columns this factor fills (its name, plus the CSV's parameters)."""
        if self.level_inputs is None:
            return (self.name,)
        return tuple(k for k, _ in self.level_inputs[0])

    def inputs_at(self, u: float) -> dict[str, Any]:
        """The case inputs for the unit-interval coordinate ``u`` (0 <= u < 1)."""
        if self.levels is not None:
            i = min(int(u * len(self.levels)), len(self.levels) - 1)
            return dict(self.level_inputs[i]) if self.level_inputs else {self.name: self.levels[i]}
        kind, params, bounds = self.continuous
        return {self.name: float(_quantile(kind, params, bounds, np.array([u]))[0])}


@dataclass(frozen=True)
class Sweep:
    """A checked SWEEP.toml (see the module docstring); ``options`` and ``factors`` in file
    order; ``text`` the file's text (kept with the results)."""

    source: str
    text: str
    plant: str
    scenario: str
    controllers: tuple[str, ...]
    design: str
    samples: int | None
    seed: int | None
    options: tuple[tuple[str, Any], ...]
    factors: tuple[Factor, ...]

    @property
    def factor_columns(self) -> tuple[str, ...]:
        """Every factor column of the result rows, in order."""
        return tuple(c for f in self.factors for c in f.columns)

    def describe(self) -> dict:
        """A plain description of the sweep (written to ``sweep.json``)."""
        return {
            "plant": self.plant, "scenario": self.scenario,
            "controllers": list(self.controllers), "design": self.design,
            "samples": self.samples, "seed": self.seed, "options": dict(self.options),
            "factors": [{"name": f.name, "columns": list(f.columns),
                         "controllers": list(f.controllers),
                         "levels": None if f.levels is None else list(f.levels),
                         "continuous": None if f.continuous is None else
                         {"kind": f.continuous[0], "parameters": list(f.continuous[1]),
                          "bounds": None if f.continuous[2] is None else list(f.continuous[2])}}
                        for f in self.factors],
        }


def load_sweep(path: str | os.PathLike) -> Sweep:
    """Read and check a SWEEP.toml; every problem is a one-line InputError naming the key."""
    path = Path(path)
    text = read_text(path)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"{path}: not valid TOML ({error})") from None
    return parse_sweep(raw, path, text)


def parse_sweep(raw: dict, path: Path, text: str = "") -> Sweep:
    """Check the parsed TOML ``raw`` of ``path`` (relative CSV paths are taken from its folder)."""
    where = str(path)
    _no_unknown(where, raw, TOP_KEYS, "key")
    scenario = _string(where, raw, "scenario")
    controllers = raw.get("controllers")
    if (not isinstance(controllers, list) or not controllers
            or not all(isinstance(c, str) for c in controllers)):
        raise InputError(f"{where}: controllers must be a non-empty list of controller names")
    if len(set(controllers)) != len(controllers):
        raise InputError(f"{where}: controllers: a controller is listed twice")
    plant = raw.get("plant")
    if plant is not None and not isinstance(plant, str):
        raise InputError(f"{where}: plant must be a plant name")
    info = resolve_base(plant, scenario, tuple(controllers))
    design = raw.get("design", "full-factorial")
    if design not in DESIGNS:
        raise InputError(f"{where}: design must be one of {', '.join(DESIGNS)}, got {design!r}")
    seed = raw.get("seed")
    if seed is not None:
        FACTORS["seed"].check(f"{where}: seed", seed)
        seed = int(seed)
    samples = raw.get("samples")
    if design == "full-factorial":
        if samples is not None:
            raise InputError(f"{where}: samples: only for a random or latin-hypercube design")
    else:
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise InputError(f"{where}: design = {design!r} needs samples = N (a positive "
                             f"integer), got {samples!r}")
        if seed is None:
            raise InputError(f"{where}: design = {design!r} needs a seed (seed = N)")
    factors_raw = _flatten_body(where, raw.get("factors", {}), "factors")
    options_raw = _flatten_body(where, raw.get("options", {}), "options")
    options = tuple((name, _option(where, name, value, info))
                    for name, value in options_raw.items())
    factors = tuple(_factor(where, path.parent, name, spec, info, tuple(controllers), design, seed)
                    for name, spec in factors_raw.items())
    columns = [c for f in factors for c in f.columns] + [n for n, _ in options]
    duplicated = sorted({c for c in columns if columns.count(c) > 1})
    if duplicated:
        raise InputError(f"{where}: {', '.join(duplicated)} given twice (as a factor, an option "
                         f"or a column of a subject CSV)")
    return Sweep(str(path), text, info.plant, scenario, tuple(controllers), design, samples,
                 seed, options, factors)


def _no_unknown(where: str, table: dict, known: tuple[str, ...], what: str) -> None:
    for key in table:
        if key not in known:
            raise InputError(f"{where}: unknown {what} {key!r} (known: {', '.join(known)})")


def _string(where: str, raw: dict, key: str) -> str:
    value = raw.get(key)
    if not isinstance(value, str) or not value:
        raise InputError(f"{where}: {key} must be given as a name")
    return value


def _flatten_body(where: str, table: Any, section: str) -> dict:
    """``body.k1 = ...`` (a TOML sub-table) and ``"body.k1" = ...`` both become ``body.k1``."""
    if not isinstance(table, dict):
        raise InputError(f"{where}: [{section}] must be a table")
    out = {}
    for key, value in table.items():
        if key == "body" and isinstance(value, dict):
            out.update({f"{BODY_PREFIX}{k}": v for k, v in value.items()})
        else:
            out[key] = value
    return out


def _limits(where: str, name: str, info: BaseInfo) -> Limits:
    """The limits of factor ``name``; unknown names are an InputError listing the known ones."""
    if name in FACTORS:
        if name == "tone_hz" and not info.single_tone:
            raise InputError(f"{where}: tone_hz needs a scenario with one fixed tone per segment "
                             f"({info.scenario} is not)")
        return FACTORS[name]
    if name.startswith(BODY_PREFIX):
        bounds = _body_bounds(where, info)
        parameter = name[len(BODY_PREFIX):]
        if parameter not in bounds:
            raise InputError(f"{where}: {name}: {info.occupant_model} has no parameter "
                             f"{parameter!r} (known: {', '.join(bounds)})")
        b = bounds[parameter]
        return Limits("(SI)", b.lower, b.upper)
    known = [*FACTORS, f"{BODY_PREFIX}<parameter>", SUBJECT]
    raise InputError(f"{where}: unknown factor {name!r} (known: {', '.join(known)})")


def _body_bounds(where: str, info: BaseInfo) -> dict:
    if info.occupant_model is None:
        raise InputError(f"{where}: body-model factors need a plant with an occupant model "
                         f"({info.plant} has none)")
    return dict(load_model(info.occupant_model).bounds)


def _option(where: str, name: str, value: Any, info: BaseInfo) -> Any:
    if name == SUBJECT:
        raise InputError(f"{where}: options.subject: a subject CSV is a factor, not an option")
    limits = _limits(f"{where}: options.{name}", name, info)
    limits.check(f"{where}: options.{name}", value)
    return int(value) if limits.integer else float(value)


def _factor(where: str, folder: Path, name: str, spec: Any, info: BaseInfo,
            controllers: tuple[str, ...], design: str, seed: int | None) -> Factor:
    here = f"{where}: factors.{name}"
    if isinstance(spec, list):
        spec = {"values": spec}
    if not isinstance(spec, dict):
        raise InputError(f"{here}: give values, a range, a distribution or a csv")
    _no_unknown(here, spec, FACTOR_KEYS, "key")
    applies = _applies_to(here, name, spec.get("controllers"), info, controllers)
    forms = [k for k in ("values", "range", "distribution", "csv") if k in spec]
    if len(forms) != 1:
        raise InputError(f"{here}: give exactly one of values, range, distribution, csv")
    form = forms[0]
    allowed = {"values": {"values"}, "range": {"range", "levels"}, "csv": {"csv"},
               "distribution": {"distribution", "levels", "seed", "bounds",
                                *DISTRIBUTIONS.get(spec.get("distribution"), ())}}[form]
    extra = sorted(set(spec) - allowed - {"controllers"})
    if extra:
        raise InputError(f"{here}: {', '.join(extra)} does not go with {form}")
    if name == SUBJECT:
        if form != "csv":
            raise InputError(f"{here}: subject takes csv = \"FILE.csv\" (one subject a row)")
        labels, inputs = _subject_csv(here, folder / str(spec["csv"]), info)
        return Factor(name, labels, inputs, None, applies, None)
    limits = _limits(here, name, info)
    if form == "csv":
        raise InputError(f"{here}: csv is for the subject factor only")
    if form == "values":
        values = spec["values"]
        if not isinstance(values, list) or not values:
            raise InputError(f"{here}: values must be a non-empty list")
        for v in values:
            limits.check(here, v)
        levels = tuple(int(v) if limits.integer else float(v) for v in values)
        if len(set(levels)) != len(levels):
            raise InputError(f"{here}: a value is listed twice")
        return Factor(name, levels, None, None, applies, limits)
    if limits.integer:
        raise InputError(f"{here}: an integer factor takes a list of values")
    levels_n = spec.get("levels")
    if levels_n is not None and (isinstance(levels_n, bool) or not isinstance(levels_n, int)
                                 or levels_n < 2):
        raise InputError(f"{here}: levels must be an integer >= 2, got {levels_n!r}")
    if levels_n is None and design == "full-factorial":
        raise InputError(f"{here}: a full-factorial design needs levels = N for a {form}")
    if form == "range":
        lo, hi = _pair(here, spec["range"], "range")
        if not lo < hi:
            raise InputError(f"{here}: empty range [{lo:g}, {hi:g}] (give low < high)")
        limits.check(here, lo)
        limits.check(here, hi)
        if levels_n is None:
            return Factor(name, None, None, ("uniform", (lo, hi), None), applies, limits)
        return Factor(name, tuple(float(v) for v in np.linspace(lo, hi, levels_n)), None, None,
                      applies, limits)
    kind, params, bounds = _distribution(here, spec, limits)
    if levels_n is None:
        if "seed" in spec:
            raise InputError(f"{here}: seed: in a {design} design the sweep's seed draws every "
                             f"factor (remove this one)")
        return Factor(name, None, None, (kind, params, bounds), applies, limits)
    draw_seed = spec.get("seed", seed)
    if draw_seed is None:
        raise InputError(f"{here}: a distribution needs a seed (seed = N here or at the top)")
    FACTORS["seed"].check(f"{here}: seed", draw_seed)
    rng = np.random.default_rng([int(draw_seed), zlib.crc32(name.encode())])
    draws = np.sort(_quantile(kind, params, bounds, rng.random(levels_n)))
    return Factor(name, tuple(float(v) for v in draws), None, None, applies, limits)


def _applies_to(here: str, name: str, given: Any, info: BaseInfo,
                controllers: tuple[str, ...]) -> tuple[str, ...]:
    takers = controllers
    if name in DESIGN_FACTORS:
        takers = tuple(c for c in controllers if name in info.design_options[c])
        if not takers:
            raise InputError(f"{here}: none of the controllers ({', '.join(controllers)}) "
                             f"takes {name}")
    if given is None:
        return takers
    if (not isinstance(given, list) or not given
            or not all(isinstance(c, str) for c in given)):
        raise InputError(f"{here}: controllers must be a non-empty list of names")
    for c in given:
        if c not in takers:
            raise InputError(f"{here}: controllers: {c!r} is not one of the sweep's controllers "
                             f"that take {name} ({', '.join(takers)})")
    return tuple(c for c in controllers if c in given)


def _pair(here: str, value: Any, key: str) -> tuple[float, float]:
    if (not isinstance(value, list) or len(value) != 2
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)):
        raise InputError(f"{here}: {key} must be [low, high]")
    return float(value[0]), float(value[1])


def _distribution(here: str, spec: dict, limits: Limits):
    kind = spec["distribution"]
    if kind not in DISTRIBUTIONS:
        raise InputError(f"{here}: distribution must be one of {', '.join(DISTRIBUTIONS)}, "
                         f"got {kind!r}")
    params = []
    for key in DISTRIBUTIONS[kind]:
        value = spec.get(key)
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
                value):
            raise InputError(f"{here}: a {kind} distribution needs {key} = a number")
        params.append(float(value))
    if kind == "uniform" and not params[0] < params[1]:
        raise InputError(f"{here}: empty range [{params[0]:g}, {params[1]:g}] (give low < high)")
    if kind != "uniform" and not params[1] > 0:
        raise InputError(f"{here}: {DISTRIBUTIONS[kind][1]} must be > 0")
    if kind == "lognormal" and not params[0] > 0:
        raise InputError(f"{here}: median must be > 0")
    bounds = None
    if "bounds" in spec:
        bounds = _pair(here, spec["bounds"], "bounds")
        if not bounds[0] < bounds[1]:
            raise InputError(f"{here}: empty bounds [{bounds[0]:g}, {bounds[1]:g}]")
        base = _frozen(kind, tuple(params))
        if not base.cdf(bounds[1]) - base.cdf(bounds[0]) > 1e-9:
            raise InputError(f"{here}: bounds hold no probability of the distribution")
    support = _quantile(kind, tuple(params), bounds, np.array([0.0, 1.0]))
    for end in support:
        try:
            limits.check(here, float(end))
        except InputError:
            raise InputError(f"{here}: the distribution reaches {end:g}, outside "
                             f"{limits.describe()} (give bounds = [low, high] within them)"
                             ) from None
    return kind, tuple(params), bounds


def _frozen(kind: str, params: tuple[float, ...]):
    if kind == "uniform":
        return scipy.stats.uniform(loc=params[0], scale=params[1] - params[0])
    if kind == "normal":
        return scipy.stats.norm(loc=params[0], scale=params[1])
    return scipy.stats.lognorm(s=params[1], scale=params[0])


def _quantile(kind: str, params: tuple[float, ...], bounds: tuple[float, float] | None,
              u: np.ndarray) -> np.ndarray:
    """Quantile function of the (truncated) distribution at ``u`` in [0, 1]."""
    dist = _frozen(kind, params)
    if bounds is None:
        return dist.ppf(u)
    lo, hi = dist.cdf(bounds[0]), dist.cdf(bounds[1])
    return np.clip(dist.ppf(lo + u * (hi - lo)), bounds[0], bounds[1])


def _subject_csv(here: str, path: Path, info: BaseInfo):
    """Rows of body-model parameters: labels and the inputs of each row."""
    bounds = _body_bounds(here, info)
    try:
        frame = pd.read_csv(path, dtype=str, keep_default_na=False)
    except FileNotFoundError:
        raise InputError(f"{here}: {path}: file not found") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as error:
        raise InputError(f"{here}: {path}: not a readable CSV ({str(error).splitlines()[0]})"
                         ) from None
    frame.columns = [str(c).strip() for c in frame.columns]
    missing = [p for p in bounds if p not in frame.columns]
    if missing:
        raise InputError(f"{path}: column(s) {', '.join(missing)} missing ({info.occupant_model} "
                         f"needs {', '.join(bounds)}, plus an optional subject column)")
    unknown = [c for c in frame.columns if c not in bounds and c != SUBJECT]
    if unknown:
        raise InputError(f"{path}: unknown column(s) {', '.join(unknown)} (not parameters of "
                         f"{info.occupant_model})")
    if frame.empty:
        raise InputError(f"{path}: no rows (one subject a row)")
    labels, inputs = [], []
    for i, row in frame.iterrows():
        label = str(row[SUBJECT]).strip() if SUBJECT in frame.columns else f"row{i + 1}"
        values = [(SUBJECT, label)]
        for p, b in bounds.items():
            try:
                value = float(row[p])
            except ValueError:
                raise InputError(f"{path}: row {i + 1} ({label}): column {p} is not a number "
                                 f"({row[p]!r})") from None
            slack = BOUND_SLACK * (b.upper - b.lower)
            if not (math.isfinite(value) and b.lower - slack <= value <= b.upper + slack):
                raise InputError(f"{path}: row {i + 1} ({label}): column {p} = {value:g} is "
                                 f"outside its bounds [{b.lower:g}, {b.upper:g}]")
            values.append((f"{BODY_PREFIX}{p}", value))
        labels.append(label)
        inputs.append(tuple(values))
    if len(set(labels)) != len(labels):
        raise InputError(f"{path}: a subject label is used twice")
    return tuple(labels), tuple(inputs)
