"""Robots shipped with rasmc (``robots/`` at the repository top) and a loader by name."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from rasmc.exceptions import UnknownRobotError
from rasmc.robot import Robot, example_robot_names

__all__ = ["load_robot", "project_robot_names", "robot_from_spec", "robot_path"]

_PROJECT_ROBOTS = {"two_link": "two_link.urdf"}


def _robots_dir() -> Path:
    try:  # installed wheel: robots/ is packaged as rasmc/robots_data
        packaged = resources.files("rasmc").joinpath("robots_data")
        if packaged.is_dir():
            return Path(str(packaged))
    except (ModuleNotFoundError, TypeError):  # pragma: no cover
        pass
    return Path(__file__).resolve().parents[2] / "robots"  # source checkout / editable install


def project_robot_names() -> list[str]:
    """Names of the robots in the project's ``robots/`` folder."""
    return sorted(_PROJECT_ROBOTS)


def robot_path(name: str) -> Path:
    """Path of the URDF of a project robot (e.g. ``"two_link"``)."""
    if name not in _PROJECT_ROBOTS:
        raise UnknownRobotError(name, project_robot_names(), where="rasmc's robots/ folder")
    return _robots_dir() / _PROJECT_ROBOTS[name]


def load_robot(spec: str | os.PathLike, **kwargs) -> Robot:
    """Load a robot from a project name, an example-robot-data name, a URDF path or XML.

    ``"two_link"`` is the paper's arm from ``robots/``; ``"ur5"``, ``"panda"``, ... come from
    example-robot-data; anything else is read as a URDF path or XML string. Keyword
    arguments go to :meth:`Robot.from_urdf` / :meth:`Robot.from_example_robot_data`.
    """
    if isinstance(spec, str) and spec in _PROJECT_ROBOTS:
        return Robot.from_urdf(robot_path(spec), **kwargs)
    if isinstance(spec, str) and not spec.lstrip().startswith("<"):
        looks_like_path = os.sep in spec or spec.endswith((".urdf", ".xml")) or Path(spec).is_file()
        if not looks_like_path:
            if spec in example_robot_names():
                return Robot.from_example_robot_data(spec, **kwargs)
            raise UnknownRobotError(
                spec,
                project_robot_names() + example_robot_names(),
                where="rasmc's robots/ folder or example-robot-data",
            )
    return Robot.from_urdf(spec, **kwargs)


def robot_from_spec(spec: dict) -> Robot:
    """Rebuild a robot from :meth:`Robot.spec` (as saved in a result's scenario)."""
    kwargs = {
        "locked_joints": tuple(spec.get("locked_joints", ())),
        "fix_base": bool(spec.get("fix_base", False)),
        "lock_grippers": bool(spec.get("lock_grippers", True)),
    }
    if spec.get("urdf_xml"):
        return Robot.from_urdf(spec["urdf_xml"], **kwargs)
    return load_robot(spec["robot"], **kwargs)
