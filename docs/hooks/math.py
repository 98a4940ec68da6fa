"""MkDocs hook: mathematics rendered at build time, offline, as inline SVG.

A display equation is written between ``$$`` lines in the Markdown source
(TeX, the subset Matplotlib's mathtext draws: fractions, sub- and
superscripts, Greek letters, hats, sums, ``\\left( \\right)``). The hook
replaces each with an SVG drawn by Matplotlib, with the TeX as its text
alternative, so the site needs no MathJax and no network, and a formula that
does not parse fails the build. Code blocks are left alone.
"""

from __future__ import annotations

import html
import io
import re

FENCE = re.compile(r"(```.*?```)", re.S)
DISPLAY = re.compile(r"^\$\$\n(.+?)\n\$\$$", re.S | re.M)


def render(tex: str) -> str:
    """The SVG (an ``<svg>`` element) of one TeX formula."""
    import matplotlib as mpl
    from matplotlib import mathtext

    buffer = io.BytesIO()
    with mpl.rc_context(
        {"svg.fonttype": "path", "svg.hashsalt": "sysid", "mathtext.fontset": "cm"}
    ):
        mathtext.math_to_image(f"${tex.strip()}$", buffer, format="svg", dpi=110)
    svg = buffer.getvalue().decode("utf-8")
    svg = svg[svg.index("<svg") :]
    label = html.escape(tex.strip(), quote=True)
    return svg.replace("<svg ", f'<svg role="img" aria-label="{label}" ', 1)


def convert(markdown: str) -> str:
    """``markdown`` with every ``$$`` display equation outside code blocks drawn as SVG."""
    parts = FENCE.split(markdown)
    for i in range(0, len(parts), 2):  # even parts are outside code fences
        parts[i] = DISPLAY.sub(lambda m: f'<div class="math">{render(m.group(1))}</div>', parts[i])
    return "".join(parts)


def on_page_markdown(markdown, page, config, files, **kwargs):  # pragma: no cover - mkdocs
    """Draw the page's equations."""
    return convert(markdown)
