"""The report's blocks rendered: :func:`render_markdown` (``report.md``, figures linked as files beside it)
and :func:`render_html` (one self-contained page: inline CSS from :mod:`anavi.report.templates`, figures
base64-embedded, a table of contents of the sections).  ``**bold**`` and ```code``` are the only inline
markup."""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Sequence

from anavi.report.blocks import Block, Bullets, Code, Figure, Heading, Para, Table
from anavi.report.templates import CSS, PAGE

__all__ = ["render_html", "render_markdown"]


def _md_cell(s: str) -> str:
    return s.replace("|", "\\|").replace("\n", " ")



def render_markdown(blocks: Sequence[Block], figures_dir: str = "figures") -> str:
    """Markdown of the blocks; figures are linked as ``<figures_dir>/<name>``."""
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out.append("#" * b.level + " " + b.text)
        elif isinstance(b, Para):
            out.append(b.text)
        elif isinstance(b, Bullets):
            out.append("\n".join(f"- {x}" for x in b.items))
        elif isinstance(b, Table):
            lines = ["| " + " | ".join(_md_cell(h) for h in b.headers) + " |",
                     "| " + " | ".join("---:" if n else "---" for n in b.numeric) + " |"]
            lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in b.rows]
            out.append("\n".join(lines))
        elif isinstance(b, Figure):
            out.append(f"![{b.caption}]({figures_dir}/{b.name})\n\n*{b.caption}*")
        elif isinstance(b, Code):
            out.append(f"```{b.lang}\n{b.text.rstrip()}\n```")
    return "\n\n".join(out) + "\n"



_INLINE = re.compile(r"\*\*(.+?)\*\*|`([^`]+)`")



def _inline(text: str) -> str:
    parts, pos = [], 0
    for m in _INLINE.finditer(text):
        parts.append(html.escape(text[pos:m.start()]))
        parts.append(f"<strong>{_inline(m.group(1))}</strong>" if m.group(1) is not None
                     else f"<code>{html.escape(m.group(2))}</code>")
        pos = m.end()
    parts.append(html.escape(text[pos:]))
    return "".join(parts)



_NUM = ' class="num"'



def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")



def render_html(blocks: Sequence[Block], title: str, version: str = "") -> str:
    """One self-contained HTML page of the blocks (inline CSS, figures as base64 ``data:`` URLs)."""
    body: list[str] = []
    toc = [b.text for b in blocks if isinstance(b, Heading) and b.level == 2]
    for b in blocks:
        if isinstance(b, Heading):
            body.append(f'<h{b.level} id="{_slug(b.text)}">{_inline(b.text)}</h{b.level}>')
            if b.level == 1 and toc:
                body.append('<nav class="toc">' + " · ".join(f'<a href="#{_slug(t)}">{html.escape(t)}</a>'
                                                             for t in toc) + "</nav>")
        elif isinstance(b, Para):
            body.append(f"<p>{_inline(b.text)}</p>")
        elif isinstance(b, Bullets):
            body.append("<ul>" + "".join(f"<li>{_inline(x)}</li>" for x in b.items) + "</ul>")
        elif isinstance(b, Table):
            head = "".join(f"<th>{html.escape(h)}</th>" for h in b.headers)
            rows = "".join("<tr>" + "".join(f"<td{_NUM if n else ''}>{_inline(c)}</td>"
                                            for c, n in zip(row, b.numeric)) + "</tr>" for row in b.rows)
            body.append(f'<div class="table-wrap"><table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody>'
                        f"</table></div>")
        elif isinstance(b, Figure):
            data = base64.b64encode(b.png).decode()
            body.append(f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(b.caption)}">'
                        f"<figcaption>{_inline(b.caption)}</figcaption></figure>")
        elif isinstance(b, Code):
            body.append(f"<pre><code>{html.escape(b.text)}</code></pre>")
    return PAGE.substitute(title=html.escape(title), css=CSS, body="\n".join(body), version=html.escape(version))
