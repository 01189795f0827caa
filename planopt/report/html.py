"""The report's blocks as one self-contained HTML page (images embedded as base64)."""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path

from planopt.report.document import (
    Block,
    Code,
    Figure,
    Heading,
    Paragraph,
    Table,
    numeric_columns,
)

STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 2em auto;
       max-width: 1250px; padding: 0 1em; color: #222; line-height: 1.45; }
h1 { border-bottom: 2px solid #ddd; padding-bottom: .2em; }
h2 { border-bottom: 1px solid #eee; margin-top: 2em; }
table { border-collapse: collapse; margin: .6em 0 1.4em; font-size: 13px; }
th, td { border: 1px solid #ccc; padding: 3px 8px; }
th { background: #f3f3f3; }
td { text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
caption { caption-side: top; text-align: left; font-style: italic; padding-bottom: 4px; }
figure { margin: 1em 0 2em; }
figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-style: italic; color: #555; font-size: 13px; }
pre { background: #f6f8fa; padding: .7em; overflow-x: auto; font-size: 13px; }
code { background: #f6f8fa; padding: 0 3px; }
"""


def _inline(text: str) -> str:
    out = html.escape(text)
    out = re.sub(r"`([^`]+)`", r"<code>\1</code>", out)
    out = re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", out)
    return out.replace("\n", "<br>\n")


def _image(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode()


def to_html(blocks: list[Block], title: str, out_dir: Path) -> str:
    """Render; figures are read from ``out_dir`` and embedded."""
    body: list[str] = []
    for block in blocks:
        if isinstance(block, Heading):
            body.append(f"<h{block.level}>{_inline(block.text)}</h{block.level}>")
        elif isinstance(block, Paragraph):
            body.append(f"<p>{_inline(block.text)}</p>")
        elif isinstance(block, Code):
            body.append(f"<pre>{html.escape(block.text)}</pre>")
        elif isinstance(block, Table):
            rows = ["<tr>" + "".join(f"<th>{_inline(h)}</th>" for h in block.header) + "</tr>"]
            numeric = numeric_columns(block)
            rows += ["<tr>" + "".join(f"<td class=\"num\">{_inline(c)}</td>" if right else
                                      f"<td>{_inline(c)}</td>"
                                      for c, right in zip(row, numeric, strict=True)) + "</tr>"
                     for row in block.rows]
            caption = f"<caption>{_inline(block.caption)}</caption>" if block.caption else ""
            body.append(f"<table>{caption}\n" + "\n".join(rows) + "\n</table>")
        elif isinstance(block, Figure):
            body.append(f'<figure><img src="{_image(out_dir / block.file)}"'
                        f' alt="{html.escape(block.caption)}"><figcaption>'
                        f"{_inline(block.caption)}</figcaption></figure>")
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<title>{html.escape(title)}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n"
            + "\n".join(body) + "\n</body>\n</html>\n")
