"""The README cannot drift: its commands, its Python example and its results table."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def test_readme_starts_with_the_two_commands():
    first_lines = README.split("\n## ")[0]
    bash = _blocks("bash")
    assert len(bash) >= 2 and bash[0] in first_lines and bash[1] in first_lines
    setup_main, setup_tests = bash[0].strip(), bash[1].strip()
    assert "pip install -e ." in setup_main and "rasmc paper --example 1" in setup_main
    assert 'pip install -e ".[test]"' in setup_tests and "pytest" in setup_tests


def test_ci_runs_exactly_the_readme_test_command():
    test_command = _blocks("bash")[1].strip()
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert test_command in [line.strip() for line in ci]


def test_readme_python_example_runs(tmp_path):
    code = _blocks("python")[0]
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=300
    )
    assert out.returncode == 0, out.stderr
    errors = [float(x) for x in re.findall(r"[-+0-9.e]+", out.stdout.strip().splitlines()[-1])]
    assert len(errors) == 6
    claimed = float(re.search(r"largest error is ([0-9.]+) rad", README).group(1))
    assert max(errors) == pytest.approx(claimed, abs=5e-4)


def test_readme_results_table_matches_a_fresh_run():
    from rasmc.paper import run_example

    for example in (1, 2):
        row = re.search(rf"\| Example {example} \(.*?\)\s*\|(.*)\|", README).group(1)
        paper_q1, paper_q2, ours_q1, ours_q2 = (float(x) for x in row.split("|"))
        run = run_example(example, figures=False)
        assert run.metrics["paper_precision"] == [paper_q1, paper_q2]
        assert run.metrics["precision"] == pytest.approx([ours_q1, ours_q2], abs=5e-4)
