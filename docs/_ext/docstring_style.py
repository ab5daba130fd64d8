"""Griffe extension for the API pages: reads this project's docstrings as they are written.

The docstrings are numpy style with two habits the numpy parser does not know:

- an item written on one line as ``name : what it is (unit).``, with the description where the
  parser expects a type (the type is in the signature's annotation). An item whose text after
  the colon does not look like a type is rewritten as ``name`` followed by its indented
  description, so that the page shows the annotation as the type and the text as the
  description. A short type-like text (``int``, ``(n,) array``, ``str or None``) is left alone;
- Sphinx roles (``:func:`name```, ``:class:`~pkg.Name```). They become cross-references that
  link where the object is documented and stay plain code where it is not (optional
  references: no warning), so no docstring needs editing for the site.

Only the text the parser reads changes; the source files are untouched.
"""

from __future__ import annotations

import re

from griffe import Extension, Object

SECTIONS = {"Parameters", "Attributes", "Returns", "Yields", "Raises", "Other Parameters"}
_UNDERLINE = re.compile(r"^\s*-{3,}\s*$")
_ITEM = re.compile(r"^(?P<indent>\s*)(?P<names>[*\w][\w, *]*?)\s+:\s+(?P<text>\S.*)$")
_ROLE = re.compile(r":(?:py:)?(?P<role>func|class|meth|mod|data|attr|exc|obj):`(?P<target>[^`]+)`")
_RAISED = re.compile(r"^(?P<name>[A-Z]\w*(?:Error|Exception|Warning))\b[\s:,]*(?P<text>.*)$")
_TYPE_WORDS = 4


def looks_like_type(text: str) -> bool:
    """True for a short type such as ``int``, ``(n_f,) array``, ``float, optional``."""
    words = text.replace(", ", ",").split()
    return (len(words) <= _TYPE_WORDS and not text.rstrip().endswith((".", ";", ":"))
            and words[0].lower() not in {"a", "an", "the"} and ";" not in text)


def split_items(docstring: str) -> str:
    """Rewrite ``name : description`` items of the numpy sections as ``name`` + description,
    and free text under Returns or Raises as an unnamed item with that description."""
    lines = docstring.split("\n")
    out: list[str] = []
    section, free_text = None, False
    for number, line in enumerate(lines):
        following = lines[number + 1] if number + 1 < len(lines) else ""
        if _UNDERLINE.match(following) and line.strip():
            section, free_text = line.strip(), False
            out.append(line)
            continue
        if not line.strip() or _UNDERLINE.match(line):
            free_text = False
            out.append(line)
            continue
        base = line == line.lstrip()
        returns = section in {"Returns", "Yields"}
        match = _ITEM.match(line) if section in SECTIONS and base else None
        if free_text and base and not match:
            out.append(f"    {line}")  # a further line of the free text
        elif match and not looks_like_type(match["text"]):
            # "name" names a parameter; in Returns, "name :" (a bare word would be a type)
            out.append(match["names"] + (" :" if returns else ""))
            out.append(f"    {match['text']}")
        elif returns and base and not match and not looks_like_type(line):
            out.append(":")  # an unnamed return value whose text is its description
            out.append(f"    {line}")
            free_text = True
        elif section == "Raises" and base and (raised := _RAISED.match(line)) and raised["text"]:
            out.append(raised["name"])
            out.append(f"    {raised['text']}")
            free_text = True
        else:
            out.append(line)
    return "\n".join(out)


def cross_references(docstring: str, obj: Object) -> str:
    """Sphinx roles as optional autorefs: a link where the target is documented."""
    module = obj.module.path if obj.module is not None else obj.path

    def identifier(target: str) -> tuple[str, str]:
        shown = target.lstrip("~")
        if target.startswith("~"):
            shown = shown.rsplit(".", 1)[-1]
        name = target.lstrip("~")
        if name.startswith("."):
            package = module.rsplit(".", 1)[0] if obj.module and not obj.module.is_package \
                else module
            name = package + name
        elif "." not in name or name.split(".", 1)[0] not in {
                "seatbase", "fitting", "sysid", "design", "activeseat"}:
            name = f"{module}.{name}"
        return name, shown

    def replace(match: re.Match) -> str:
        name, shown = identifier(match["target"])
        return f'<autoref identifier="{name}" optional><code>{shown}</code></autoref>'

    return _ROLE.sub(replace, docstring)


class ProjectDocstrings(Extension):
    """Applies :func:`split_items` and :func:`cross_references` to every docstring."""

    def on_object(self, *, obj: Object, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = cross_references(split_items(obj.docstring.value), obj)
