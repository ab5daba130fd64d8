"""The controller registry: one record per controller kind, declared in the kind's own module.

A :class:`ControllerKind` holds everything the rest of the workbench needs to know of a kind:
its name, the code its kernel dispatches on, the builder (named coefficients -> flat arrays),
the design function ``design(secondary, primary, options) -> (coefficients, notes)``, its
options dataclass (with the defaults), whether it reads the reference accelerometer or tracks
a measured frequency, its default weight limit, how the benchmark sets it up for a scenario,
and the JSON Schema of its coefficients. The command line's choices, the benchmark's list, the
CONTROLLER.json schema's enum and the kernel dispatch all come from :data:`CONTROLLER_KINDS`.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from seatbase.errors import InputError


@dataclass(frozen=True)
class DesignOptions:
    """Options every controller kind takes: the limits written into CONTROLLER.json.

    Attributes
    ----------
    command_limit : |command| limit in the unit of S's input (default 1116: the peak force of
        one actuator in N, thesis Table 5.1).
    error_limit : |error| above it is a watchdog event (error unit, default 100 m/s^2).
    weight_limit : |weight| above it is a watchdog event (None: the kind's default rule).
    watchdog_shrink : factor applied to the weights on a watchdog event (0 = reset).
    """

    command_limit: float = 1116.0
    error_limit: float = 100.0
    weight_limit: float | None = None
    watchdog_shrink: float = 0.0


@dataclass(frozen=True)
class ControllerKind:
    """Everything the workbench knows of one controller kind (see the module docstring).

    Attributes
    ----------
    name : the kind's name (``controller`` in CONTROLLER.json, the CLI choice).
    code : kernel code stored in ``params[0]``.
    build : (coefficients, fs_hz, limits, where) -> (params, state, (lo, hi) of the weights).
    design : (secondary, primary, options) -> (coefficients, design notes).
    options : the kind's frozen options dataclass (a :class:`DesignOptions`).
    kernel : the one-sample numba kernel, the one array interface of every kind:
        ``kernel(state, params, errors (n_err,), reference (n_ref,), frequency_hz,
        commands_out (n_cmd,)) -> None`` (a single-channel kind is the (1, 1) case).
    uses_reference : the kernel reads the base (reference) accelerometer.
    tracks_frequency : (options) -> whether the kernel follows a measured fundamental.
    default_weight_limit : (coefficients, options) -> weight limit when none is given.
    benchmark_options : (scenario, plant, base_rms_m_s2) -> options for a scenario on a plant
        (its targets, the plant's command limit and, where the kind uses them, the plant's
        other levels).
    coefficients_schema : JSON Schema of the ``coefficients`` block.
    description : one line for help texts.
    channels : "single" (the (1, 1) case: one error, one command, no channel counts in
        ``params``) or "multi" (n_err, n_cmd (and n_ref) in ``params[8:11]``, a ``channels``
        block in CONTROLLER.json). Both run in :mod:`design.closed_loop` through the same
        kernel interface; a one-command kind on a plant with several actuators runs ganged.
    """

    name: str
    code: int
    build: Callable[..., tuple]
    design: Callable[..., tuple[dict, dict]]
    options: type
    kernel: Any
    uses_reference: bool
    tracks_frequency: Callable[[Any], bool]
    default_weight_limit: Callable[[dict, Any], float]
    benchmark_options: Callable[..., Any]
    coefficients_schema: dict = field(default_factory=lambda: {"type": "object"})
    description: str = ""
    channels: str = "single"

    def __post_init__(self):
        if self.channels not in CHANNEL_MODES:
            raise ValueError(f"controller {self.name!r}: channels must be one of {CHANNEL_MODES}")


CHANNEL_MODES = ("single", "multi")
CONTROLLER_KINDS: dict[str, ControllerKind] = {}


def register_controller(kind: ControllerKind) -> ControllerKind:
    """Add a kind to :data:`CONTROLLER_KINDS` (its name and code must be new)."""
    for other in CONTROLLER_KINDS.values():
        if other.name != kind.name and other.code == kind.code:
            raise ValueError(f"controller code {kind.code} is taken by {other.name!r}")
    if kind.name in CONTROLLER_KINDS and CONTROLLER_KINDS[kind.name] != kind:
        raise ValueError(f"controller {kind.name!r} is registered already")
    CONTROLLER_KINDS[kind.name] = kind
    return kind


def controller_kind(name: str, where: str = "controller") -> ControllerKind:
    """The registered kind of ``name`` (unknown names: one-line InputError listing them)."""
    if name not in CONTROLLER_KINDS:
        raise InputError(f"{where}: unknown controller {name!r} "
                         f"(one of {', '.join(CONTROLLER_KINDS)})")
    return CONTROLLER_KINDS[name]


def make_options(kind: ControllerKind, values: dict | None = None, where: str = "options",
                 *, texts: dict[str, str] | None = None, sources: dict[str, str] | None = None,
                 **more) -> Any:
    """Build ``kind``'s options dataclass from a mapping (e.g. CONTROLLER.json's
    ``design.options``), keyword values and ``texts`` (command-line ``KEY=VALUE`` strings,
    parsed by the field's type: :func:`parse_option_text`; ``sources`` names where each was
    given, for the messages, default ``where KEY``); unknown names are an InputError listing
    the kind's options; lists become tuples."""
    fields = option_fields(kind.options)
    given = {**(values or {}), **more}
    unknown = sorted(set(given).union(texts or {}) - set(fields))
    if unknown:
        raise InputError(f"{where}: {kind.name} has no option {unknown[0]!r} "
                         f"(its options: {', '.join(sorted(fields))})")
    for name, text in (texts or {}).items():
        label = (sources or {}).get(name, f"{where} {name}")
        given[name] = parse_option_text(fields[name][0], text, label)
    converted = {k: tuple(v) if isinstance(v, list) else v for k, v in given.items()}
    return kind.options(**converted)


def option_fields(options_type: type) -> dict[str, tuple[Any, Any]]:
    """``{name: (type, default)}`` of an options dataclass, in field order (the type resolved
    from its annotation; the default is ``dataclasses.MISSING`` for a required field)."""
    hints = typing.get_type_hints(options_type)
    return {f.name: (hints[f.name], f.default) for f in dataclasses.fields(options_type)}


def type_members(annotation: Any) -> tuple:
    """The members of a union annotation (``float | None`` -> (float, NoneType)), or the
    annotation alone."""
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        return typing.get_args(annotation)
    return (annotation,)


_TRUE, _FALSE = ("true", "yes", "on", "1"), ("false", "no", "off", "0")
_NO = object()   # "not of this type" (None is a value)


def _parse_scalar(member: Any, text: str) -> Any:
    """``text`` as ``member`` (bool, int, float, str, None), or ``_NO`` if it is not one."""
    word = text.strip().lower()
    if member is type(None):
        return None if word in ("none", "null") else _NO
    if member is bool:
        return True if word in _TRUE else False if word in _FALSE else _NO
    if member in (int, float):
        try:
            value = member(text.strip())
        except ValueError:
            return _NO
        return value if math.isfinite(value) else _NO
    if member is str:
        return text
    return _NO


def _parse_member(member: Any, text: str) -> Any:
    """``text`` as one member of a union: a scalar, or a tuple from a comma list."""
    if typing.get_origin(member) is not tuple:
        return _parse_scalar(member, text)
    args = typing.get_args(member)
    items = text.split(",")
    if len(args) == 2 and args[1] is Ellipsis:
        args = (args[0],) * len(items)
    if len(args) != len(items):
        return _NO
    values = tuple(_parse_scalar(a, item) for a, item in zip(args, items, strict=True))
    return _NO if any(v is _NO for v in values) else values



def parse_option_text(annotation: Any, text: str, where: str) -> Any:
    """Parse a command-line value by an option's type annotation.

    float, int and bool (true/false, yes/no, on/off, 1/0) take one value, a tuple a comma list
    (``6,12``; a single value is a 1-tuple), ``None`` the word ``none``, a str any text. In a
    union the members are tried in the order none, bool, int, float, tuple, str, so that
    ``1e-3`` is a number and ``table-8.1-offline`` a name. Raises InputError (naming
    ``where``) when no member takes the text.
    """
    order = (type(None), bool, int, float, tuple, str)
    members = sorted(type_members(annotation),
                     key=lambda m: order.index(typing.get_origin(m) or m)
                     if (typing.get_origin(m) or m) in order else len(order))
    for member in members:
        value = _parse_member(member, text)
        if value is not _NO:
            return value
    raise InputError(f"{where}: {text!r} is not {describe_type(annotation)}")


def describe_type(annotation: Any) -> str:
    """A short text of an option's type for help and error messages (``a number or none``,
    ``a comma list of numbers``, ...)."""
    words = {type(None): "none", bool: "true/false", int: "an integer", float: "a number",
             str: "a text"}
    parts = []
    for member in type_members(annotation):
        if typing.get_origin(member) is tuple:
            args = typing.get_args(member)
            count = "" if len(args) == 2 and args[1] is Ellipsis else f"{len(args)} "
            parts.append(f"a comma list of {count}numbers")
        else:
            parts.append(words.get(member, getattr(member, "__name__", str(member))))
    return " or ".join(parts)


def options_document(options: Any) -> dict:
    """The JSON-able form of an options dataclass (tuples become lists, NaN refused)."""
    out = {}
    for f in dataclasses.fields(options):
        value = getattr(options, f.name)
        if isinstance(value, tuple):
            value = list(value)
        if isinstance(value, float) and not math.isfinite(value):
            raise InputError(f"options.{f.name}: must be finite, got {value}")
        out[f.name] = value
    return out
