"""Markdown for reports: number formatting, escaping, and a self-contained HTML page (images
embedded) from a Markdown text."""

from __future__ import annotations

import base64
import html
import math
import mimetypes
import pathlib
import re

import markdown
from markdown.extensions import Extension
from markdown.treeprocessors import Treeprocessor


def fmt(x: float) -> str:
    if x is None or not math.isfinite(x):
        return "n/a"
    return f"{x:.3g}" if abs(x) < 1000 else f"{x:,.0f}"


def md_text(text: str) -> str:
    """Plain text made safe for a Markdown paragraph or table cell (an underscore inside a word,
    as in tau_max, is no emphasis and stays as it is)."""
    # '<' and '&' would start raw HTML or an entity; a '>' inside a line is plain text and stays
    # readable in report.md.
    text = text.replace("&", "&amp;").replace("<", "&lt;")
    text = re.sub(r"([\\`*|\[\]])", r"\\\1", text)
    return re.sub(r"(?<!\w)_|_(?!\w)", r"\\_", text)


class _EmbedImages(Treeprocessor):
    """Replaces every local <img src> with a data URI of the file, so the page stands alone."""

    def __init__(self, md, folder: pathlib.Path):
        super().__init__(md)
        self.folder = folder

    def run(self, root):
        for img in root.iter("img"):
            src = img.get("src", "")
            if src.startswith("data:") or "://" in src:
                continue
            mime = mimetypes.guess_type(src)[0] or "application/octet-stream"
            data = base64.b64encode((self.folder / src).read_bytes()).decode("ascii")
            img.set("src", f"data:{mime};base64,{data}")


class _EmbedImagesExtension(Extension):
    def __init__(self, folder: pathlib.Path):
        super().__init__()
        self.folder = folder

    def extendMarkdown(self, md):
        md.treeprocessors.register(_EmbedImages(md, self.folder), "embed_images", 15)  # after "inline" (20)


def markdown_to_html(text: str, folder: pathlib.Path, *, title: str = "") -> str:
    """Markdown (Python-Markdown with the tables extension) as one self-contained HTML page:
    images referenced relative to `folder` are embedded as data URIs."""
    body = markdown.markdown(text, extensions=["tables", _EmbedImagesExtension(pathlib.Path(folder))])
    style = ("body{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}img{max-width:100%}"
             "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:3px 8px;font-size:90%}")
    return (f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{style}</style></head><body>\n{body}\n</body></html>\n")

