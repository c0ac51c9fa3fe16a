"""A tiny document model rendered to Markdown and to self-contained HTML (no extra dependency).

The report is built once as a list of blocks (headings, paragraphs, lists, tables, figures) and
rendered twice, so report.md and report.html always say the same thing. Inline markup: ``code``,
``**bold**`` and ``*italic*`` only. The Markdown links its figures by relative path; the HTML
embeds them (base64 ``data:`` URIs), so report.html stands alone wherever it is moved.
"""

from __future__ import annotations

import base64
import html
import mimetypes
import re
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Document"]

_INLINE = re.compile(r"(`[^`]+`|\*\*[^*]+\*\*|\*[^*\s][^*]*\*)")


def _inline_html(text: str) -> str:
    out = []
    for part in _INLINE.split(text):
        if part.startswith("`") and part.endswith("`") and len(part) > 1:
            out.append(f"<code>{html.escape(part[1:-1])}</code>")
        elif part.startswith("**") and part.endswith("**") and len(part) > 3:
            out.append(f"<strong>{html.escape(part[2:-2])}</strong>")
        elif part.startswith("*") and part.endswith("*") and len(part) > 2:
            out.append(f"<em>{html.escape(part[1:-1])}</em>")
        else:
            out.append(html.escape(part))
    return "".join(out)


def _data_uri(path: Path) -> str:
    """The file at ``path`` as a ``data:`` URI (MIME type from its suffix)."""
    mime = mimetypes.guess_type(path.name)[0] or "application/octet-stream"
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def _cell_md(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


@dataclass
class Document:
    """Blocks of a report; ``to_markdown()`` and ``to_html()`` render them."""

    title: str
    blocks: list = field(default_factory=list)

    def heading(self, level: int, text: str) -> None:
        self.blocks.append(("h", level, text))

    def para(self, text: str) -> None:
        self.blocks.append(("p", text))

    def bullets(self, items) -> None:
        self.blocks.append(("ul", list(items)))

    def table(self, header, rows, caption: str | None = None) -> None:
        self.blocks.append(("table", list(header), [list(r) for r in rows], caption))

    def figure(self, src: str, caption: str) -> None:
        self.blocks.append(("img", src, caption))

    # -- renderers ------------------------------------------------------------------------------------

    def to_markdown(self) -> str:
        lines = [f"# {self.title}", ""]
        for block in self.blocks:
            kind = block[0]
            if kind == "h":
                lines += [f"{'#' * (block[1] + 1)} {block[2]}", ""]
            elif kind == "p":
                lines += [block[1], ""]
            elif kind == "ul":
                lines += [f"- {item}" for item in block[1]] + [""]
            elif kind == "table":
                _, header, rows, caption = block
                if caption:
                    lines += [f"*{caption}*", ""]
                lines.append("| " + " | ".join(_cell_md(h) for h in header) + " |")
                lines.append("|" + "|".join("---" for _ in header) + "|")
                lines += ["| " + " | ".join(_cell_md(c) for c in row) + " |" for row in rows]
                lines.append("")
            elif kind == "img":
                lines += [f"![{block[2]}]({block[1]})", "", f"*{block[2]}*", ""]
        return "\n".join(lines).rstrip() + "\n"

    def to_html(self, image_folder: str | Path) -> str:
        """The document as one self-contained HTML page.

        Parameters
        ----------
        image_folder : str or pathlib.Path
            Folder the figures' relative paths are read from; each figure is embedded in the page
            as a base64 ``data:`` URI (a missing file raises :class:`FileNotFoundError`).
        """
        folder = Path(image_folder)
        body = [f"<h1>{_inline_html(self.title)}</h1>"]
        for block in self.blocks:
            kind = block[0]
            if kind == "h":
                level = min(block[1] + 1, 6)
                body.append(f"<h{level}>{_inline_html(block[2])}</h{level}>")
            elif kind == "p":
                body.append(f"<p>{_inline_html(block[1])}</p>")
            elif kind == "ul":
                body.append("<ul>" + "".join(f"<li>{_inline_html(i)}</li>" for i in block[1]) + "</ul>")
            elif kind == "table":
                _, header, rows, caption = block
                cap = f"<caption>{_inline_html(caption)}</caption>" if caption else ""
                head = "".join(f"<th>{_inline_html(str(h))}</th>" for h in header)
                trs = "".join("<tr>" + "".join(f"<td>{_inline_html(str(c))}</td>" for c in row) + "</tr>" for row in rows)
                body.append(f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{trs}</tbody></table>")
            elif kind == "img":
                src, caption = _data_uri(folder / block[1]), _inline_html(block[2])
                body.append(f'<figure><img src="{src}" alt="{html.escape(block[2], quote=True)}">'
                            f"<figcaption>{caption}</figcaption></figure>")
        style = (
            "body{font-family:system-ui,sans-serif;max-width:72em;margin:2em auto;padding:0 1em;line-height:1.45}"
            "table{border-collapse:collapse;margin:1em 0;font-size:0.9em}"
            "th,td{border:1px solid #bbb;padding:0.25em 0.6em;text-align:right}"
            "th{background:#f0f0f0}td:first-child,th:first-child{text-align:left}"
            "caption{caption-side:top;text-align:left;font-style:italic;padding:0.3em 0}"
            "img{max-width:100%}figure{margin:1em 0}figcaption{font-style:italic;font-size:0.9em}"
            "code{background:#f4f4f4;padding:0 0.2em}"
        )
        return (
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<title>{html.escape(self.title)}</title>\n<style>{style}</style>\n</head>\n<body>\n"
            + "\n".join(body)
            + "\n</body>\n</html>\n"
        )
