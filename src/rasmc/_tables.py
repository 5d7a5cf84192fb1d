"""TOML tables checked by pydantic: the layer under scenario files and study files.

A :class:`Table` is a closed, read-only pydantic model that also reads as a mapping of its
given keys. :func:`check` validates one and turns the first pydantic error into the project's
exception, starting with the key's path, what is allowed and what was given
(``controller.gamma: must be a positive number ..., got -1``); a misspelt key gets a close
match. :func:`read_toml`, :func:`dump_toml` and :func:`shipped_file` read, write and find
the files.
"""

from __future__ import annotations

import difflib
import os
import re
import sys
from collections.abc import Iterator, Mapping
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Annotated, Any, Literal

import tomli_w
from pydantic import BaseModel, ConfigDict, Field, ValidationError, ValidationInfo, WrapValidator
from pydantic import model_validator as _model_validator
from pydantic_core import PydanticCustomError

if sys.version_info >= (3, 11):  # pragma: no cover - depends on the interpreter
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "HERE",
    "Bool",
    "Finite",
    "Int0",
    "Int1",
    "NonNeg",
    "Pos",
    "Str",
    "Table",
    "check",
    "choice",
    "close_match",
    "dump_toml",
    "err",
    "freeze",
    "read_toml",
    "rule",
    "shipped_file",
    "shipped_path",
    "show",
    "thaw",
    "tomllib",
]

HERE = "\0"  # the table in a message: "[<its path>]" (with its type), or "the top level"


def show(value: Any) -> str:
    """A value as it would be written in TOML (for error messages)."""
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {show(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(show(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, str) else str(value)


def close_match(word: Any, words: Any) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``words``, or nothing."""
    close = difflib.get_close_matches(str(word), list(words), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def freeze(obj: Any) -> Any:
    """Read-only mappings and tuples all the way down."""
    if isinstance(obj, Mapping):
        return MappingProxyType({k: freeze(v) for k, v in obj.items()})
    return tuple(freeze(v) for v in obj) if isinstance(obj, (list, tuple)) else obj


def thaw(obj: Any) -> Any:
    """Plain dictionaries and lists all the way down (tables become their given keys)."""
    if isinstance(obj, (Mapping, Table)):
        return {k: thaw(obj[k]) for k in obj}
    return [thaw(v) for v in obj] if isinstance(obj, (list, tuple)) else obj


def err(msg: str, at: str = "") -> PydanticCustomError:
    """An error whose message is final; ``at`` extends the key path (``".phi"``, ``"[0]"``)."""
    return PydanticCustomError("rasmc", "{msg}", {"msg": msg, "at": at})


def rule(text: str, size: str | None = None) -> WrapValidator:
    """Report any failure of the value as ``must be <text>, got <value>``.

    With ``size``, a list must have as many items as the validation context says
    (``{n}`` in ``text`` is then that number).
    """

    def wrap(value: Any, handler: Any, info: ValidationInfo) -> Any:
        n = (info.context or {}).get(size)
        try:
            out = handler(value)
            if n is None or not isinstance(out, list) or len(out) == n:
                return out
        except ValidationError:
            pass
        raise err(f"must be {text.format(n=f'{n} ' if n else '')}, got {show(value)}")

    return WrapValidator(wrap)


def choice(*values: str) -> Any:
    """One of the strings ``values`` (a misspelt one gets a close match)."""

    def wrap(value: Any, handler: Any) -> Any:
        if value in values:
            return handler(value)
        hint = close_match(value, values) if isinstance(value, str) else ""
        raise err(f"must be one of {', '.join(map(repr, values))}, got {show(value)}{hint}")

    return Annotated[Literal[values], WrapValidator(wrap)]


_L = Field(min_length=1)  # a list must not be empty
_F = Annotated[float, Field(allow_inf_nan=False)]
_P = Annotated[float, Field(gt=0, allow_inf_nan=False)]
_N = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Pos = Annotated[_P, rule("a positive number")]
NonNeg = Annotated[_N, rule("a non-negative number")]
Finite = Annotated[_F, rule("a finite number")]
Int0 = Annotated[int, Field(ge=0), rule("an integer >= 0")]
Int1 = Annotated[int, Field(ge=1), rule("an integer >= 1")]
Bool = Annotated[bool, rule("true or false")]
Str = Annotated[str, rule("a string")]


class Table(BaseModel):
    """A TOML table: strict, closed (an unknown key is refused with a close match), frozen.

    It reads as a read-only mapping of the keys that have a value (``t["c"]``,
    ``t.get("phi")``, ``set(t)``; lists as tuples); :meth:`to_dict` gives them as plain
    dictionaries and lists.
    """

    model_config = ConfigDict(strict=True, extra="forbid", frozen=True)

    @_model_validator(mode="before")
    @classmethod
    def _keys(cls, data: Any) -> Any:
        if not isinstance(data, Mapping):
            raise err(f"must be a table {HERE}, got {show(data)}")
        allowed = sorted(cls.model_fields)
        for key in data:
            if key not in allowed:
                msg = f"unknown key{close_match(key, allowed)}; valid keys in {HERE}: "
                raise err(msg + ", ".join(allowed), f".{key}")
        return data

    def __setattr__(self, name: str, value: Any) -> None:
        if not name.startswith("_"):
            raise AttributeError(f"{type(self).__name__} is read-only; {name} cannot be set")
        super().__setattr__(name, value)

    def __getitem__(self, key: str) -> Any:
        if key not in self.__class__.model_fields or getattr(self, key) is None:
            raise KeyError(key)
        return freeze(getattr(self, key))

    def get(self, key: str, default: Any = None) -> Any:
        """The value of ``key``, or ``default`` when it has none."""
        return self[key] if key in self else default

    def __contains__(self, key: object) -> bool:
        return key in self.__class__.model_fields and getattr(self, str(key)) is not None

    def __iter__(self) -> Iterator[str]:  # type: ignore[override]  # keys, as a mapping's
        fields = self.__class__.model_fields
        return iter([k for k, f in fields.items() if not f.exclude and k in self])

    def keys(self) -> list[str]:
        """The keys that have a value (``dict(table)`` works as for a mapping)."""
        return list(self)

    def to_dict(self) -> dict:
        """The given keys as plain, JSON-serialisable dictionaries and lists."""
        return thaw(self)


def _message(e: Mapping[str, Any]) -> tuple[str, str]:
    """The key path and the message of a pydantic error (union tags are ``"=key=value"``)."""
    loc, ctx = e["loc"], e.get("ctx") or {}
    keys = [p for p in loc if not str(p).startswith(("=", "function-"))]
    path = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in keys).lstrip(".")
    if e["type"] == "rasmc":  # a table of a union is named with its type
        last = str(loc[-1]) if loc else ""
        key, _, tag = last[1:].partition("=")
        kind = f" with {key} = {tag!r}" if last.startswith("=") and tag else ""
        where = f"[{path}]{kind}" if path else "the top level"
        return (path + ctx["at"]).lstrip("."), ctx["msg"].replace(HERE, where)
    if e["type"] == "union_tag_invalid":
        key, given = ctx["tag"][1:].split("=", 1)
        allowed = [t.strip("'").split("=")[-1] for t in ctx["expected_tags"].split(", ")]
        msg = "must be one of " + ", ".join(repr(t) for t in allowed if t)
        return f"{path}.{key}".lstrip("."), f"{msg}, got {given!r}" if given else "is required"
    if e["type"] == "union_tag_not_found":
        return path, f"must be a table [{path}], got {show(e['input'])}"
    if e["type"] == "missing":
        return path, "is required"
    if e["type"] == "value_error":  # a validator's own words
        return path, e["msg"].removeprefix("Value error, ")
    return path, f"{e['msg'][:1].lower()}{e['msg'][1:]}, got {show(e['input'])}"


def check(model: type[BaseModel], data: Any, error: type[Exception], **context: Any) -> Any:
    """``model`` validated from ``data`` (``context``: e.g. ``nv`` sizes vectors).

    Raises:
        error: ``error(key_path, message)`` for the first problem.
    """
    try:
        return model.model_validate(data, context=context)
    except ValidationError as exc:
        raise error(*_message(exc.errors(include_url=False)[0])) from None


def read_toml(path: Path, what: str, error: type[Exception], hint: str = "") -> dict:
    """The content of a TOML file; ``what`` ("scenario") names it in messages."""
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise error("", f"{what} file not found: {str(path)!r}{hint}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error("", f"cannot read {what} file {str(path)!r}: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise error("", f"{str(path)!r} is not valid TOML: {exc}") from None


def dump_toml(data: Mapping[str, Any]) -> str:
    """TOML text, with arrays of short scalars on one line (tomli-w writes one item a line)."""

    def join(m: re.Match) -> str:
        line = "[" + ", ".join(x.strip().rstrip(",") for x in m.group(1).splitlines()) + "]"
        return line if len(line) <= 80 else m.group(0)

    return re.sub(r"\[\n((?:[ ]+[^\[\]{}\n]+,\n)+)[ ]*\]", join, tomli_w.dumps(data))


def shipped(package: str) -> list[str]:
    """Names of the TOML files in ``package``'s ``presets`` folder."""
    folder = resources.files(package).joinpath("presets")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def shipped_path(package: str, name: str) -> Path:
    """The path of the shipped file ``name`` (see :func:`shipped`) of ``package``."""
    return Path(str(resources.files(package).joinpath("presets", f"{name}.toml")))


def shipped_file(
    source: str | os.PathLike,
    package: str,
    kind: tuple[str, str, str],
    error: type[Exception],
    base_dir: Path | None = None,
) -> Path:
    """The file of a shipped name (``paper_example1``) or of a path (relative to ``base_dir``).

    ``kind`` names them in messages: ``("a preset", "presets", "scenario")``. A bare name
    (no ``.toml``, no folder) that is neither shipped nor a file is refused, listing them.
    """
    text, names = os.fspath(source), shipped(package)
    path = Path(text) if base_dir is None else base_dir / text
    is_name = isinstance(source, str) and not text.endswith(".toml")
    if is_name and "/" not in text and os.sep not in text:
        if text in names:
            return shipped_path(package, text)
        if not path.exists():
            msg = f"{text!r} is neither a {kind[2]} file nor {kind[0]}{close_match(text, names)}"
            raise error("", f"{msg}; {kind[1]}: {', '.join(names)}")
    return path
