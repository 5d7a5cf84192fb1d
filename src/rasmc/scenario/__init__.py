r"""Scenario files: one TOML file describes a whole closed-loop run.

A scenario names the robot, the true plant (friction, payload, disturbances, noise), the
reference, the controller and its parameter partition, and the simulation settings.
:func:`load_scenario` reads and checks it against the schema (:mod:`.schema`, pydantic
models; ``rasmc schema`` prints it as JSON Schema for editors); :meth:`Scenario.build`
turns it into the library's objects (:mod:`.build`); and :func:`run_scenario` runs it and
writes the result folder (:mod:`.run`). The paper's two examples ship as presets
(``rasmc/presets/paper_example1.toml``, ``paper_example2.toml``), loadable by name.

A file may start from another with ``extends = "paper_example1"`` (a preset or a file
relative to this one): tables merge key by key, lists replace, and a table whose
``type``/``kind``/``helper`` changes is replaced whole. Vectors are a number (every
joint) or a list of ``nv`` numbers. Errors are :class:`~rasmc.exceptions.ScenarioError`
starting with the key's path, e.g. ``controller.gamma: must be a positive number or a
list of 3 positive numbers, got -1``.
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
