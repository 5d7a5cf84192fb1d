"""Faults while a result folder is written: kill -9 at every step, and Ctrl-C on a run.

Each case forks a writer that kills itself with SIGKILL right after one write step of
:class:`rasmc.results.ResultFolder` (through the module's test seam ``_STEP_HOOK``), then
checks that the folder holds, intact and unmixed, either the previous result or the new
one, and that a further save leaves no debris. The last test sends a real SIGINT to
``rasmc run``.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from rasmc import results as results_mod
from rasmc.results import load_result
from test_hardening import tiny_result

# Steps in the order the writer passes them, for an existing target folder.
EXCHANGE_STEPS = ["result.npz", "scenario.json", "staged", "exchanged", "cleaned"]
FALLBACK_STEPS = ["result.npz", "scenario.json", "staged", "moved-aside", "renamed", "cleaned"]
FRESH_STEPS = ["result.npz", "scenario.json", "staged", "renamed"]
#: The first step after which the new folder is in place.
SWAPPED = {"exchanged", "renamed", "cleaned"}


def _metrics(res):
    return lambda stage: (stage / "metrics.json").write_text(json.dumps({"run_id": res.run_id}))


def _killed_writer(target: Path, step: str, exchange: bool) -> int:
    """Fork a child that saves a new result into ``target`` and SIGKILLs itself at ``step``."""
    new = tiny_result(seed=1)
    pid = os.fork()
    if pid == 0:  # the child: never returns into pytest
        try:
            results_mod._USE_EXCHANGE = exchange

            def hook(name: str) -> None:
                if name == step:
                    os.kill(os.getpid(), signal.SIGKILL)

            results_mod._STEP_HOOK = hook
            new.save(target, overwrite=True, extra=_metrics(new))
        finally:
            os._exit(3)  # reached only if the step was never passed
    _, status = os.waitpid(pid, 0)
    return status


@pytest.mark.parametrize(
    ("step", "exchange"),
    [(s, True) for s in EXCHANGE_STEPS] + [(s, False) for s in FALLBACK_STEPS],
    ids=[f"exchange-{s}" for s in EXCHANGE_STEPS] + [f"fallback-{s}" for s in FALLBACK_STEPS],
)
def test_kill_9_while_replacing_leaves_one_whole_folder(tmp_path, step, exchange):
    target = tmp_path / "r"
    old = tiny_result(seed=0)
    old.save(target, extra=_metrics(old))
    status = _killed_writer(target, step, exchange)
    assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL
    loaded = load_result(target)  # checks run ids of all three files: no mix
    expected = tiny_result(seed=1) if step in SWAPPED else old
    assert loaded.scenario == expected.scenario
    assert (loaded.q == expected.q).all()
    assert json.loads((target / "metrics.json").read_text())["run_id"] == loaded.run_id
    # The next writer cleans what the killed one left and replaces the folder.
    third = tiny_result(seed=2)
    third.save(target, overwrite=True)
    assert load_result(target) == third
    assert [p.name for p in tmp_path.iterdir()] == ["r"]


@pytest.mark.parametrize("step", FRESH_STEPS)
def test_kill_9_while_writing_a_new_folder(tmp_path, step):
    target = tmp_path / "r"
    status = _killed_writer(target, step, True)
    assert os.WIFSIGNALED(status)
    if step in SWAPPED:
        assert load_result(target).scenario == {"seed": 1}
    else:
        assert not target.exists()  # nothing half-written under the final name
    tiny_result(seed=2).save(target, overwrite=True)
    assert [p.name for p in tmp_path.iterdir()] == ["r"]


@pytest.mark.slow
def test_sigint_on_rasmc_run_exits_130_with_a_loadable_partial_result(tmp_path):
    out = tmp_path / "o"
    root = Path(__file__).resolve().parents[1]
    env = dict(
        os.environ, PYTHONPATH=str(root / "src") + os.pathsep + os.environ.get("PYTHONPATH", "")
    )
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "rasmc",
            "run",
            "paper_example1",
            "--out",
            str(out),
            "--duration",
            "60",
            "--no-figures",
            "--progress",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=env,
        cwd=tmp_path,
    )
    seen = threading.Event()
    err = bytearray()

    def read() -> None:
        while chunk := proc.stderr.read1(256):
            err.extend(chunk)
            if b"t = " in err:  # the progress bar: the loop is running
                seen.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        assert seen.wait(120), err.decode()
        time.sleep(0.3)
        proc.send_signal(signal.SIGINT)
        code = proc.wait(60)
    finally:
        if proc.poll() is None:
            proc.kill()
    reader.join(10)
    assert code == 130, err.decode()
    assert "rasmc: interrupted" in err.decode()
    partial = load_result(out)
    assert not partial.completed and 0 < partial.n_steps < 60001
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["completed"] is False and metrics["run_id"] == partial.run_id
