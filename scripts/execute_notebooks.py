"""Execute every notebook in notebooks/ and store its outputs in the file.

Usage (from the repository top, with the ``test`` extra installed)::

    python scripts/execute_notebooks.py                 # all notebooks, their own durations
    python scripts/execute_notebooks.py notebooks/02_any_urdf.ipynb

Each notebook runs top to bottom with nbclient (kernel ``python3``) in a temporary working
folder, so the files it writes (result folders, HTML replays) do not land in the repository
and the paths it prints are relative. ``RASMC_NOTEBOOK_DURATION`` and ``RASMC_NOTEBOOK_OUT``
are removed from the kernel's environment: the stored outputs come from the notebooks' own,
full durations (the test suite runs them again with a short one).

The stored outputs are kept small (:func:`shrink_outputs`):

* an HTML output larger than :data:`MAX_HTML_BYTES` (an inline meshcat replay is several MB)
  is replaced by a PNG snapshot of it, taken with headless Chromium when one is installed
  (``chromium`` on ``PATH`` or ``$RASMC_CHROMIUM``), else by a one-line text note;
* the per-cell execution timestamps nbclient records are dropped (they change every run);
* the temporary folder's path is replaced by ``.`` in text outputs.

The script fails if a notebook raises, or if a stored file would exceed
:data:`MAX_NOTEBOOK_BYTES`.
"""

from __future__ import annotations

import argparse
import base64
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import nbclient
import nbformat

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
#: An HTML output above this size [bytes] is replaced by a snapshot or a note.
MAX_HTML_BYTES = 100_000
#: The largest notebook file this script writes [bytes].
MAX_NOTEBOOK_BYTES = 1_500_000
#: Size [CSS pixels] of the snapshot of a large HTML output.
SNAPSHOT_SIZE = (800, 450)
_READY = "document.documentElement.getAttribute('data-rasmc-ready') === '1'"


def _html_page(html: str) -> str:
    """The page inside an ``<iframe srcdoc="...">`` (what :func:`rasmc.viz.inline_html` makes)."""
    start = html.find('srcdoc="')
    if start < 0:
        return html
    end = html.find('"', start + len('srcdoc="'))
    inner = html[start + len('srcdoc="') : end]
    return inner.replace("&quot;", '"').replace("&amp;", "&")


def snapshot_html(html: str) -> bytes | None:
    """A PNG of an HTML output rendered in headless Chromium, or None if that is not possible.

    A rasmc replay page (it sets ``data-rasmc-ready``) is shown paused half-way through.
    """
    sys.path.insert(0, str(ROOT / "tests"))
    try:
        from _browser import Browser, BrowserError
    except ImportError:
        return None
    finally:
        sys.path.pop(0)
    if not (os.environ.get("RASMC_CHROMIUM") or any(map(shutil.which, _chromium_names()))):
        return None
    with tempfile.TemporaryDirectory(prefix="rasmc-snapshot-") as tmp:
        page = Path(tmp) / "page.html"
        page.write_text(_html_page(html), encoding="utf-8")
        try:
            with Browser(*SNAPSHOT_SIZE, timeout=60) as browser:
                browser.navigate(page.as_uri())
                browser.wait_for(_READY, timeout=60, what="the replay to load")
                browser.evaluate("window.rasmc.seek(0.5 * window.rasmc.duration)")
                browser.next_frames(5)
                browser.screenshot(Path(tmp) / "shot.png")
        except (BrowserError, OSError) as exc:
            print(f"  (no snapshot: {exc})", file=sys.stderr)
            return None
        return (Path(tmp) / "shot.png").read_bytes()


def _chromium_names() -> tuple[str, ...]:
    return ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def _relative(text, workdirs: tuple[str, ...]) -> str:
    text = "".join(text) if isinstance(text, list) else text
    for d in sorted(workdirs, key=len, reverse=True):
        text = text.replace(d + os.sep, "").replace(d, ".")
    return text


def shrink_outputs(nb, workdirs: tuple[str, ...] = (), snapshot=snapshot_html) -> int:
    """Make the stored outputs of ``nb`` small and machine-independent (in place).

    Args:
        nb: An executed notebook (nbformat v4).
        workdirs: The folder it ran in (as spelt); its path is replaced by ``.`` in text
            outputs.
        snapshot: ``html -> PNG bytes or None``, used for HTML above :data:`MAX_HTML_BYTES`.

    Returns:
        The number of HTML outputs replaced.
    """
    replaced = 0
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        cell.metadata.pop("execution", None)
        for out in cell.outputs:
            if out.get("output_type") == "stream":
                out["text"] = _relative(out["text"], workdirs)
            data = out.get("data")
            if not data:
                continue
            if "text/plain" in data:
                data["text/plain"] = _relative(data["text/plain"], workdirs)
            html = data.get("text/html")
            if html is None:
                continue
            html = "".join(html) if isinstance(html, list) else html
            if len(html.encode("utf-8")) <= MAX_HTML_BYTES:
                continue
            size = len(html.encode("utf-8")) / 1e6
            png = snapshot(html)
            note = f"<{size:.1f} MB HTML view, not stored: run the cell to see it live>"
            new = {"text/plain": note}
            if png is not None:
                new["image/png"] = base64.b64encode(png).decode("ascii")
                new["text/plain"] = (
                    f"<snapshot of a {size:.1f} MB HTML view; run the cell to see it live>"
                )
            out["data"] = new
            out.setdefault("metadata", {})
            replaced += 1
    return replaced


def execute(path: Path, timeout: int = 1800) -> tuple[float, int]:
    """Run the notebook at ``path`` and write it back with its outputs.

    Returns:
        ``(seconds, bytes)``: the execution time and the size of the stored file.
    """
    nb = nbformat.read(path, as_version=4)
    env_backup = {
        k: os.environ.pop(k)
        for k in ("RASMC_NOTEBOOK_DURATION", "RASMC_NOTEBOOK_OUT")
        if k in os.environ
    }
    os.environ["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"
    try:
        with tempfile.TemporaryDirectory(prefix="rasmc-notebook-") as workdir:
            client = nbclient.NotebookClient(
                nb,
                timeout=timeout,
                kernel_name="python3",
                resources={"metadata": {"path": workdir}},
            )
            t0 = time.perf_counter()
            client.execute()
            seconds = time.perf_counter() - t0
            shrink_outputs(nb, workdirs=(workdir, str(Path(workdir).resolve())))
    finally:
        os.environ.update(env_backup)
    text = nbformat.writes(nb)
    size = len(text.encode("utf-8"))
    if size > MAX_NOTEBOOK_BYTES:
        raise SystemExit(
            f"{path.name}: {size / 1e6:.2f} MB with outputs, above the "
            f"{MAX_NOTEBOOK_BYTES / 1e6:.1f} MB limit; make its outputs smaller."
        )
    nbformat.validate(nb)
    path.write_text(text, encoding="utf-8")
    return seconds, size


def main(argv: list[str] | None = None) -> int:
    """Run the command line (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("notebooks", nargs="*", type=Path, help="default: notebooks/*.ipynb")
    parser.add_argument("--timeout", type=int, default=1800, help="seconds per cell (1800)")
    args = parser.parse_args(argv)
    paths = args.notebooks or sorted(NOTEBOOKS.glob("*.ipynb"))
    for path in paths:
        seconds, size = execute(path, timeout=args.timeout)
        print(f"{path.name}: executed in {seconds:.1f} s, stored {size / 1e6:.2f} MB", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
