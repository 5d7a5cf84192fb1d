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
    assert not list(tmp_path.glob("rasmc-figures-*"))


def test_a_failed_child_reports_and_the_parent_draws(tmp_path):
    drawer = FigureProcess()
    drawer.submit(None, title="not a result")  # the child's drawing raises
    assert drawer.collect(tmp_path) is None
    assert not drawer._proc.is_alive()


def test_a_child_never_given_a_run_ends_when_its_pipe_closes(tmp_path):
    drawer = FigureProcess()
    drawer._conn.close()
    drawer._proc.join(timeout=30)  # after its imports, the closed pipe ends it
    assert drawer._proc.exitcode == 0
    drawer.close()
