"""A run's figures drawn in a second process, started before the run (``rasmc run``).

The figures of a run cost about as much as the run itself on a small arm: importing
matplotlib (~0.3 s) and drawing six PNGs (~0.5 s for seven joints). On a machine with a
second core they need not wait for each other: a child forked before the run imports
matplotlib while the parent builds and simulates, then draws while the parent writes
``result.npz`` and the metrics. The child writes the PNGs into a folder of its own and
the parent moves them into the result folder before it is put in place (so the folder
still appears whole). If the child fails, the parent draws the figures itself.

Only where ``fork`` exists (Linux, macOS) and there is more than one core; this module
imports neither matplotlib nor numba, so the fork is cheap and safe.
"""

from __future__ import annotations

import multiprocessing
import os
import shutil
import signal
from pathlib import Path

__all__ = ["FigureProcess"]


class FigureProcess:
    """A child process that will draw one run's figures (:func:`rasmc.plots.save_run_figures`)."""

    def __init__(self) -> None:
        ctx = multiprocessing.get_context("fork")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_child, args=(child, self._conn), daemon=True)
        self._proc.start()
        child.close()

    @staticmethod
    def available() -> bool:
        """Whether a second process can help: ``fork`` exists and there are two cores."""
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
        cores = cores or os.cpu_count() or 1
        return cores > 1 and "fork" in multiprocessing.get_all_start_methods()

    def submit(self, result, title: str | None = None) -> None:
        """Hand the finished run to the child, which starts drawing."""
        try:
            self._conn.send((result, title))
        except (OSError, ValueError):  # the child is gone: collect() reports it
            pass

    def collect(self, folder: str | os.PathLike) -> list[Path] | None:
        """Wait for the figures and move them into ``folder``; ``None`` if the child failed."""
        try:
            ok, payload = self._conn.recv()
        except (EOFError, OSError):
            ok, payload = False, "the figure process ended"
        finally:
            self.close()
        if not ok:
            return None
        out = []
        for name in payload:
            src = Path(name)
            dst = Path(folder) / src.name
            shutil.move(str(src), str(dst))
            out.append(dst)
        if payload:
            shutil.rmtree(Path(payload[0]).parent, ignore_errors=True)
        return out

    def close(self) -> None:
        """End the child: it exits when its pipe closes, or is stopped (nothing is lost)."""
        try:
            self._conn.close()
        except OSError:  # pragma: no cover
            pass
        self._proc.join(timeout=2.0)
        if self._proc.is_alive():  # still importing, or another child holds the pipe
            self._proc.terminate()
            self._proc.join(timeout=2.0)


def _child(conn, parent_end) -> None:  # pragma: no cover - runs in the child process
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's
    parent_end.close()  # the parent's end, inherited: else closing it would not end recv()
    import tempfile

    from rasmc import plots

    plots.warm_up()  # matplotlib's import, while the parent simulates
    try:
        result, title = conn.recv()
    except (EOFError, OSError):
        return
    folder = tempfile.mkdtemp(prefix="rasmc-figures-")
    try:
        paths = plots.save_run_figures(result, folder, title=title)
        conn.send((True, [str(p) for p in paths]))
    except BaseException as exc:
        shutil.rmtree(folder, ignore_errors=True)
        conn.send((False, f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()
