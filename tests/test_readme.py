"""The README cannot drift: its commands, its Python example and its results table."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from claims import computed_torque_paper_run, independent_run, tail_max_error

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


def test_readme_results_table_matches_the_independent_implementation():
    """The README's rasmc precision is the one of Section V re-implemented from the paper
    alone (tests/claims.py), rounded to the README's three decimals; rasmc's own run is
    checked against that implementation sample by sample in test_paper_independent.py."""
    from rasmc.paper import PAPER_PRECISION

    for example in (1, 2):
        row = re.search(rf"\| Example {example} \(.*?\)\s*\|(.*)\|", README).group(1)
        paper_q1, paper_q2, ours_q1, ours_q2 = (float(x) for x in row.split("|"))
        assert (paper_q1, paper_q2) == PAPER_PRECISION[example]
        ref = independent_run(example)
        np.testing.assert_allclose(
            [ours_q1, ours_q2], tail_max_error(ref["q"], ref["t"]), atol=5e-4 + 1e-12
        )


def test_readme_computed_torque_figures_match_a_fresh_run():
    """ "Computed torque with the paper's initial estimates keeps an error of a / b rad"."""
    found = re.search(r"keeps an error of\s+([0-9.]+) / ([0-9.]+) rad", README)
    claimed = [float(found.group(1)), float(found.group(2))]
    ct = computed_torque_paper_run()
    np.testing.assert_allclose(claimed, tail_max_error(ct.q, ct.t), atol=5e-3 + 1e-12)
