"""The documentation: a short README, an MkDocs nav whose pages exist, links that resolve.

The strict site build itself (``mkdocs build --strict``) runs in ``.ci/run``, not here.
"""

import re
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
README_MAX_LINES = 250

# [text](target) or [text](target "title"); images too. Code is removed before matching.
_LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_FENCE = re.compile(r"^(```|~~~).*?^\1", re.S | re.M)
_CODE_SPAN = re.compile(r"`[^`\n]*`")


def _nav_pages(node):
    """Every page path named in an MkDocs nav (nested lists of {title: page-or-list})."""
    if isinstance(node, str):
        yield node
    elif isinstance(node, list):
        for item in node:
            yield from _nav_pages(item)
    elif isinstance(node, dict):
        for value in node.values():
            yield from _nav_pages(value)


def _relative_links(markdown_file):
    """(target, line) of every relative link outside code in one Markdown file."""
    text = markdown_file.read_text(encoding="utf-8")
    text = _FENCE.sub(lambda m: "\n" * m.group(0).count("\n"), text)
    text = _CODE_SPAN.sub("", text)
    for match in _LINK.finditer(text):
        target = match.group(1)
        if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
            continue  # a URL (http:, mailto:, ...) or an anchor on the same page
        yield target.split("#", 1)[0], text.count("\n", 0, match.start()) + 1


def _markdown_files():
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def test_readme_is_short():
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines"


def test_readme_keeps_the_two_fresh_machine_commands():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "pip install . && activeseat run --out out" in readme
    assert 'pip install ".[test]" && ruff check . && python -m pytest' in readme


def test_every_nav_page_exists():
    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))
    docs_dir = ROOT / config.get("docs_dir", "docs")
    pages = list(_nav_pages(config["nav"]))
    assert len(pages) >= 10
    missing = [page for page in pages if not (docs_dir / page).is_file()]
    assert not missing, f"nav pages missing from {docs_dir.name}/: {missing}"


def test_every_relative_link_resolves():
    broken = []
    for markdown_file in _markdown_files():
        for target, line in _relative_links(markdown_file):
            if not (markdown_file.parent / target).exists():
                broken.append(f"{markdown_file.relative_to(ROOT)}:{line}: {target}")
    assert not broken, "broken links:\n" + "\n".join(broken)


def test_link_check_sees_a_broken_link(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(
        "[ok](page.md) [gone](missing.md#x) [web](https://example.org) `[code](no.md)`\n",
        encoding="utf-8",
    )
    targets = [target for target, _ in _relative_links(page)]
    assert targets == ["page.md", "missing.md"]


def test_ci_builds_the_site_strictly():
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    build = [line for line in ci.splitlines() if "mkdocs build" in line]
    assert build and "--strict" in build[0]
    # --quiet hides the warnings that --strict counts: the build would pass with them.
    assert "--quiet" not in build[0] and " -q" not in build[0]
