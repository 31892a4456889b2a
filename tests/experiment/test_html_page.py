"""Markdown as one self-contained HTML page: images embedded, figures captioned, raw HTML and
links kept out."""

from __future__ import annotations

import base64
import re

from plaid.experiment.html_page import image_line, markdown_to_html

PNG = b"\x89PNG\r\n\x1a\n fake"


def test_an_image_alone_in_its_paragraph_is_an_embedded_captioned_figure(tmp_path):
    (tmp_path / "img").mkdir()
    (tmp_path / "img" / "a.png").write_bytes(PNG)
    (tmp_path / "my walk (1).gif").write_bytes(b"GIF89a fake")
    markdown = "\n\n".join(["# A report", image_line("Figure 1: **the** matrix", "img/a.png"),
                            image_line("a [walk]", "my walk (1).gif")])
    page = markdown_to_html(markdown, tmp_path)
    assert f'src="data:image/png;base64,{base64.b64encode(PNG).decode()}"' in page
    assert 'src="data:image/gif;base64,' in page and len(re.findall(r"<img ", page)) == 2
    assert "<figcaption>Figure 1: <strong>the</strong> matrix</figcaption>" in page
    assert "<figcaption>a [walk]</figcaption>" in page and page.count("<figure>") == 2
    assert "<title>A report</title>" in page and "<h1>A report</h1>" in page


def test_tables_lists_and_code_and_no_raw_html_or_links(tmp_path):
    markdown = "\n".join(["# Title", "", "- **bold** and `score_<task>`", "- two", "",
                          "| a | b |", "|---|---|", "| `x` | 0.5 [n=1] |", "",
                          "<script>alert(1)</script> <a href='http://example.com'>x</a>"])
    page = markdown_to_html(markdown, tmp_path)
    assert "<li><strong>bold</strong> and <code>score_&lt;task&gt;</code></li>" in page
    assert page.count("<table>") == 1 and "<td><code>x</code></td>" in page
    assert "<script" not in page and "<a " not in page  # shown as text, not made into tags
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in page

