"""The files generated from the controller registry are current (``python -m
design.controllers.codegen`` rewrites them), and the C sources compare kind codes only by the
generated macros."""

import re

import design.controllers  # noqa: F401  (registers the built-in kinds)
from design.controllers import CONTROLLER_KINDS, codegen
from design.controllers.controller_dispatch import BUILTIN_CODES

C_SOURCES = sorted(codegen.KINDS_HEADER_PATH.parent.glob("*.c"))


def test_dispatch_module_is_generated_from_the_registry():
    assert codegen.DISPATCH_PATH.read_text() == codegen.dispatch_source(), (
        "controller_dispatch.py is stale: run python -m design.controllers.codegen")


def test_kind_codes_header_is_generated_from_the_registry():
    assert codegen.KINDS_HEADER_PATH.read_text() == codegen.kinds_header_source(), (
        "design/c/activeseat_kinds.h is stale: run python -m design.controllers.codegen")


def test_every_built_in_kind_is_dispatched_and_has_a_c_code():
    assert set(BUILTIN_CODES) == {k.code for k in codegen.builtin_kinds()}
    assert set(BUILTIN_CODES) == {k.code for k in CONTROLLER_KINDS.values()}
    header = codegen.kinds_header_source()
    for kind in CONTROLLER_KINDS.values():
        assert f"#define {codegen.macro_name(kind.name)} " in header


def test_a_new_kind_makes_the_generated_files_stale(monkeypatch):
    fxlms = CONTROLLER_KINDS["fxlms"]
    monkeypatch.setitem(CONTROLLER_KINDS, "fxlms-copy",
                        type(fxlms)(**{**fxlms.__dict__, "name": "fxlms-copy", "code": 99}))
    assert "99" in codegen.dispatch_source()
    assert codegen.dispatch_source() != codegen.DISPATCH_PATH.read_text()
    assert re.search(r"#define AS_KIND_FXLMS_COPY +99\n", codegen.kinds_header_source())


def test_c_sources_compare_kind_codes_by_macro_only():
    assert C_SOURCES
    for path in C_SOURCES:
        text = path.read_text()
        literal = re.findall(r"(?:kind|params\[P_KIND\])\s*==\s*\d", text)
        assert not literal, f"{path.name}: literal kind code {literal}"
        if "P_KIND" in text:
            assert '#include "activeseat_kinds.h"' in text, path.name
