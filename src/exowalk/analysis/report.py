"""One self-contained HTML report built from sections (figures, tables, text).

Every stage of ``exowalk reproduce`` contributes ``Section`` objects; figures are PNG files
written beside ``report.html`` and linked by relative path, so the folder can be moved or
zipped as a whole.
"""

from __future__ import annotations

import html
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path


@dataclass
class Figure:
    path: str  # relative to the report's folder
    caption: str


@dataclass
class Table:
    caption: str
    header: list[str]
    rows: list[list[object]]


@dataclass
class Section:
    title: str
    text: list[str] = field(default_factory=list)  # paragraphs, plain text (escaped)
    figures: list[Figure] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    code: list[str] = field(default_factory=list)  # preformatted blocks (a config, a command)


_CSS = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
h1{border-bottom:2px solid #444}h2{margin-top:2em;border-bottom:1px solid #bbb}
figure{margin:1.2em 0}figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:.92em;color:#444;margin-top:.3em}
table{border-collapse:collapse;margin:1em 0;font-size:.92em}
td,th{border:1px solid #bbb;padding:.25em .6em;text-align:left}th{background:#eee}
caption{caption-side:top;text-align:left;font-weight:600;padding:.3em 0}
.meta{color:#666;font-size:.85em}
pre{background:#f6f6f6;padding:.6em;overflow-x:auto;font-size:.85em}
"""


def _cell(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return html.escape(str(v))


def render(sections: list[Section], title: str, meta: str = "") -> str:
    out = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    stamp = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    out.append(f"<p class='meta'>generated {stamp}. {html.escape(meta)}</p>")
    if len(sections) > 1:
        out.append("<ul>")
        for i, s in enumerate(sections):
            out.append(f"<li><a href='#s{i}'>{html.escape(s.title)}</a></li>")
        out.append("</ul>")
    for i, s in enumerate(sections):
        out.append(f"<h2 id='s{i}'>{html.escape(s.title)}</h2>")
        for p in s.text:
            out.append(f"<p>{html.escape(p)}</p>")
        for c in s.code:
            out.append(f"<pre>{html.escape(c)}</pre>")
        for t in s.tables:
            out.append(f"<table><caption>{html.escape(t.caption)}</caption><tr>")
            out.extend(f"<th>{html.escape(h)}</th>" for h in t.header)
            out.append("</tr>")
            for row in t.rows:
                out.append("<tr>" + "".join(f"<td>{_cell(c)}</td>" for c in row) + "</tr>")
            out.append("</table>")
        for f in s.figures:
            out.append(
                f"<figure><img src='{html.escape(f.path)}' alt='{html.escape(f.caption)}'>"
                f"<figcaption>{html.escape(f.caption)}</figcaption></figure>"
            )
    out.append("</body></html>")
    return "\n".join(out)


def write_report(out_dir: Path, sections: list[Section], title: str, meta: str = "") -> Path:
    path = Path(out_dir) / "report.html"
    path.write_text(render(sections, title, meta))
    return path
