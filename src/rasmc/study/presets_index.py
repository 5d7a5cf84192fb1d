"""The studies shipped in ``rasmc/study/presets`` (loadable by name)."""

from __future__ import annotations

from pathlib import Path

from rasmc._tables import shipped, shipped_path
from rasmc.exceptions import StudyError

__all__ = ["list_studies", "study_path"]


def list_studies() -> list[str]:
    """Names of the shipped study files (``paper_friction_mc``, ...)."""
    return shipped("rasmc.study")


def study_path(name: str) -> Path:
    """Path of a shipped study file.

    Raises:
        StudyError: ``name`` is not a shipped study (the message lists them).
    """
    if name not in list_studies():
        raise StudyError("", f"no shipped study named {name!r}; studies: {list_studies()}")
    return shipped_path("rasmc.study", name)
