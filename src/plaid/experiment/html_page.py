"""Markdown as one self-contained HTML page, for the experiment report.

    page = markdown_to_html(text, base=report_dir)   # images read relative to report_dir

The Markdown is CommonMark with tables (markdown-it-py). Raw HTML in it is not passed through
(it shows as text); every image is embedded as a ``data:`` URI of the file it names; and an
image alone in its paragraph becomes a figure, captioned with its alt text. The page has no
scripts and refers to nothing outside itself.
"""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path
from urllib.parse import unquote

from markdown_it import MarkdownIt
from markdown_it.token import Token

MIME = {".png": "image/png", ".gif": "image/gif", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}
"""The image files a page can embed, by suffix."""

CSS = """
body { font-family: system-ui, sans-serif; max-width: 1200px; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.45; }
h1, h2, h3 { line-height: 1.2; } h2 { border-bottom: 1px solid #ddd; padding-bottom: .2em; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: .25em .6em; text-align: left; }
th { background: #f3f3f3; } tr:nth-child(even) td { background: #fafafa; }
code { background: #f3f3f3; padding: 0 .2em; border-radius: 3px; font-size: 0.95em; }
figure { margin: 1em 0; } img { max-width: 100%; } figcaption { color: #555; font-size: .9em; }
"""


def image_line(caption: str, path: str) -> str:
    """``![caption](path)``: the caption's brackets escaped, the path in angle brackets where
    it holds spaces or parentheses (as CommonMark needs)."""
    caption = re.sub(r"([\\\[\]])", r"\\\1", caption)
    if re.search(r"[\s()<>]", path):
        path = "<" + path.replace("<", "\\<").replace(">", "\\>") + ">"
    return f"![{caption}]({path})"


def data_uri(path: Path) -> str:
    """The image file as a ``data:`` URI."""
    mime = MIME[path.suffix.lower()]
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def markdown_to_html(markdown: str, base: Path) -> str:
    """The Markdown as a whole HTML page, its title the first line's text; image paths are
    relative to ``base``."""
    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    md.add_render_rule("image", _image)
    md.add_render_rule("figcaption", _figcaption)
    env = {"base": Path(base)}
    tokens = md.parse(markdown, env)
    _figures(tokens)
    body = md.renderer.render(tokens, md.options, env)
    lines = markdown.splitlines()
    title = html.escape(lines[0].lstrip("# ")) if lines else "report"
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{title}</title>'
            f"<style>{CSS}</style></head><body>\n" + body + "</body></html>\n")


def _figures(tokens: list[Token]) -> None:
    """Make each paragraph that holds one image and nothing else a figure with a caption."""
    for opening, inline, closing in zip(tokens, tokens[1:], tokens[2:]):
        if (opening.type == "paragraph_open" and not opening.hidden and inline.children
                and [child.type for child in inline.children] == ["image"]):
            opening.tag = closing.tag = "figure"
            image = inline.children[0]
            inline.children.append(Token("figcaption", "figcaption", 0, children=image.children))


def _image(self, tokens, idx, options, env) -> str:
    """An image rule for the renderer: the file embedded, read relative to ``env["base"]``."""
    token = tokens[idx]
    alt = self.renderInlineAsText(token.children or [], options, env)
    src = data_uri(env["base"] / unquote(str(token.attrGet("src"))))
    return f'<img alt="{html.escape(alt)}" src="{src}">'


def _figcaption(self, tokens, idx, options, env) -> str:
    return f"<figcaption>{self.renderInline(tokens[idx].children or [], options, env)}</figcaption>"
