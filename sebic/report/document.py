"""The report as a document: Markdown sections with figures, written as ``report.md`` and a
self-contained ``index.html`` (figures and rendered equations embedded as data URIs).

Display equations (``$$ ... $$`` on a line of their own) are rendered for the HTML with
matplotlib's mathtext, so the page needs neither network nor a TeX installation; ``report.md``
keeps the LaTeX, which Markdown viewers with math support render themselves.
"""

from __future__ import annotations

import base64
import html
import io
import re
from dataclasses import dataclass, field
from pathlib import Path

import markdown
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

_DISPLAY_MATH = re.compile(r"^\$\$\s*(.+?)\s*\$\$$", re.MULTILINE)
_INLINE_MATH = re.compile(r"(?<![\\$])\$(?!\$)([^$\n]+?)\$")

_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em; color: #222; }
img { max-width: 100%; } table { border-collapse: collapse; margin: 1em 0; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; vertical-align: top; } th { background: #f3f3f3; }
.eq { overflow-x: auto; margin: 0.3em 0; } code { background: #f6f6f6; padding: 0 0.2em; }
figure { margin: 1.2em 0; } figcaption { color: #555; font-size: 0.9em; }
"""


def _png(fig: Figure, dpi: int = 110) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def render_math(latex: str, fontsize: int = 13) -> bytes | None:
    """PNG of a LaTeX formula via mathtext, or None if mathtext cannot parse it."""
    expr = latex.replace(r"\left(", "(").replace(r"\right)", ")").replace(r"\left[", "[").replace(r"\right]", "]")
    fig = plt.figure(figsize=(0.01, 0.01))
    fig.text(0, 0, f"${expr}$", fontsize=fontsize)
    try:
        return _png(fig, dpi=100)
    except ValueError:
        plt.close(fig)
        return None


@dataclass
class Document:
    """A report being written into ``out_dir``: Markdown blocks plus PNG figures under ``figures/``."""

    out_dir: Path
    title: str
    blocks: list[str] = field(default_factory=list)
    figures: dict[str, bytes] = field(default_factory=dict)

    def add(self, markdown_text: str) -> None:
        self.blocks.append(markdown_text.strip("\n"))

    def figure(self, fig: Figure, name: str, caption: str) -> None:
        """Add a figure (closed after saving) with a caption."""
        if name in self.figures:
            raise ValueError(f"duplicate figure name {name!r}")
        self.figures[name] = _png(fig)
        self.blocks.append(f"![{caption}](figures/{name}.png)\n\n*{caption}*")

    def markdown(self) -> str:
        return f"# {self.title}\n\n" + "\n\n".join(self.blocks) + "\n"

    def html(self) -> str:
        text = self.markdown()

        def display(m: re.Match[str]) -> str:
            png = render_math(m.group(1))
            if png is None:
                return f"<pre class='eq'>{html.escape(m.group(1))}</pre>"
            data = base64.b64encode(png).decode()
            alt = html.escape(m.group(1), quote=True)
            return f"<div class='eq'><img alt='{alt}' src='data:image/png;base64,{data}'></div>"

        text = _DISPLAY_MATH.sub(display, text)
        text = _INLINE_MATH.sub(lambda m: f"<code>{html.escape(m.group(1))}</code>", text)
        body = markdown.markdown(text, extensions=["tables", "fenced_code"])
        for name, png in self.figures.items():
            data = base64.b64encode(png).decode()
            body = body.replace(f'src="figures/{name}.png"', f'src="data:image/png;base64,{data}"')
        return (
            f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>{html.escape(self.title)}</title>"
            f"<style>{_CSS}</style></head><body>\n{body}\n</body></html>\n"
        )

    def write(self) -> list[Path]:
        """Write ``report.md``, ``figures/*.png`` and ``index.html``; returns the paths."""
        self.out_dir.mkdir(parents=True, exist_ok=True)
        fig_dir = self.out_dir / "figures"
        fig_dir.mkdir(exist_ok=True)
        paths = []
        for name, png in self.figures.items():
            p = fig_dir / f"{name}.png"
            p.write_bytes(png)
            paths.append(p)
        md = self.out_dir / "report.md"
        md.write_text(self.markdown())
        page = self.out_dir / "index.html"
        page.write_text(self.html())
        return [md, page, *paths]
