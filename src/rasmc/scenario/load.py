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
from rasmc.scenario.schema import freeze, show, validate

if sys.version_info >= (3, 11):  # pragma: no cover - depends on the interpreter
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["Scenario", "list_presets", "load_scenario", "preset_path", "tomllib"]

_SECTIONS = ("robot", "plant", "reference", "controller", "partition", "simulation", "outputs")


def list_presets() -> list[str]:
    """Names of the scenarios shipped in ``rasmc/presets`` (``paper_example1``, ...)."""
    folder = resources.files("rasmc").joinpath("presets")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def preset_path(name: str) -> Path:
    """Path of a shipped preset scenario file (a ScenarioError lists them if not one)."""
    if name not in list_presets():
        msg = f"no preset scenario named {name!r}; presets: {', '.join(list_presets())}"
        raise ScenarioError("", msg)
    return Path(str(resources.files("rasmc").joinpath("presets", f"{name}.toml")))


def _read_toml(path: Path) -> dict:
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        msg = f"scenario file not found: {str(path)!r}; give a TOML file or a preset name"
        raise ScenarioError("", f"{msg} ({', '.join(list_presets())})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError("", f"cannot read scenario file {str(path)!r}: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError("", f"{str(path)!r} is not valid TOML: {exc}") from None


def _source_path(source: str | os.PathLike, base_dir: Path | None) -> Path:
    """The file of a preset name or a path (relative to ``base_dir``)."""
    text = os.fspath(source)
    is_name = isinstance(source, str) and not text.endswith(".toml")
    is_name = is_name and "/" not in text and os.sep not in text
    if is_name and text in list_presets():
        return preset_path(text)
    path = Path(text) if base_dir is None else base_dir / text
    if is_name and not path.exists():
        msg = f"{text!r} is neither a scenario file nor a preset; presets: "
        raise ScenarioError("", msg + ", ".join(list_presets()))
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
            implicit = {"type": "rasmc"}  # the value when the table does not state it
            kinds = [k for k in ("type", "kind", "helper") if k in value]
            changed = any(value[k] != old.get(k, implicit.get(k)) for k in kinds)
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
    path = _source_path(parent, base_dir)
    if str(path.resolve()) in chain:
        raise ScenarioError("extends", f"scenario files extend each other in a cycle: {path}")
    merged, parent_dir = _expand(_read_toml(path), path.parent, (*chain, str(path.resolve())))
    robot = merged.get("robot")  # a parent's robot path stays relative to its folder
    if isinstance(robot, Mapping) and not Path(str(robot.get("path", "/"))).is_absolute():
        path = os.path.relpath(parent_dir / str(robot["path"]), base_dir)
        merged["robot"] = dict(robot) | {"path": path}
    return _merge(merged, data), base_dir or Path.cwd()


def _compact(text: str) -> str:
    """Join arrays of short scalars, which tomli-w writes one item per line, onto one line."""

    def join(m: re.Match) -> str:
        line = "[" + ", ".join(x.strip().rstrip(",") for x in m.group(1).splitlines()) + "]"
        return line if len(line) <= 80 else m.group(0)

    return re.sub(r"\[\n((?:[ ]+[^\[\]{}\n]+,\n)+)[ ]*\]", join, text)


def _thaw(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {k: _thaw(v) for k, v in obj.items()}
    return [_thaw(v) for v in obj] if isinstance(obj, (list, tuple)) else obj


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
        d = validate(data).model_dump(exclude_none=True)
        sections = {s: freeze(d[s]) for s in _SECTIONS}
        return cls(d["name"], d["description"], **sections, base_dir=str(base_dir), source=source)

    def __hash__(self) -> int:
        return hash(self.to_toml())

    def to_dict(self) -> dict:
        """The scenario as plain dictionaries and lists (JSON-serialisable)."""
        sections = {s: getattr(self, s) for s in _SECTIONS}
        return _thaw({"name": self.name, "description": self.description} | sections)

    def to_toml(self, relative_to: str | os.PathLike | None = None) -> str:
        """The scenario as TOML text; ``load_scenario`` reads it back to an equal scenario.

        Args:
            relative_to: Folder where the text will be saved: a relative ``robot.path`` is
                rewritten relative to it so that the saved file still finds the URDF.
        """
        data = self.to_dict()
        if relative_to is not None and "path" in data["robot"]:
            path = Path(self.base_dir) / data["robot"]["path"]  # unchanged if absolute
            data["robot"]["path"] = os.path.relpath(path, relative_to)
        header = f"# rasmc scenario {self.name!r} (resolved: every default written out)\n"
        return header + _compact(tomli_w.dumps(data))

    def with_overrides(self, overrides: Mapping[str, Any]) -> Scenario:
        """A new scenario with some keys replaced (checked again).

        Args:
            overrides: A nested mapping (``{"simulation": {"duration": 1.5}}``) or dotted
                keys (``{"simulation.duration": 1.5}``); tables on the way are created.
        """
        data = self.to_dict()
        for dotted, value in overrides.items():
            *tables, last = dotted.split(".")
            node = data
            for depth, key in enumerate(tables):
                node = node.setdefault(key, {})
                if not isinstance(node, dict):
                    where = ".".join(tables[: depth + 1])
                    raise ScenarioError(where, f"must be a table to set {dotted}, got {show(node)}")
            old = node.get(last)
            mergeable = isinstance(value, Mapping) and isinstance(old, Mapping) and not tables
            node[last] = _merge(old, value) if mergeable else value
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
        path = _source_path(source, None)
        data, base = _expand(_read_toml(path), path.parent, (str(path.resolve()),))
        scenario = Scenario._checked(data, base, str(source))
    return scenario.with_overrides(overrides) if overrides else scenario
