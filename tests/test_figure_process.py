"""``rasmc run`` draws the figures in a second process: the same files, or a fallback."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from rasmc import plots
from rasmc._figure_process import FigureProcess
from rasmc.scenario import run_scenario

pytestmark = pytest.mark.skipif(not FigureProcess.available(), reason="needs fork and 2 cores")


def _pixels(path):
    return np.asarray(Image.open(path).convert("RGB"))


def test_the_second_process_writes_the_same_figures(tmp_path):
    run = run_scenario(
        "paper_example1",
        tmp_path / "par",
        duration=0.3,
        figures=True,
        parallel_figures=True,
    )
    here = tmp_path / "here"
    here.mkdir()
    written = plots.save_run_figures(run.result, here, title=run.scenario.name)
    assert len(written) == 6
    for path in written:
        np.testing.assert_array_equal(_pixels(tmp_path / "par" / path.name), _pixels(path))
    # The parts each process draws are not blank, and they join into the whole figure.
    rgb, boxes = plots.render_run_figure(run.result, run.scenario.name, (0, 1))
    other, _ = plots.render_run_figure(run.result, run.scenario.name, (2, 3, 4, 5))
    whole, _ = plots.render_run_figure(run.result, run.scenario.name)
    assert not np.array_equal(rgb, whole) and not np.array_equal(other, whole)
    np.testing.assert_array_equal(plots.compose(rgb, other, boxes, (2, 3, 4, 5)), whole)


def test_a_failed_child_reports_and_the_parent_draws(tmp_path, monkeypatch):
    drawer = FigureProcess()
    drawer.submit(None, title="not a result")  # the children's drawing raises
    assert drawer.collect() is None
    assert not any(proc.is_alive() for _, proc in drawer._children)
    # In a run: a child that fails leaves the parent to draw the whole figure.
    monkeypatch.setattr(FigureProcess, "collect", lambda self: self.close())
    run_scenario("paper_example1", tmp_path / "o", duration=0.2, parallel_figures=True)
    names = sorted(p.name for p in (tmp_path / "o").glob("*.png"))
    assert names == sorted(["figure.png", *(f"{p}.png" for p in plots.PANELS)])
    assert _pixels(tmp_path / "o" / "torques.png").std() > 0  # not blank


def test_a_child_never_given_a_run_ends_when_its_pipe_closes(tmp_path):
    drawer = FigureProcess(parts=[(0, 1, 2, 3, 4, 5)])
    ((conn, proc),) = drawer._children
    conn.close()
    proc.join(timeout=30)  # after its imports, the closed pipe ends it
    assert proc.exitcode == 0
    drawer.close()
