r"""Scenario files: one TOML file describes a whole closed-loop run (``docs/SCENARIOS.md``).

:func:`load_scenario` reads a file or a preset (``paper_example1``, ...), follows
``extends`` and checks it against the schema (:mod:`.schema`; ``rasmc schema`` prints it);
:meth:`Scenario.build` makes the library's objects (:mod:`.build`); :func:`run_scenario`
runs it and writes the result folder (:mod:`.run`). Errors are
:class:`~rasmc.exceptions.ScenarioError` starting with the key's path, e.g.
``controller.gamma: must be a positive number or a list of 3 positive numbers, got -1``.
"""

from rasmc.scenario.build import ScenarioObjects
from rasmc.scenario.load import Scenario, list_presets, load_scenario, preset_path, tomllib
from rasmc.scenario.run import ScenarioRun, run_scenario
from rasmc.scenario.schema import json_schema

__all__ = [
    "Scenario",
    "ScenarioObjects",
    "ScenarioRun",
    "json_schema",
    "list_presets",
    "load_scenario",
    "preset_path",
    "run_scenario",
    "tomllib",
]
