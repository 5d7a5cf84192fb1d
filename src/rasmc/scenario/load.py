"""Scenario files: presets, ``extends``, overrides, and the checked :class:`Scenario`."""

from __future__ import annotations

import copy
import os
import re
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import tomli_w

from rasmc.exceptions import ScenarioError
from rasmc.scenario.schema import _freeze, _thaw, show, validate

if sys.version_info >= (3, 11):  # pragma: no cover - depends on the interpreter
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["Scenario", "list_presets", "load_scenario", "preset_path", "tomllib"]

_SECTIONS = ("robot", "plant", "reference", "controller", "partition", "simulation", "outputs")
_IMPLICIT = {"type": "rasmc"}  # the value a table has when it does not state the key


def list_presets() -> list[str]:
    """Names of the scenarios shipped in ``rasmc/presets`` (``paper_example1``, ...)."""
    folder = resources.files("rasmc").joinpath("presets")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def preset_path(name: str) -> Path:
    """Path of a shipped preset scenario file.

    Raises:
        ScenarioError: ``name`` is not a preset (the message lists them).
    """
    if name not in list_presets():
        raise ScenarioError(
            "", f"no preset scenario named {name!r}; presets: {', '.join(list_presets())}"
        )
    return Path(str(resources.files("rasmc").joinpath("presets", f"{name}.toml")))


def _read_toml(path: Path) -> dict:
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ScenarioError(
            "",
            f"scenario file not found: {str(path)!r}; give a TOML file or a preset name "
            f"({', '.join(list_presets())})",
        ) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError("", f"cannot read scenario file {str(path)!r}: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError("", f"{str(path)!r} is not valid TOML: {exc}") from None


def _resolve_source(source: str | os.PathLike, base_dir: Path | None) -> Path:
    text = os.fspath(source)
    is_name = isinstance(source, str) and not text.endswith(".toml") and "/" not in text
    is_name = is_name and os.sep not in text
    if is_name and text in list_presets():
        return preset_path(text)
    path = Path(text)
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    if is_name and not path.exists():
        raise ScenarioError(
            "",
            f"{text!r} is neither a scenario file nor a preset; presets: "
            f"{', '.join(list_presets())}",
        )
    return path


def _merge(base: Mapping, top: Mapping) -> dict:
    """``top`` over ``base``: tables merge key by key, everything else is replaced.

    A table whose ``type``, ``kind`` or ``helper`` changes (e.g. ``[controller] type``) is
    replaced as a whole: the keys of the old one would not fit the new one.
    """
    out = copy.deepcopy(dict(base))
    for key, value in top.items():
        old = out.get(key)
        if isinstance(value, Mapping) and isinstance(old, Mapping):
            changed = any(
                k in value and value[k] != old.get(k, _IMPLICIT.get(k))
                for k in ("type", "kind", "helper")
            )
            out[key] = copy.deepcopy(dict(value)) if changed else _merge(old, value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _expand(data: Any, base_dir: Path | None, chain: tuple[str, ...]) -> tuple[dict, Path]:
    """Follow ``extends``; return the merged mapping and the folder of relative paths."""
    if not isinstance(data, Mapping):
        raise ScenarioError("scenario", f"must be a table, got {show(data)}")
    data = dict(data)
    parent = data.pop("extends", None)
    if parent is None:
        return data, base_dir or Path.cwd()
    if not isinstance(parent, str):
        raise ScenarioError("extends", f"must be a string, got {show(parent)}")
    path = _resolve_source(parent, base_dir)
    key = str(path.resolve())
    if key in chain:
        raise ScenarioError("extends", f"scenario files extend each other in a cycle: {path}")
    parent_data, parent_dir = _expand(_read_toml(path), path.parent, (*chain, key))
    merged = _merge(parent_data, data)
    robot = merged.get("robot", {})  # a parent's robot path stays relative to its folder
    if isinstance(robot, Mapping) and "path" in robot and "path" not in data.get("robot", {}):
        p = Path(str(robot["path"]))
        if not p.is_absolute():
            merged["robot"] = dict(robot) | {"path": os.path.relpath(parent_dir / p, base_dir)}
    return merged, base_dir or Path.cwd()


def _set_path(data: dict, dotted: str, value: Any) -> None:
    """Set ``data["a"]["b"] = value`` for ``dotted = "a.b"`` (creating tables)."""
    keys = dotted.split(".")
    node = data
    for depth, key in enumerate(keys[:-1]):
        node = node.setdefault(key, {})
        if not isinstance(node, dict):
            where = ".".join(keys[: depth + 1])
            raise ScenarioError(where, f"must be a table to set {dotted}, got {show(node)}")
    node[keys[-1]] = value


def _compact(text: str) -> str:
    """Join arrays of short scalars, which tomli-w writes one item per line, onto one line."""

    def join(m: re.Match) -> str:
        line = "[" + ", ".join(x.strip().rstrip(",") for x in m.group(1).splitlines()) + "]"
        return line if len(line) <= 80 else m.group(0)

    return re.sub(r"\[\n((?:[ ]+[^\[\]{}\n]+,\n)+)[ ]*\]", join, text)


@dataclass(frozen=True)
class Scenario:
    """A checked scenario: every section with its defaults filled in (read-only).

    Build one with :func:`load_scenario`. Sections are read-only mappings (lists become
    tuples); :meth:`to_dict` gives plain, JSON-serialisable dictionaries and
    :meth:`to_toml` a file that :func:`load_scenario` reads back to an equal scenario.

    Attributes:
        name: Name of the run (the default output folder is ``out/<name>``).
        description: Free text.
        robot, plant, reference, controller, partition, simulation, outputs: The sections
            (their keys: :mod:`rasmc.scenario.schema`, or ``rasmc schema``).
        base_dir: Folder against which a relative ``robot.path`` is resolved.
        source: The file or preset it came from (``None`` for a mapping).
    """

    name: str
    description: str
    robot: Mapping[str, Any]
    plant: Mapping[str, Any]
    reference: Mapping[str, Any]
    controller: Mapping[str, Any]
    partition: Mapping[str, Any]
    simulation: Mapping[str, Any]
    outputs: Mapping[str, Any]
    base_dir: str = field(default=".", compare=False)
    source: str | None = field(default=None, compare=False)

    @classmethod
    def _checked(cls, data: Mapping, base_dir: Path, source: str | None) -> Scenario:
        d = validate(data)
        sections = {s: _freeze(d[s]) for s in _SECTIONS}
        return cls(d["name"], d["description"], **sections, base_dir=str(base_dir), source=source)

    def __hash__(self) -> int:
        return hash(self.to_toml())

    def to_dict(self) -> dict:
        """The scenario as plain dictionaries and lists (JSON-serialisable)."""
        return {"name": self.name, "description": self.description} | {
            s: _thaw(getattr(self, s)) for s in _SECTIONS
        }

    def to_toml(self, relative_to: str | os.PathLike | None = None) -> str:
        """The scenario as TOML text; ``load_scenario`` reads it back to an equal scenario.

        Args:
            relative_to: Folder where the text will be saved: a relative ``robot.path`` is
                rewritten relative to it so that the saved file still finds the URDF.
        """
        data = self.to_dict()
        if relative_to is not None and "path" in data["robot"]:
            p = Path(data["robot"]["path"])
            p = p if p.is_absolute() else Path(self.base_dir) / p
            data["robot"]["path"] = os.path.relpath(p, relative_to)
        header = f"# rasmc scenario {self.name!r} (resolved: every default written out)\n"
        return header + _compact(tomli_w.dumps(data))

    def with_overrides(self, overrides: Mapping[str, Any]) -> Scenario:
        """A new scenario with some keys replaced (checked again).

        Args:
            overrides: A nested mapping (``{"simulation": {"duration": 1.5}}``) or dotted
                keys (``{"simulation.duration": 1.5}``).
        """
        data = self.to_dict()
        for key, value in overrides.items():
            if "." in key:
                _set_path(data, key, value)
            elif isinstance(value, Mapping) and isinstance(data.get(key), Mapping):
                data[key] = _merge(data[key], value)
            else:
                data[key] = value
        return Scenario._checked(data, Path(self.base_dir), self.source)

    @property
    def duration(self) -> float:
        """Length of the run [s]."""
        return float(self.simulation["duration"])

    @property
    def metrics_window(self) -> tuple[float, float]:
        """Window of the steady-state metrics [s] (default: the last sixth of the run)."""
        w = self.outputs.get("metrics_window")
        return (self.duration * 5.0 / 6.0, self.duration) if w is None else (w[0], w[1])

    def build(self):
        """Make the robot, plant, reference, controller and ``simulate`` arguments.

        Returns:
            The :class:`~rasmc.scenario.build.ScenarioObjects`.

        Raises:
            ScenarioError: a value does not fit the robot (vector sizes, parameter, joint
                or frame names, ...); the message names the key.
        """
        from rasmc.scenario.build import build

        return build(self)

    def __repr__(self) -> str:
        robot = self.robot.get("name") or self.robot.get("path")
        return (
            f"Scenario({self.name!r}, robot={robot!r}, controller={self.controller['type']!r}, "
            f"duration={self.duration} s)"
        )


def load_scenario(
    source: str | os.PathLike | Mapping[str, Any] | Scenario,
    *,
    overrides: Mapping[str, Any] | None = None,
) -> Scenario:
    """Read and check a scenario.

    Args:
        source: A preset name (``"paper_example1"``, see :func:`list_presets`), the path
            of a TOML file, or a mapping with the same content (relative robot paths are
            then taken from the current folder).
        overrides: Keys to replace after reading, as for :meth:`Scenario.with_overrides`.

    Returns:
        The checked :class:`Scenario`, with defaults filled in.

    Raises:
        ScenarioError: the file is missing or not TOML, a key is unknown (the message lists
            the valid ones), or a value has the wrong type or range (the message names the
            key's path and what is allowed).
    """
    if isinstance(source, Scenario):
        scenario = source
    elif isinstance(source, Mapping):
        scenario = Scenario._checked(*_expand(source, None, ()), None)
    else:
        path = _resolve_source(source, None)
        data, base = _expand(_read_toml(path), path.parent, (str(path.resolve()),))
        scenario = Scenario._checked(data, base, str(source))
    return scenario.with_overrides(overrides) if overrides else scenario
