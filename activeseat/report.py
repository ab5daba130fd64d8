"""The self-contained HTML report of ``activeseat run``: tables and embedded PNG figures.

A :class:`Section` holds a heading, paragraphs, tables and figures; :func:`render_report` turns
sections into one HTML page. The sections of a run are built in :mod:`activeseat.report_sections`.
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass, field

import pandas as pd


@dataclass(frozen=True)
class Section:
    """One section of the report.

    Parameters
    ----------
    heading : str
        Section title.
    paragraphs : list of str
        Plain-text paragraphs (escaped on rendering).
    tables : list of (caption, DataFrame)
        Tables rendered with pandas.
    figures : list of (caption, PNG bytes)
        Figures embedded as base64 data URIs, so the report is one file.
    """

    heading: str
    paragraphs: list[str] = field(default_factory=list)
    tables: list[tuple[str, pd.DataFrame]] = field(default_factory=list)
    figures: list[tuple[str, bytes]] = field(default_factory=list)


_STYLE = """
body { font-family: sans-serif; max-width: 1100px; margin: 2em auto; color: #222; }
h1 { border-bottom: 2px solid #444; } h2 { margin-top: 2em; border-bottom: 1px solid #aaa; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 3px 8px; text-align: right; }
th { background: #eee; } caption { font-weight: bold; text-align: left; padding: 4px 0; }
figure { margin: 1em 0; } figcaption { font-size: 0.9em; color: #555; }
img { max-width: 100%; }
"""


def render_report(title: str, sections: list[Section]) -> str:
    """Render the sections as one self-contained HTML page."""
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    for section in sections:
        parts.append(f"<h2>{html.escape(section.heading)}</h2>")
        parts.extend(f"<p>{html.escape(text)}</p>" for text in section.paragraphs)
        for caption, table in section.tables:
            table_html = table.to_html(na_rep="-", float_format=lambda v: f"{v:.3g}",
                                       index=not isinstance(table.index, pd.RangeIndex))
            parts.append(table_html.replace(">", f"><caption>{html.escape(caption)}</caption>", 1))
        for caption, png in section.figures:
            encoded = base64.b64encode(png).decode("ascii")
            parts.append(
                f'<figure><img alt="{html.escape(caption)}" src="data:image/png;base64,{encoded}">'
                f"<figcaption>{html.escape(caption)}</figcaption></figure>"
            )
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
