r"""Robustness studies: grids and Monte Carlo over any scenario key, one table row per run.

A study file (:mod:`rasmc.study.schema`) names a base scenario and axes over its keys;
:func:`plan_study` expands it into runs and checks every key path before any run;
:func:`run_study` runs them on local processes or a Dask cluster and writes the table
(Parquet, resumable); :func:`write_report` draws the figures and a one-page HTML.

Example::

    from rasmc.study import run_study, write_report

    outcome = run_study("paper_friction_mc", "out/friction_mc", workers=2)
    write_report(outcome.out / "table.parquet")
"""

from rasmc.study.plan import RunSpec, StudyPlan, plan_study, resolve_scenario
from rasmc.study.presets_index import list_studies, study_path
from rasmc.study.runner import StudyOutcome, read_table, run_one, run_study
from rasmc.study.schema import CONTROLLER_KINDS, DISTRIBUTIONS, StudySpec, load_study

__all__ = [
    "CONTROLLER_KINDS",
    "DISTRIBUTIONS",
    "RunSpec",
    "StudyOutcome",
    "StudyPlan",
    "StudySpec",
    "list_studies",
    "load_study",
    "plan_study",
    "read_table",
    "resolve_scenario",
    "run_one",
    "run_study",
    "study_path",
    "write_report",
]


def write_report(*args, **kwargs):
    """Figures and a one-page HTML of a study's table (see :mod:`rasmc.study.report`)."""
    from rasmc.study.report import write_report as _write

    return _write(*args, **kwargs)
