"""Where the robots shipped with rasmc live (``robots/`` at the repository top).

This module knows only files and names; :mod:`rasmc.robots` builds :class:`~rasmc.Robot`
objects from them, and :mod:`rasmc.robot` asks it whether a path is a project robot (so
``robot`` never imports ``robots``).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from rasmc.exceptions import UnknownRobotError

__all__ = ["PROJECT_ROBOTS", "project_robot_names", "robot_path"]

#: Project robot name -> URDF file name in ``robots/``.
PROJECT_ROBOTS = {"two_link": "two_link.urdf"}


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
    return sorted(PROJECT_ROBOTS)


def robot_path(name: str) -> Path:
    """Path of the URDF of a project robot (e.g. ``"two_link"``)."""
    if name not in PROJECT_ROBOTS:
        raise UnknownRobotError(name, project_robot_names(), where="rasmc's robots/ folder")
    return _robots_dir() / PROJECT_ROBOTS[name]
