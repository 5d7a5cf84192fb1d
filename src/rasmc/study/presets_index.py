"""The studies shipped in ``rasmc/study/presets`` (loadable by name)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from rasmc.exceptions import StudyError

__all__ = ["list_studies", "study_path"]


def list_studies() -> list[str]:
    """Names of the shipped study files (``paper_friction_mc``, ...)."""
    folder = resources.files("rasmc.study").joinpath("presets")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def study_path(name: str) -> Path:
    """Path of a shipped study file.

    Raises:
        StudyError: ``name`` is not a shipped study (the message lists them).
    """
    if name not in list_studies():
        raise StudyError("", f"no shipped study named {name!r}; studies: {list_studies()}")
    return Path(str(resources.files("rasmc.study").joinpath("presets", f"{name}.toml")))
