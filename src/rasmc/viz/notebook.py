"""Jupyter glue: embed an HTML page (e.g. an exported replay) in a notebook cell.

The live viewer embeds itself with :meth:`Viewer.jupyter_cell` (an iframe of its URL) or
:meth:`Viewer.render_static` (a snapshot, through :func:`inline_html`).
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["inline_html"]


def inline_html(html_or_path: str | os.PathLike, height: int = 400):
    """Embed an HTML page (text or a file, e.g. from :func:`export_html`) in a notebook.

    Returns an ``IPython.display.HTML`` holding an iframe whose ``srcdoc`` is the page, so
    the notebook shows it without a server.
    """
    from IPython.display import HTML

    if isinstance(html_or_path, os.PathLike) or (
        isinstance(html_or_path, str) and not html_or_path.lstrip().startswith("<")
    ):
        page = Path(html_or_path).read_text(encoding="utf-8")
    else:
        page = str(html_or_path)
    srcdoc = page.replace("&", "&amp;").replace('"', "&quot;")
    return HTML(
        f'<div style="height: {int(height)}px; width: 100%; resize: both; overflow: hidden">'
        f'<iframe srcdoc="{srcdoc}" style="width: 100%; height: 100%; border: none">'
        "</iframe></div>"
    )
