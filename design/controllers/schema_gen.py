"""The CONTROLLER.json schema, generated from the controller registry.

``design/schema/controller.schema.json`` is written by :func:`write_controller_schema` and not
edited by hand: it is the common part (``design/schema/controller.common.json``: the fields
every CONTROLLER.json holds and the shared definitions the kinds' schemas refer to) with, from
:data:`design.controllers.registry.CONTROLLER_KINDS`, the ``controller`` enum, one rule per kind
(its ``coefficients_schema`` and the JSON Schema of its options dataclass for
``design.options``: each field's type and default) and the comfort weighting names
(:data:`sysid.iso2631.WEIGHTINGS`). A kind's ``coefficients_schema`` may carry ``$defs`` of its
own; they are moved to the document's ``$defs`` (a name defined twice must mean the same).

``python -m design.controllers.schema_gen`` rewrites the file; ``tests/test_registry.py`` fails
when the committed file differs from what the registry generates.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import sys
import typing
from pathlib import Path

from design.controllers.registry import (
    CONTROLLER_KINDS,
    ControllerKind,
    option_fields,
    type_members,
)
from seatbase.files import atomic_write_text

SCHEMA_DIR = Path(__file__).resolve().parents[1] / "schema"
SCHEMA_PATH = SCHEMA_DIR / "controller.schema.json"
COMMON_PATH = SCHEMA_DIR / "controller.common.json"
GENERATED_COMMENT = ("Generated from the registry (design.controllers.registry.CONTROLLER_KINDS) "
                     "by design/controllers/schema_gen.py; do not edit: run "
                     "`python -m design.controllers.schema_gen`.")
_SCALARS = {type(None): "null", bool: "boolean", int: "integer", float: "number", str: "string",
            dict: "object", list: "array"}


def builtin_kinds() -> tuple[ControllerKind, ...]:
    """The kinds defined in the ``design`` package (the shipped schema's), in code order;
    kinds registered by plug-ins or scripts are added at load time (:func:`with_kinds`)."""
    return tuple(kind for kind in _by_code(CONTROLLER_KINDS.values())
                 if kind.design.__module__.startswith("design."))


def _by_code(kinds) -> list[ControllerKind]:
    return sorted(kinds, key=lambda kind: kind.code)


def type_schema(annotation) -> dict:
    """JSON Schema of a value of a Python type annotation (float, int, bool, str, None,
    tuple[float, ...], fixed tuples and unions of them; other types: any value)."""
    members = type_members(annotation)
    if len(members) > 1:
        parts = [type_schema(member) for member in members]
        if all(set(part) == {"type"} for part in parts):
            return {"type": [part["type"] for part in parts]}
        return {"anyOf": parts}
    member = members[0]
    if typing.get_origin(member) is tuple:
        args = typing.get_args(member)
        if len(args) == 2 and args[1] is Ellipsis:
            return {"type": "array", "items": type_schema(args[0])}
        return {"type": "array", "prefixItems": [type_schema(a) for a in args],
                "minItems": len(args), "maxItems": len(args)}
    if member in _SCALARS:
        return {"type": _SCALARS[member]}
    return {}


def _plain(value):
    """A default as JSON (tuples as lists)."""
    return [_plain(v) for v in value] if isinstance(value, tuple | list) else value


def options_schema(options_type: type) -> dict:
    """JSON Schema of ``design.options`` for an options dataclass: one property per field with
    its type and default; other names are refused (as the loader refuses them)."""
    properties = {}
    for name, (annotation, default) in option_fields(options_type).items():
        properties[name] = type_schema(annotation)
        if default is not dataclasses.MISSING:
            properties[name]["default"] = _plain(default)
    return {"type": "object", "additionalProperties": False, "properties": properties}


def kind_rule(kind: ControllerKind) -> tuple[dict, dict]:
    """(the ``allOf`` rule of ``kind``, the ``$defs`` its coefficients schema brings)."""
    coefficients = copy.deepcopy(kind.coefficients_schema)
    defs = coefficients.pop("$defs", {})
    rule = {"if": {"properties": {"controller": {"const": kind.name}}},
            "then": {"properties": {
                "coefficients": coefficients,
                "design": {"properties": {"options": options_schema(kind.options)}}}}}
    return rule, defs


def _add_defs(document: dict, defs: dict, kind: ControllerKind) -> None:
    for name, definition in defs.items():
        known = document["$defs"].setdefault(name, definition)
        if known != definition:
            raise ValueError(f"controller {kind.name!r}: $defs {name!r} differs from the one "
                             "already in the schema")


def with_kinds(document: dict, kinds) -> dict:
    """Add ``kinds`` (enum, rule and ``$defs``) to ``document`` (a controller schema, changed
    in place) where its enum lacks them; return it."""
    enum = document["properties"]["controller"].setdefault("enum", [])
    rules = document.setdefault("allOf", [])
    for kind in kinds:
        if kind.name in enum:
            continue
        rule, defs = kind_rule(kind)
        _add_defs(document, defs, kind)
        enum.append(kind.name)
        rules.append(rule)
    return document


def controller_schema() -> dict:
    """The CONTROLLER.json schema of the built-in kinds, as the shipped file holds it."""
    from sysid.iso2631 import WEIGHTINGS

    common = json.loads(COMMON_PATH.read_text(encoding="utf-8"))
    common.pop("$comment", None)
    names = common["$defs"]["comfort_weighting"]["oneOf"][1]["properties"]["name"]
    names.clear()
    names["enum"] = list(WEIGHTINGS)
    return {"$comment": GENERATED_COMMENT, **with_kinds(common, builtin_kinds())}


def schema_text() -> str:
    """:func:`controller_schema` as the file's text (2-space indent, final newline)."""
    return json.dumps(controller_schema(), indent=2) + "\n"


def write_controller_schema(path: str | Path = SCHEMA_PATH) -> Path:
    """Write :func:`controller_schema` to ``path`` (atomically); return the path."""
    return atomic_write_text(path, schema_text())


def main() -> int:
    """Rewrite the shipped schema file and say where."""
    print(f"wrote {write_controller_schema()}")
    return 0


if __name__ == "__main__":   # importing design.controllers (the parent) registered the kinds
    sys.exit(main())
