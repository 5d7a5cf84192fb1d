r"""Scenario files: one TOML file describes a whole closed-loop run.

A scenario names the robot, the true plant (friction, payload, disturbances, noise), the
reference, the controller and its parameter partition, and the simulation settings.
:func:`load_scenario` reads and checks it (every key and value, with the key's path in
the error message); :meth:`Scenario.build` turns it into the library's objects; and
:func:`run_scenario` runs it and writes the result folder. The paper's two examples ship
as presets (``rasmc/presets/paper_example1.toml``, ``paper_example2.toml``), loadable by
name: ``load_scenario("paper_example1")``.

Schema (``[section]`` tables; every key is optional unless marked *required*; vectors are
a number, broadcast to every joint, or a list of ``nv`` numbers)::

    name = "my_run"                # used for the default output folder
    description = "..."
    extends = "paper_example1"     # a preset name or a file (relative to this one);
                                   # this file's keys override it (tables merge, lists
                                   # replace; a table whose type/kind changes is replaced)

    [robot]                        # *required*: exactly one of name / path
    name = "two_link"              # a project robot or an example-robot-data name ("ur5")
    path = "arm.urdf"              # a URDF file, relative to the scenario file
    locked_joints = ["finger1"]    # joints held at the reference posture
    fix_base = false               # lock a floating root joint

    [plant]                        # the true system (the controller never sees it)
    saturate = true                # clip torques at the URDF effort limits
    viscous = [0.6, 0.4]           # true viscous friction [N·m·s/rad], overrides the URDF
    coulomb = [1.2, 0.8]           # true Coulomb friction [N·m], overrides the URDF
    coulomb_smoothing = 0.0        # [rad/s]: ξ tanh(q̇/ε) instead of ξ sgn(q̇) (0: sgn)
    [plant.noise]                  # measurement noise (standard deviations)
    q = 0.0                        # [rad]
    v = 0.0                        # [rad/s]
    seed = 0
    [plant.payload]                # an unknown load rigidly attached to a frame
    mass = 1.0                     # *required* [kg] > 0
    com = [0.0, 0.0, 0.05]         # centre of mass in the frame [m]
    inertia = [1e-3, 1e-3, 1e-3]   # about the CoM in the frame [kg·m²]: 3 (diagonal) or
                                   # 6 (Ixx, Ixy, Iyy, Ixz, Iyz, Izz) numbers; default 0
    frame = "tool0"                # default: the robot's end-effector frame
    pick_up_time = 0.0             # [s]: carried from then on
    drop_time = 4.0                # [s]: released then (optional)
    [[plant.disturbance]]          # input disturbances d(t, q, q̇), summed
    type = "sinusoidal"            # zero | constant | sinusoidal | viscous | multisine
    amplitude = 0.5                # keys as in rasmc.disturbances (without nv)
    omega = 0.25

    [reference]                    # kind: constant | quintic | minimum_jerk | sinusoid |
    posture = "mid_range"          # or "reference": q, q0/q1, waypoints are offsets from it
    kind = "constant"              # fourier_series (keys as rasmc.trajectories) | exciting
    q = [0.0, 0.0]                 # (FourierSeries.exciting's keys); constant without q
                                   # holds the robot's reference posture

    [controller]                   # no c, gamma, delta, phi: all designed from the model
    type = "rasmc"                 # rasmc | computed_torque  (rasmc.design.design)
    form = "boundary_layer"        # boundary_layer (needs phi) | sign (no phi)
    precision = 0.01               # designed gains: target |e_i| [rad]
    check_gains = false            # given gains: true refuses those beyond the sampled limits
    c = 3.0                        # C_s > 0 [1/s]
    gamma = 0.05                   # Γ: number, list of L, or an L×L SPD matrix
    delta = 2.0                    # δ > 0 [N·m]
    phi = 0.5                      # boundary layer φ > 0 [rad/s]
    theta_hat_E0 = "nominal"       # "nominal" (the URDF's values), a list of L, or a table
    adapt = true                   # false freezes θ̂_E
    [controller.coriolis_bound]    # f_ij of eq. (21)
    type = "nominal"               # nominal (margin, floor) | paper_two_link (eta_bar) | zero
    margin = 0.5
    [[controller.disturbance_bound]]   # segments of (d¹, d², d³), eq. (9)
    t_start = 0.0
    d1 = 1.0
    d2 = 0.0
    d3 = 0.0
    # computed_torque: kp, kd, include_friction, model = "nominal" | "estimates"

    [partition]
    parameterization = "base"      # base | full | paper_two_link
    r1 = 1.0                       # paper_two_link only [m]
    estimated = "all"              # "all" or names / shell patterns ("*.viscous")
    robust = ["v1", "v2"]          # default: every parameter not estimated
    robust_nominal = "nominal"     # θ̂_R: "nominal", a list, or a table name = value
    robust_bound = 0.0             # A ≥ 0: a number, a list, or a table
    # or one of rasmc.partitions' helpers on the base set, with its keyword arguments:
    # helper = "estimate_links"    # links = ["wrist_3_link"] or ["payload"], relative_uncertainty,
    #                              # absolute_floor, friction, viscous_bound, coulomb_bound,
    #                              # extra_estimated
    # helper = "default"           # relative_uncertainty, friction, viscous_bound, coulomb_bound

    [simulation]
    duration = 6.0                 # [s]
    control_period = 0.001         # [s]
    substeps = "auto"              # plant steps per control period, or "auto" (from the plant)
    integrator = "auto"            # auto | rk4 | imex | euler | semi_implicit_euler
    q0 = [1.0, -1.0]               # joint coordinates [rad]; or q0_deg = [60, -60]
    v0 = [0.0, 0.0]                # [rad/s]; default: the reference at t = 0
    max_velocity = 100.0           # [rad/s]: faster means divergence

    [outputs]
    figures = true                 # write figure.png and one PNG per panel
    metrics_window = [5.0, 6.0]    # [s]; default: the last sixth of the run
    compare_label = "paper"        # a column of numbers printed next to max |e_i|
    compare_max_abs_error = [0.038, 0.053]

:func:`load_scenario` checks keys, types and ranges; :meth:`Scenario.build` checks what
needs the robot (vector sizes, parameter and frame names). Both raise
:class:`~rasmc.exceptions.ScenarioError` whose message starts with the key's path, e.g.
``controller.gamma: must be a positive number or a list of 3 positive numbers, got -1``.
"""

from __future__ import annotations

import copy
import difflib
import fnmatch
import inspect
import json
import math
import os
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from rasmc.exceptions import RasmcError, ScenarioError, SimulationError

if sys.version_info >= (3, 11):  # pragma: no cover - depends on the interpreter
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "Scenario",
    "ScenarioObjects",
    "ScenarioRun",
    "list_presets",
    "load_scenario",
    "preset_path",
    "run_scenario",
]

_PRESET_PACKAGE = "rasmc"
_PRESET_DIR = "presets"

# ----------------------------------------------------------------------- the schema
_TOP_KEYS = (
    "name",
    "description",
    "extends",
    "robot",
    "plant",
    "reference",
    "controller",
    "partition",
    "simulation",
    "outputs",
)
_ROBOT_KEYS = ("name", "path", "locked_joints", "fix_base")
_PLANT_KEYS = (
    "saturate",
    "viscous",
    "coulomb",
    "coulomb_smoothing",
    "noise",
    "payload",
    "disturbance",
)
_NOISE_KEYS = ("q", "v", "seed")
_PAYLOAD_KEYS = ("mass", "com", "inertia", "frame", "pick_up_time", "drop_time")
_DISTURBANCE_KEYS = {
    "zero": ((), ()),
    "constant": (("value",), ("t_start",)),
    "sinusoidal": (("amplitude", "omega"), ("phase",)),
    "viscous": (("zeta",), ("t_start",)),
    "multisine": (("amplitude",), ("f_min", "f_max", "n_tones", "seed")),
}
_CONTROLLER_TYPES = ("rasmc", "computed_torque")
_RASMC_KEYS = (
    "type",
    "form",
    "c",
    "gamma",
    "delta",
    "phi",
    "theta_hat_E0",
    "adapt",
    "coriolis_bound",
    "disturbance_bound",
    "precision",
    "check_gains",
)
_CT_KEYS = ("type", "kp", "kd", "include_friction", "model", "theta_hat_E0")
_CORIOLIS_KEYS = {"nominal": ("margin", "floor"), "paper_two_link": ("eta_bar",), "zero": ()}
_SEGMENT_KEYS = ("t_start", "d1", "d2", "d3")
_PARAMETERIZATIONS = ("base", "full", "paper_two_link")
_HELPER_KEYS = {  # rasmc.partitions helpers and their keyword arguments
    "estimate_links": (
        "links",
        "relative_uncertainty",
        "absolute_floor",
        "friction",
        "viscous_bound",
        "coulomb_bound",
        "extra_estimated",
    ),
    "default": ("relative_uncertainty", "friction", "viscous_bound", "coulomb_bound"),
}
_PARTITION_KEYS = (
    "helper",
    "parameterization",
    "r1",
    "estimated",
    "robust",
    "robust_nominal",
    "robust_bound",
)
_SIMULATION_KEYS = (
    "duration",
    "control_period",
    "substeps",
    "integrator",
    "q0",
    "q0_deg",
    "v0",
    "max_velocity",
)
# [reference] posture = "mid_range" | "reference": positions are offsets from that posture
# (joint coordinates, so it exists on every robot; a number is added to every joint).
_POSTURES = ("mid_range", "reference")
_POSTURE_KINDS = {"constant": ("q",), "quintic": ("q0", "q1"), "minimum_jerk": ("waypoints",)}
_OUTPUT_KEYS = ("figures", "metrics_window", "compare_label", "compare_max_abs_error")
_EXCITING_KEYS = (
    "lower",
    "upper",
    "velocity",
    "acceleration",
    "harmonics",
    "base_frequency_hz",
    "seed",
    "margin",
    "center",
    "samples",
)

_DEFAULTS: dict[str, dict[str, Any]] = {
    "plant": {"saturate": True, "coulomb_smoothing": 0.0, "disturbance": []},
    "noise": {"q": 0.0, "v": 0.0, "seed": 0},
    "payload": {"com": [0.0, 0.0, 0.0], "inertia": [0.0, 0.0, 0.0], "pick_up_time": 0.0},
    "rasmc": {
        "type": "rasmc",
        "form": "boundary_layer",
        "c": 3.0,
        "gamma": 0.05,
        "delta": 2.0,
        "theta_hat_E0": "nominal",
        "adapt": True,
        "disturbance_bound": [],
    },
    "computed_torque": {
        "type": "computed_torque",
        "kp": 9.0,
        "kd": 6.0,
        "include_friction": True,
        "model": "nominal",
        "theta_hat_E0": "nominal",
    },
    "partition": {
        "parameterization": "base",
        "estimated": "all",
        "robust_nominal": "nominal",
        "robust_bound": 0.0,
    },
    "simulation": {
        "duration": 6.0,
        "control_period": 1e-3,
        "substeps": "auto",
        "integrator": "auto",
    },
    "outputs": {"figures": True, "compare_label": "compare"},
}


# ---------------------------------------------------------------- value checking
def _show(value: Any) -> str:
    """A value as it would be written in TOML (for error messages)."""
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {_show(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return repr(value)
    return str(value)


def _fail(path: str, rule: str, value: Any) -> None:
    raise ScenarioError(path, f"must be {rule}, got {_show(value)}")


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


_SIGNS = {
    "any": (lambda x: True, "number"),
    "positive": (lambda x: x > 0, "positive number"),
    "nonneg": (lambda x: x >= 0, "non-negative number"),
}


def _noun(sign: str, plural: bool = False) -> str:
    text = _SIGNS[sign][1]
    return text + ("s" if plural else "")


def _number(path: str, x: Any, sign: str = "any") -> float:
    ok, _ = _SIGNS[sign]
    if not (_is_number(x) and ok(x)):
        article = "an" if _noun(sign)[0] in "aeiou" else "a"
        _fail(path, f"{article} {_noun(sign)}", x)
    return float(x)


def _integer(path: str, x: Any, minimum: int = 0) -> int:
    if not (isinstance(x, int) and not isinstance(x, bool) and x >= minimum):
        _fail(path, f"an integer >= {minimum}", x)
    return int(x)


def _boolean(path: str, x: Any) -> bool:
    if not isinstance(x, bool):
        _fail(path, "true or false", x)
    return x


def _string(path: str, x: Any, choices: tuple[str, ...] | None = None) -> str:
    if not isinstance(x, str) or (choices is not None and x not in choices):
        rule = "a string" if choices is None else "one of " + ", ".join(map(repr, choices))
        _fail(path, rule, x)
    return x


def _vector_rule(sign: str, n: int | None, scalar: bool) -> str:
    article = "an" if _noun(sign)[0] in "aeiou" else "a"
    size = f"{n} " if n is not None else ""
    listed = f"a list of {size}{_noun(sign, True)}"
    return f"{article} {_noun(sign)} or {listed}" if scalar else listed


def _vector(
    path: str, x: Any, sign: str = "any", *, n: int | None = None, scalar: bool = True
) -> float | list[float]:
    """A number (if ``scalar``) or a list of numbers (of length ``n`` if given)."""
    rule = _vector_rule(sign, n, scalar)
    ok, _ = _SIGNS[sign]
    if scalar and _is_number(x):
        if not ok(x):
            _fail(path, rule, x)
        return float(x)
    if not isinstance(x, (list, tuple)) or not x or (n is not None and len(x) != n):
        _fail(path, rule, x)
    if not all(_is_number(v) and ok(v) for v in x):
        _fail(path, rule, x)
    return [float(v) for v in x]


def _sized(path: str, x: Any, n: int, sign: str = "any", scalar: bool = True) -> np.ndarray:
    """Check the size of a validated vector against ``n`` and broadcast it."""
    if isinstance(x, list) and len(x) != n:
        _fail(path, _vector_rule(sign, n, scalar), x)
    return np.broadcast_to(np.asarray(x, float), (n,)).copy()


def _numeric_tree(path: str, x: Any) -> Any:
    """A number or a (nested) list of numbers, as for the constructors' arguments."""
    if _is_number(x):
        return x
    if isinstance(x, (list, tuple)) and x:
        return [_numeric_tree(f"{path}[{i}]", v) for i, v in enumerate(x)]
    _fail(path, "a number or a (nested) list of numbers", x)
    return None  # unreachable


def _table(path: str, x: Any) -> Mapping:
    if not isinstance(x, Mapping):
        where = f"a table [{path}]" if path else "a table"
        _fail(path or "scenario", where, x)
    return x


def _check_keys(path: str, table: Mapping, allowed: tuple[str, ...], what: str = "") -> None:
    for key in table:
        if key not in allowed:
            full = f"{path}.{key}" if path else str(key)
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            where = what or (f"[{path}]" if path else "the top level")
            raise ScenarioError(
                full,
                f"unknown key{hint}; valid keys in {where}: {', '.join(sorted(allowed))}",
            )


def _require(path: str, table: Mapping, key: str) -> Any:
    if key not in table or table[key] is None:
        raise ScenarioError(f"{path}.{key}", "is required")
    return table[key]


def _list_of_tables(path: str, x: Any) -> list[Mapping]:
    if isinstance(x, Mapping):
        x = [x]
    if not isinstance(x, (list, tuple)) or not all(isinstance(v, Mapping) for v in x):
        _fail(path, f"a list of tables ([[{path}]] entries)", x)
    return list(x)


def _names(path: str, x: Any, *, allow_all: bool = False) -> str | list[str]:
    if allow_all and x == "all":
        return "all"
    if isinstance(x, str):
        x = [x]
    rule = '"all" or a list of names' if allow_all else "a list of names"
    if not isinstance(x, (list, tuple)) or not all(isinstance(v, str) and v for v in x):
        _fail(path, rule, x)
    return list(x)


# ------------------------------------------------------------------ the sections
def _check_robot(d: Any) -> dict:
    d = _table("robot", d)
    _check_keys("robot", d, _ROBOT_KEYS)
    out: dict[str, Any] = {}
    given = [k for k in ("name", "path") if d.get(k) is not None]
    if len(given) != 1:
        raise ScenarioError(
            "robot",
            "give exactly one of robot.name (a project or example-robot-data robot) "
            f"and robot.path (a URDF file); got {given or 'neither'}",
        )
    out[given[0]] = _string(f"robot.{given[0]}", d[given[0]])
    out["locked_joints"] = _names("robot.locked_joints", d.get("locked_joints", []))
    out["fix_base"] = _boolean("robot.fix_base", d.get("fix_base", False))
    return out


def _check_disturbance(path: str, d: Mapping) -> dict:
    kind = _string(f"{path}.type", _require(path, d, "type"), tuple(_DISTURBANCE_KEYS))
    required, optional = _DISTURBANCE_KEYS[kind]
    _check_keys(path, d, ("type", *required, *optional), f"a disturbance of type {kind!r}")
    out: dict[str, Any] = {"type": kind}
    for key in required:
        _require(path, d, key)
    for key in (*required, *optional):
        if key not in d:
            continue
        p = f"{path}.{key}"
        if key in ("t_start",):
            out[key] = _number(p, d[key], "nonneg")
        elif key in ("n_tones",):
            out[key] = _integer(p, d[key], 1)
        elif key == "seed":
            out[key] = _integer(p, d[key], 0)
        elif key in ("f_min", "f_max", "omega"):
            out[key] = (
                _vector(p, d[key], "positive") if key == "omega" else _number(p, d[key], "positive")
            )
        elif key in ("amplitude",) and kind == "multisine":
            out[key] = _vector(p, d[key], "nonneg")
        else:
            out[key] = _vector(p, d[key], "any")
    return out


def _check_plant(d: Any) -> dict:
    d = _table("plant", d)
    _check_keys("plant", d, _PLANT_KEYS)
    out = copy.deepcopy(_DEFAULTS["plant"])
    if "saturate" in d:
        out["saturate"] = _boolean("plant.saturate", d["saturate"])
    for key in ("viscous", "coulomb"):
        if d.get(key) is not None:
            out[key] = _vector(f"plant.{key}", d[key], "nonneg")
    if "coulomb_smoothing" in d:
        out["coulomb_smoothing"] = _number(
            "plant.coulomb_smoothing", d["coulomb_smoothing"], "nonneg"
        )
    noise = _table("plant.noise", d.get("noise", {}))
    _check_keys("plant.noise", noise, _NOISE_KEYS)
    out["noise"] = {
        "q": _number("plant.noise.q", noise.get("q", 0.0), "nonneg"),
        "v": _number("plant.noise.v", noise.get("v", 0.0), "nonneg"),
        "seed": _integer("plant.noise.seed", noise.get("seed", 0)),
    }
    if d.get("payload") is not None:
        p = _table("plant.payload", d["payload"])
        _check_keys("plant.payload", p, _PAYLOAD_KEYS)
        pay = copy.deepcopy(_DEFAULTS["payload"])
        pay["mass"] = _number(
            "plant.payload.mass", _require("plant.payload", p, "mass"), "positive"
        )
        if "com" in p:
            pay["com"] = _vector("plant.payload.com", p["com"], n=3, scalar=False)
        if "inertia" in p:
            inertia = p["inertia"]
            if not (isinstance(inertia, (list, tuple)) and len(inertia) in (3, 6)):
                _fail("plant.payload.inertia", "a list of 3 or 6 numbers", inertia)
            pay["inertia"] = _vector("plant.payload.inertia", inertia, scalar=False)
        if p.get("frame") is not None:
            pay["frame"] = _string("plant.payload.frame", p["frame"])
        if "pick_up_time" in p:
            pay["pick_up_time"] = _number("plant.payload.pick_up_time", p["pick_up_time"], "nonneg")
        if p.get("drop_time") is not None:
            drop = _number("plant.payload.drop_time", p["drop_time"], "nonneg")
            if drop <= pay["pick_up_time"]:
                _fail(
                    "plant.payload.drop_time",
                    f"later than plant.payload.pick_up_time = {pay['pick_up_time']}",
                    p["drop_time"],
                )
            pay["drop_time"] = drop
        out["payload"] = pay
    terms = _list_of_tables("plant.disturbance", d.get("disturbance", []))
    out["disturbance"] = [
        _check_disturbance(f"plant.disturbance[{i}]", t) for i, t in enumerate(terms)
    ]
    return out


def _reference_kinds() -> tuple[str, ...]:
    from rasmc.trajectories import Reference

    return (*sorted(Reference._registry), "exciting")


def _reference_keys(kind: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(required, optional) keys of a reference kind."""
    from rasmc.trajectories import Reference

    if kind == "exciting":
        return (), _EXCITING_KEYS
    sig = inspect.signature(Reference._registry[kind].__init__)
    params = [p for p in sig.parameters.values() if p.name != "self"]
    required = tuple(p.name for p in params if p.default is inspect.Parameter.empty)
    optional = tuple(p.name for p in params if p.default is not inspect.Parameter.empty)
    if kind == "constant":  # q may be left out: hold the robot's reference posture
        return (), required + optional
    return required, optional


def _check_reference(d: Any) -> dict:
    d = _table("reference", d)
    kind = _string("reference.kind", _require("reference", d, "kind"), _reference_kinds())
    required, optional = _reference_keys(kind)
    posture_keys = ("posture",) if kind in _POSTURE_KINDS else ()
    _check_keys(
        "reference",
        d,
        ("kind", *required, *optional, *posture_keys),
        f"a reference of kind {kind!r}",
    )
    for key in required:
        _require("reference", d, key)
    out: dict[str, Any] = {"kind": kind}
    for key, value in d.items():
        if key == "kind":
            continue
        p = f"reference.{key}"
        if key == "posture":
            out[key] = _string(p, value, _POSTURES)
        elif key in ("harmonics", "samples"):
            out[key] = _integer(p, value, 1)
        elif key == "seed":
            out[key] = _integer(p, value, 0)
        else:
            out[key] = _numeric_tree(p, value)
    return out


def _check_gamma(x: Any) -> Any:
    path = "controller.gamma"
    rule = "a positive number or a list of positive numbers (or an L×L SPD matrix)"
    if _is_number(x):
        if x <= 0:
            _fail(path, rule, x)
        return float(x)
    if isinstance(x, (list, tuple)) and x and all(isinstance(r, (list, tuple)) for r in x):
        n = len(x)
        if not all(len(r) == n and all(_is_number(v) for v in r) for r in x):
            _fail(path, "a square matrix of numbers", x)
        return [[float(v) for v in r] for r in x]
    return _vector(path, x, "positive")


def _check_theta(th: Any) -> Any:
    path = "controller.theta_hat_E0"
    if th == "nominal":
        return "nominal"
    if isinstance(th, Mapping):
        return {str(k): _number(f"{path}.{k}", v) for k, v in th.items()}
    if not isinstance(th, (list, tuple)):
        _fail(path, '"nominal", a list of numbers or a table name = value', th)
    return _vector(path, th, scalar=False)


def _check_controller(d: Any) -> dict:
    d = _table("controller", d)
    kind = _string("controller.type", d.get("type", "rasmc"), _CONTROLLER_TYPES)
    allowed = _RASMC_KEYS if kind == "rasmc" else _CT_KEYS
    _check_keys("controller", d, allowed, f"[controller] of type {kind!r}")
    out = copy.deepcopy(_DEFAULTS[kind])
    if kind == "computed_torque":
        for key in ("kp", "kd"):
            if key in d:
                out[key] = _vector(f"controller.{key}", d[key], "positive")
        if "include_friction" in d:
            out["include_friction"] = _boolean("controller.include_friction", d["include_friction"])
        if "model" in d:
            out["model"] = _string("controller.model", d["model"], ("nominal", "estimates"))
        out["theta_hat_E0"] = _check_theta(d.get("theta_hat_E0", "nominal"))
        return out
    form = _string("controller.form", d.get("form", "boundary_layer"), ("boundary_layer", "sign"))
    out["form"] = form
    designed = form == "boundary_layer" and not any(k in d for k in ("c", "gamma", "delta", "phi"))
    if "precision" in d:
        out["precision"] = _number("controller.precision", d["precision"], "positive")
    if "check_gains" in d:
        out["check_gains"] = _boolean("controller.check_gains", d["check_gains"])
    if designed:
        out["theta_hat_E0"] = _check_theta(d.get("theta_hat_E0", "nominal"))
        if "adapt" in d:
            out["adapt"] = _boolean("controller.adapt", d["adapt"])
        for key in ("c", "gamma", "delta"):
            out.pop(key, None)
        d = {k: v for k, v in d.items() if k not in ("theta_hat_E0", "adapt")}
    for key in ("c", "delta"):
        if key in d:
            out[key] = _vector(f"controller.{key}", d[key], "positive")
    if "gamma" in d:
        out["gamma"] = _check_gamma(d["gamma"])
    if designed:
        pass
    elif form == "boundary_layer":
        if d.get("phi") is None:
            raise ScenarioError(
                "controller.phi",
                "is required when controller.form = 'boundary_layer' (the layer thickness "
                "φ > 0 [rad/s]); use form = 'sign' for the discontinuous law",
            )
        out["phi"] = _vector("controller.phi", d["phi"], "positive")
    elif d.get("phi") is not None:
        raise ScenarioError(
            "controller.phi",
            "must not be given when controller.form = 'sign'; remove it, or set "
            "form = 'boundary_layer'",
        )
    if not designed:
        out["theta_hat_E0"] = _check_theta(d.get("theta_hat_E0", "nominal"))
        if "adapt" in d:
            out["adapt"] = _boolean("controller.adapt", d["adapt"])
    if d.get("coriolis_bound") is not None:
        cb = _table("controller.coriolis_bound", d["coriolis_bound"])
        ctype = _string(
            "controller.coriolis_bound.type",
            _require("controller.coriolis_bound", cb, "type"),
            tuple(_CORIOLIS_KEYS),
        )
        _check_keys(
            "controller.coriolis_bound",
            cb,
            ("type", *_CORIOLIS_KEYS[ctype]),
            f"a Coriolis bound of type {ctype!r}",
        )
        out["coriolis_bound"] = {"type": ctype} | {
            k: _number(f"controller.coriolis_bound.{k}", v, "nonneg")
            for k, v in cb.items()
            if k != "type"
        }
    segments = _list_of_tables("controller.disturbance_bound", d.get("disturbance_bound", []))
    checked, last = [], -math.inf
    for i, seg in enumerate(segments):
        p = f"controller.disturbance_bound[{i}]"
        _check_keys(p, seg, _SEGMENT_KEYS, "a disturbance-bound segment")
        t0 = _number(f"{p}.t_start", seg.get("t_start", 0.0), "nonneg")
        if t0 <= last:
            _fail(f"{p}.t_start", f"later than the previous segment's t_start = {last}", t0)
        last = t0
        checked.append(
            {"t_start": t0}
            | {k: _vector(f"{p}.{k}", seg.get(k, 0.0), "nonneg") for k in ("d1", "d2", "d3")}
        )
    out["disturbance_bound"] = checked
    return out


def _check_partition_helper(d: Mapping) -> dict:
    helper = _string("partition.helper", d["helper"], tuple(_HELPER_KEYS))
    allowed = ("helper", "parameterization", *_HELPER_KEYS[helper])
    _check_keys("partition", d, allowed, f"[partition] with helper = {helper!r}")
    if d.get("parameterization", "base") != "base":
        _fail(
            "partition.parameterization",
            "'base' (the helpers split the base set)",
            d["parameterization"],
        )
    out: dict[str, Any] = {"helper": helper, "parameterization": "base"}
    if helper == "estimate_links":
        links = _require("partition", d, "links")
        if isinstance(links, (str, int)) and not isinstance(links, bool):
            links = [links]
        ok = (
            isinstance(links, (list, tuple))
            and links
            and all(
                (isinstance(x, str) and x) or (isinstance(x, int) and not isinstance(x, bool))
                for x in links
            )
        )
        if not ok:
            _fail(
                "partition.links",
                '"payload" (the link carrying plant.payload), or a list of link names, '
                "joint names or link indices (-1: the last link)",
                d["links"],
            )
        out["links"] = list(links)
        if d.get("extra_estimated") is not None:
            out["extra_estimated"] = _names("partition.extra_estimated", d["extra_estimated"])
        if "absolute_floor" in d:
            out["absolute_floor"] = _number(
                "partition.absolute_floor", d["absolute_floor"], "nonneg"
            )
    for key in ("relative_uncertainty", "viscous_bound", "coulomb_bound"):
        if key in d:
            out[key] = _number(f"partition.{key}", d[key], "nonneg")
    if "friction" in d:
        out["friction"] = _string("partition.friction", d["friction"], ("robust", "estimated"))
    return out


def _check_partition(d: Any) -> dict:
    d = _table("partition", d)
    if d.get("helper") is not None:
        return _check_partition_helper(d)
    _check_keys("partition", d, _PARTITION_KEYS)
    out = copy.deepcopy(_DEFAULTS["partition"])
    if "parameterization" in d:
        out["parameterization"] = _string(
            "partition.parameterization", d["parameterization"], _PARAMETERIZATIONS
        )
    if d.get("r1") is not None:
        if out["parameterization"] != "paper_two_link":
            raise ScenarioError(
                "partition.r1", "is only used with parameterization = 'paper_two_link'"
            )
        out["r1"] = _number("partition.r1", d["r1"], "positive")
    if "estimated" in d:
        out["estimated"] = _names("partition.estimated", d["estimated"], allow_all=True)
    if d.get("robust") is not None:
        out["robust"] = _names("partition.robust", d["robust"])
    nominal = d.get("robust_nominal", "nominal")
    if nominal == "nominal":
        out["robust_nominal"] = "nominal"
    elif isinstance(nominal, Mapping):
        out["robust_nominal"] = {
            str(k): _number(f"partition.robust_nominal.{k}", v) for k, v in nominal.items()
        }
    else:
        if not isinstance(nominal, (list, tuple)):
            _fail("partition.robust_nominal", '"nominal", a list of numbers or a table', nominal)
        out["robust_nominal"] = _vector("partition.robust_nominal", nominal, scalar=False)
    bound = d.get("robust_bound", 0.0)
    if isinstance(bound, Mapping):
        out["robust_bound"] = {
            str(k): _number(f"partition.robust_bound.{k}", v, "nonneg") for k, v in bound.items()
        }
    else:
        out["robust_bound"] = _vector("partition.robust_bound", bound, "nonneg")
    return out


def _check_simulation(d: Any) -> dict:
    from rasmc._names import INTEGRATORS

    d = _table("simulation", d)
    _check_keys("simulation", d, _SIMULATION_KEYS)
    out = copy.deepcopy(_DEFAULTS["simulation"])
    if "duration" in d:
        out["duration"] = _number("simulation.duration", d["duration"], "positive")
    if "control_period" in d:
        out["control_period"] = _number(
            "simulation.control_period", d["control_period"], "positive"
        )
    if "substeps" in d:  # "auto": chosen from the plant by rasmc.simulation.plant_steps
        sub = d["substeps"]
        out["substeps"] = "auto" if sub == "auto" else _integer("simulation.substeps", sub, 1)
    if "integrator" in d:
        out["integrator"] = _string("simulation.integrator", d["integrator"], INTEGRATORS)
    if d.get("q0") is not None and d.get("q0_deg") is not None:
        raise ScenarioError("simulation.q0_deg", "give either q0 [rad] or q0_deg [deg], not both")
    for key in ("q0", "q0_deg", "v0"):
        if d.get(key) is not None:
            out[key] = _vector(f"simulation.{key}", d[key], scalar=False)
    if d.get("max_velocity") is not None:
        out["max_velocity"] = _number("simulation.max_velocity", d["max_velocity"], "positive")
    return out


def _check_outputs(d: Any) -> dict:
    d = _table("outputs", d)
    _check_keys("outputs", d, _OUTPUT_KEYS)
    out = copy.deepcopy(_DEFAULTS["outputs"])
    if "figures" in d:
        out["figures"] = _boolean("outputs.figures", d["figures"])
    if d.get("metrics_window") is not None:
        w = d["metrics_window"]
        rule = "a list [t_start, t_end] of two non-negative numbers with t_start < t_end"
        if not (isinstance(w, (list, tuple)) and len(w) == 2 and all(_is_number(v) for v in w)):
            _fail("outputs.metrics_window", rule, w)
        if not 0 <= w[0] < w[1]:
            _fail("outputs.metrics_window", rule, w)
        out["metrics_window"] = [float(w[0]), float(w[1])]
    if "compare_label" in d:
        out["compare_label"] = _string("outputs.compare_label", d["compare_label"])
    if d.get("compare_max_abs_error") is not None:
        out["compare_max_abs_error"] = _vector(
            "outputs.compare_max_abs_error", d["compare_max_abs_error"], "nonneg", scalar=False
        )
    return out


def _check(data: Mapping) -> dict:
    """Validate a whole (merged) scenario mapping; return it with defaults filled in."""
    data = _table("", data)
    _check_keys("", data, _TOP_KEYS)
    if "robot" not in data:
        raise ScenarioError("robot", "is required: a [robot] table with name or path")
    if "reference" not in data:
        raise ScenarioError("reference", "is required: a [reference] table with a kind")
    return {
        "name": _string("name", data.get("name", "scenario")),
        "description": _string("description", data.get("description", "")),
        "robot": _check_robot(data["robot"]),
        "plant": _check_plant(data.get("plant", {})),
        "reference": _check_reference(data["reference"]),
        "controller": _check_controller(data.get("controller", {})),
        "partition": _check_partition(data.get("partition", {})),
        "simulation": _check_simulation(data.get("simulation", {})),
        "outputs": _check_outputs(data.get("outputs", {})),
    }


# ------------------------------------------------------------------- presets, files
def list_presets() -> list[str]:
    """Names of the scenarios shipped in ``rasmc/presets`` (``paper_example1``, ...)."""
    folder = resources.files(_PRESET_PACKAGE).joinpath(_PRESET_DIR)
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
    return Path(str(resources.files(_PRESET_PACKAGE).joinpath(_PRESET_DIR, f"{name}.toml")))


def _read_toml(path: Path) -> dict:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(
            "",
            f"scenario file not found: {str(path)!r}; give a TOML file or a preset name "
            f"({', '.join(list_presets())})",
        ) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError("", f"cannot read scenario file {str(path)!r}: {exc}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError("", f"{str(path)!r} is not valid TOML: {exc}") from None


def _resolve_source(source: str | os.PathLike, base_dir: Path | None) -> Path:
    text = os.fspath(source)
    looks_like_name = (
        isinstance(source, str)
        and not text.endswith(".toml")
        and os.sep not in text
        and "/" not in text
    )
    if looks_like_name and text in list_presets():
        return preset_path(text)
    path = Path(text)
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    if looks_like_name and not path.exists():
        raise ScenarioError(
            "",
            f"{text!r} is neither a scenario file nor a preset; presets: "
            f"{', '.join(list_presets())}",
        )
    return path


_IMPLICIT = {"type": "rasmc"}  # the value a table has when it does not state the key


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


def _expand(data: Mapping, base_dir: Path | None, chain: tuple[str, ...]) -> tuple[dict, Path]:
    """Follow ``extends``; return the merged mapping and the folder of relative paths."""
    data = dict(_table("", data))
    parent = data.pop("extends", None)
    if parent is None:
        return data, base_dir or Path.cwd()
    _string("extends", parent)
    path = _resolve_source(parent, base_dir)
    key = str(path.resolve())
    if key in chain:
        raise ScenarioError("extends", f"scenario files extend each other in a cycle: {path}")
    parent_data, parent_dir = _expand(_read_toml(path), path.parent, (*chain, key))
    merged = _merge(parent_data, data)
    # A robot path of the parent stays relative to the parent's folder.
    robot = merged.get("robot", {})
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
        nxt = node.setdefault(key, {})
        if not isinstance(nxt, dict):
            _fail(".".join(keys[: depth + 1]), "a table to set " + dotted, nxt)
        node = nxt
    node[keys[-1]] = value


def _freeze(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return MappingProxyType({k: _freeze(v) for k, v in obj.items()})
    if isinstance(obj, (list, tuple)):
        return tuple(_freeze(v) for v in obj)
    return obj


def _thaw(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {k: _thaw(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_thaw(v) for v in obj]
    return obj


# ------------------------------------------------------------------ TOML writing
def _toml_key(key: str) -> str:
    return key if key and all(c.isalnum() or c in "_-" for c in key) else json.dumps(key)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, Mapping):
        inner = ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items())
        return "{ " + inner + " }" if inner else "{}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def _is_table_array(value: Any) -> bool:
    return (
        isinstance(value, (list, tuple))
        and bool(value)
        and all(isinstance(v, Mapping) for v in value)
    )


def _toml_lines(table: Mapping, prefix: tuple[str, ...] = ()) -> list[str]:
    lines = []
    for key, value in table.items():
        if value is None or isinstance(value, Mapping) or _is_table_array(value):
            continue
        lines.append(f"{_toml_key(key)} = {_toml_value(value)}")
    for key, value in table.items():
        name = ".".join(_toml_key(k) for k in (*prefix, key))
        if isinstance(value, Mapping):
            lines += ["", f"[{name}]", *_toml_lines(value, (*prefix, key))]
        elif _is_table_array(value):
            for item in value:
                lines += ["", f"[[{name}]]", *_toml_lines(item, (*prefix, key))]
    return lines


# ------------------------------------------------------------------- the scenario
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
            (see the module documentation for their keys).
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

    _SECTIONS = (
        "robot",
        "plant",
        "reference",
        "controller",
        "partition",
        "simulation",
        "outputs",
    )

    @classmethod
    def _from_checked(cls, data: dict, base_dir: Path, source: str | None) -> Scenario:
        return cls(
            name=data["name"],
            description=data["description"],
            **{s: _freeze(data[s]) for s in cls._SECTIONS},
            base_dir=str(base_dir),
            source=source,
        )

    def __hash__(self) -> int:
        return hash(self.to_toml())

    def to_dict(self) -> dict:
        """The scenario as plain dictionaries and lists (JSON-serialisable)."""
        out = {"name": self.name, "description": self.description}
        out.update({s: _thaw(getattr(self, s)) for s in self._SECTIONS})
        return out

    def to_toml(self, relative_to: str | os.PathLike | None = None) -> str:
        """The scenario as TOML text; ``load_scenario`` reads it back to an equal scenario.

        Args:
            relative_to: Folder where the text will be saved: a relative ``robot.path`` is
                rewritten relative to it so that the saved file still finds the URDF.
        """
        data = self.to_dict()
        if relative_to is not None and "path" in data["robot"]:
            p = Path(data["robot"]["path"])
            if not p.is_absolute():
                p = Path(self.base_dir) / p
            data["robot"]["path"] = os.path.relpath(p, relative_to)
        header = f"# rasmc scenario {self.name!r} (resolved: every default written out)\n"
        return header + "\n".join(_toml_lines(data)).strip() + "\n"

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
        return Scenario._from_checked(_check(data), Path(self.base_dir), self.source)

    @property
    def duration(self) -> float:
        """Length of the run [s]."""
        return float(self.simulation["duration"])

    @property
    def metrics_window(self) -> tuple[float, float]:
        """Window of the steady-state metrics [s] (default: the last sixth of the run)."""
        w = self.outputs.get("metrics_window")
        if w is None:
            return (self.duration * 5.0 / 6.0, self.duration)
        return (float(w[0]), float(w[1]))

    def build(self) -> ScenarioObjects:
        """Make the robot, plant, reference, controller and ``simulate`` arguments.

        Raises:
            ScenarioError: a value does not fit the robot (vector sizes, parameter, joint
                or frame names, ...); the message names the key.
        """
        return _Builder(self).build()

    def __repr__(self) -> str:
        robot = self.robot.get("name") or self.robot.get("path")
        return (
            f"Scenario({self.name!r}, robot={robot!r}, controller={self.controller['type']!r}, "
            f"duration={self.duration} s)"
        )


def load_scenario(
    source: str | os.PathLike | Mapping[str, Any],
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
        data, base_dir = _expand(source, None, ())
        scenario = Scenario._from_checked(_check(data), base_dir, None)
    else:
        path = _resolve_source(source, None)
        data, base_dir = _expand(_read_toml(path), path.parent, (str(path.resolve()),))
        scenario = Scenario._from_checked(_check(data), base_dir, str(source))
    if overrides:
        scenario = scenario.with_overrides(overrides)
    return scenario


# ------------------------------------------------------------------------- building
@dataclass(frozen=True)
class ScenarioObjects:
    """What :meth:`Scenario.build` makes: everything :func:`rasmc.simulation.simulate` needs.

    Attributes:
        scenario: The scenario it was built from.
        robot: The controller's nominal model.
        plant: The true system (friction overrides, payload events, disturbance, noise).
        reference: The reference trajectory.
        controller: The controller (built from ``robot`` only).
        partition: The parameter partition (``None`` for computed torque on the robot model).
        simulate_kwargs: ``duration``, ``q0``, ``v0``, ``control_period``, ``substeps``,
            ``integrator`` (and ``max_velocity``) for ``simulate``.
    """

    scenario: Scenario
    robot: Any
    plant: Any
    reference: Any
    controller: Any
    partition: Any
    simulate_kwargs: Mapping[str, Any]

    def simulate(self, **kwargs: Any):
        """Run :func:`rasmc.simulation.simulate` (keyword arguments override the scenario's).

        Returns:
            The :class:`~rasmc.results.SimulationResult`; its ``scenario["scenario"]`` holds
            :meth:`Scenario.to_dict`.
        """
        from rasmc.simulation import simulate

        args = dict(self.simulate_kwargs)
        args.setdefault("scenario", self.scenario.to_dict())
        args.update(kwargs)
        return simulate(self.controller, self.plant, self.reference, **args)


class _Builder:
    """Turns a checked :class:`Scenario` into objects, naming keys in every error."""

    def __init__(self, scenario: Scenario) -> None:
        self.sc = scenario
        self._payload = None

    def build(self) -> ScenarioObjects:
        robot = self.robot()
        plant = self.plant(robot)
        reference = self.reference(robot)
        partition = self.partition(robot)
        self._reference = reference
        controller = self.controller(robot, partition)
        kwargs = self.simulate_kwargs(robot)
        return ScenarioObjects(
            self.sc, robot, plant, reference, controller, partition, MappingProxyType(kwargs)
        )

    # ------------------------------------------------------------------ robot
    def robot(self):
        from rasmc.robot import Robot, example_robot_names
        from rasmc.robots import project_robot_names, robot_path

        r = self.sc.robot
        kwargs = {"locked_joints": tuple(r["locked_joints"]), "fix_base": r["fix_base"]}
        key = "robot.path" if "path" in r else "robot.name"
        try:
            if "path" in r:
                path = Path(r["path"])
                if not path.is_absolute():
                    path = Path(self.sc.base_dir) / path
                return Robot.from_urdf(path, **kwargs)
            name = r["name"]
            if name in project_robot_names():
                return Robot.from_urdf(robot_path(name), **kwargs)
            if name in example_robot_names():
                return Robot.from_example_robot_data(name, **kwargs)
            names = [*project_robot_names(), *example_robot_names()]
            raise ScenarioError(
                key,
                f"no robot named {name!r} (for a URDF file use robot.path); robots: "
                + ", ".join(names),
            )
        except ScenarioError:
            raise
        except RasmcError as exc:
            if type(exc).__name__ == "UnknownJointError":
                key = "robot.locked_joints"
            raise ScenarioError(key, str(exc)) from None

    # ------------------------------------------------------------------ plant
    def plant(self, nominal):
        from rasmc.disturbances import SumDisturbance, disturbance_from_dict
        from rasmc.simulation import Plant

        p = self.sc.plant
        nv = nominal.nv
        true = nominal.copy()
        damping = friction = None
        if p.get("viscous") is not None:
            damping = _sized("plant.viscous", _thaw(p["viscous"]), nv, "nonneg")
        if p.get("coulomb") is not None:
            friction = _sized("plant.coulomb", _thaw(p["coulomb"]), nv, "nonneg")
        if damping is not None or friction is not None:
            true = true.with_friction(damping=damping, friction=friction)
        self._payload = None
        if p.get("payload") is not None:
            self._payload = self.payload(true, p["payload"])
        terms = []
        for i, d in enumerate(p["disturbance"]):
            spec = _thaw(d) | {"nv": nv}
            for key in ("value", "amplitude", "omega", "phase", "zeta"):
                if isinstance(spec.get(key), list):
                    _sized(f"plant.disturbance[{i}].{key}", spec[key], nv)
            try:
                terms.append(disturbance_from_dict(spec))
            except RasmcError as exc:
                raise ScenarioError(f"plant.disturbance[{i}]", str(exc)) from None
        disturbance = None
        if len(terms) == 1:
            disturbance = terms[0]
        elif terms:
            disturbance = SumDisturbance(terms)
        noise = p["noise"]
        kwargs = {
            "disturbance": disturbance,
            "saturate": p["saturate"],
            "coulomb_smoothing": p["coulomb_smoothing"],
            "noise_q": noise["q"],
            "noise_v": noise["v"],
            "noise_seed": noise["seed"],
        }
        try:
            if self._payload is None:
                return Plant(true, **kwargs)
            from rasmc.payload import payload_plant

            pay = p["payload"]
            pick = pay["pick_up_time"] if pay["pick_up_time"] > 0 else None
            return payload_plant(true, self._payload, pick, pay.get("drop_time"), **kwargs)
        except RasmcError as exc:
            raise ScenarioError("plant", str(exc)) from None

    def payload(self, robot, pay):
        """The :class:`~rasmc.payload.Payload` of ``[plant.payload]`` (frame checked)."""
        from rasmc.payload import Payload, payload_joint

        frame = pay.get("frame") or robot.end_effector_frame()
        inertia = list(pay["inertia"])
        if len(inertia) == 3:
            I3 = np.diag(inertia)
        else:
            ixx, ixy, iyy, ixz, iyz, izz = inertia
            I3 = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        try:
            payload = Payload(float(pay["mass"]), np.asarray(pay["com"], float), I3, frame)
        except RasmcError as exc:
            raise ScenarioError("plant.payload.inertia", str(exc)) from None
        try:
            payload_joint(robot, payload)
        except RasmcError as exc:
            raise ScenarioError("plant.payload.frame", str(exc)) from None
        return payload

    # -------------------------------------------------------------- reference
    def reference(self, robot):
        from rasmc.trajectories import FourierSeries, reference_from_dict

        d = _thaw(self.sc.reference)
        kind = d.pop("kind")
        posture = d.pop("posture", None)
        if posture is not None:
            base = robot.mid_range() if posture == "mid_range" else robot.reference_coordinates
            for key in _POSTURE_KINDS[kind]:
                if key not in d:
                    d[key] = [0.0] if key == "waypoints" else 0.0
                rows = d[key] if key == "waypoints" else [d[key]]
                shifted = []
                for i, row in enumerate(rows):
                    where = f"reference.{key}" + (f"[{i}]" if key == "waypoints" else "")
                    shifted.append((base + _sized(where, row, robot.nv)).tolist())
                d[key] = shifted if key == "waypoints" else shifted[0]
        try:
            if kind == "exciting":
                ref = FourierSeries.exciting(robot, **d)
            else:
                if kind == "constant" and "q" not in d:
                    d["q"] = robot.coordinates(robot.q_reference).tolist()
                ref = reference_from_dict({"kind": kind, **d})
        except RasmcError as exc:
            raise ScenarioError("reference", str(exc)) from None
        if ref.nv != robot.nv:
            raise ScenarioError(
                "reference",
                f"has {ref.nv} joint coordinate(s), but robot {robot.name!r} has "
                f"nv = {robot.nv} ({', '.join(robot.dof_names)})",
            )
        return ref

    # -------------------------------------------------------------- partition
    def parameterization(self, robot):
        from rasmc.parameters import base_parameters, full_parameters, paper_two_link_parameters
        from rasmc.regressor import Regressor

        d = self.sc.partition
        reg = Regressor(robot)
        kind = d["parameterization"]
        try:
            if kind == "base":
                return base_parameters(reg)
            if kind == "full":
                return full_parameters(reg)
            return paper_two_link_parameters(reg, r1=d.get("r1", 1.0))
        except RasmcError as exc:
            raise ScenarioError("partition.parameterization", str(exc)) from None

    def partition(self, robot):
        from rasmc.parameters import Partition

        c = self.sc.controller
        if c["type"] == "computed_torque" and c["model"] == "nominal":
            return None
        d = self.sc.partition
        if d.get("helper") is not None:
            return self.partition_helper(robot, d)
        par = self.parameterization(robot)
        names = list(par.names)
        estimated = self._select("partition.estimated", d["estimated"], names)
        robust = None
        if d.get("robust") is not None:
            robust = self._select("partition.robust", d["robust"], names)
        rest = robust if robust is not None else [n for n in names if n not in estimated]
        values = par.values(robot, check=False)
        index = {n: i for i, n in enumerate(names)}
        nominal = d["robust_nominal"]
        if nominal == "nominal":
            nominal = [float(values[index[n]]) for n in rest]
        nominal = self._per_name("partition.robust_nominal", _thaw(nominal), rest, "number")
        bound = _thaw(d["robust_bound"])
        if _is_number(bound):
            bound = [float(bound)] * len(rest)
        bound = self._per_name("partition.robust_bound", bound, rest, "non-negative number")
        try:
            return Partition(par, estimated, robust, robust_nominal=nominal, robust_bound=bound)
        except RasmcError as exc:
            raise ScenarioError("partition", str(exc)) from None

    def partition_helper(self, robot, d):
        from rasmc import partitions

        kwargs = {k: _thaw(v) for k, v in d.items() if k not in ("helper", "parameterization")}
        if d["helper"] == "default":
            func = partitions.default_partition
        else:
            func = partitions.estimate_links
            links = kwargs.pop("links")
            if "payload" in links:
                if self._payload is None:
                    raise ScenarioError(
                        "partition.links", '"payload" needs a [plant.payload] table'
                    )
                links = [self._payload if x == "payload" else x for x in links]
            kwargs["links"] = links
        try:
            return func(robot, **kwargs)
        except RasmcError as exc:
            key = "partition.links" if "link" in str(exc).lower() else "partition"
            raise ScenarioError(key, str(exc)) from None

    @staticmethod
    def _select(path: str, patterns, names: list[str]) -> list[str]:
        if patterns == "all":
            return list(names)
        out: list[str] = []
        for i, pattern in enumerate(patterns):
            hits = [n for n in names if fnmatch.fnmatchcase(n, pattern)]
            if not hits:
                shown = ", ".join(names[:40]) + (" ..." if len(names) > 40 else "")
                raise ScenarioError(
                    f"{path}[{i}]",
                    f"no parameter matches {pattern!r}; the parameters are: {shown}",
                )
            out += [n for n in hits if n not in out]
        return out

    @staticmethod
    def _per_name(path: str, values, names: list[str], noun: str) -> list[float]:
        """A list of len(names) from a list or a name → value table."""
        if isinstance(values, dict):
            unknown = [k for k in values if k not in names]
            if unknown:
                raise ScenarioError(
                    f"{path}.{unknown[0]}",
                    f"is not a robust parameter; the robust parameters are: {', '.join(names)}",
                )
            missing = [n for n in names if n not in values]
            if missing:
                raise ScenarioError(path, f"gives no value for {', '.join(missing)}")
            return [float(values[n]) for n in names]
        if len(values) != len(names):
            _fail(
                path,
                f"a list of {len(names)} {noun}s (one per robust parameter: {', '.join(names)})",
                values,
            )
        return [float(v) for v in values]

    # ------------------------------------------------------------- controller
    def controller(self, robot, partition):
        from rasmc.controllers import (
            ComputedTorque,
            DisturbanceBound,
            NominalCoriolisBound,
            PaperTwoLinkCoriolisBound,
            RobustAdaptiveSMC,
            ZeroCoriolisBound,
        )

        c = self.sc.controller
        nv = robot.nv
        if c["type"] == "computed_torque":
            kp = _sized("controller.kp", _thaw(c["kp"]), nv, "positive")
            kd = _sized("controller.kd", _thaw(c["kd"]), nv, "positive")
            if c["model"] == "nominal":
                return ComputedTorque(robot, kp=kp, kd=kd, include_friction=c["include_friction"])
            theta = np.concatenate([self._theta_E0(robot, partition, c), partition.robust_nominal])
            order = [*partition.estimated, *partition.robust]
            par = partition.parameterization
            full = np.zeros(par.size)
            for name, value in zip(order, theta, strict=True):
                full[par.index(name)] = value
            return ComputedTorque.from_parameters(par, full, kp=kp, kd=kd)
        if c["form"] == "boundary_layer" and c.get("phi") is None:
            return self.designed_controller(robot, partition)
        L = partition.n_estimated
        c_gain = _sized("controller.c", _thaw(c["c"]), nv, "positive")
        delta = _sized("controller.delta", _thaw(c["delta"]), nv, "positive")
        phi = None
        if c["form"] == "boundary_layer":
            phi = _sized("controller.phi", _thaw(c["phi"]), nv, "positive")
        gamma = _thaw(c["gamma"])
        if isinstance(gamma, list) and gamma and isinstance(gamma[0], list):
            if len(gamma) != L:
                _fail(
                    "controller.gamma",
                    f"a positive number, a list of {L} positive numbers or a {L}×{L} "
                    "symmetric positive definite matrix",
                    gamma,
                )
        elif isinstance(gamma, list) and len(gamma) != L:
            _fail("controller.gamma", f"a positive number or a list of {L} positive numbers", gamma)
        cb = c.get("coriolis_bound")
        if cb is None:
            bound = NominalCoriolisBound(robot, margin=0.5)
        elif cb["type"] == "nominal":
            bound = NominalCoriolisBound(
                robot, margin=cb.get("margin", 0.5), floor=cb.get("floor", 0.0)
            )
        elif cb["type"] == "paper_two_link":
            if nv != 2:
                raise ScenarioError(
                    "controller.coriolis_bound.type",
                    f"'paper_two_link' is for a two-joint arm; {robot.name!r} has nv = {nv}",
                )
            bound = PaperTwoLinkCoriolisBound(eta_bar=cb.get("eta_bar", 1.0))
        else:
            bound = ZeroCoriolisBound(nv)
        segments = []
        for i, seg in enumerate(c["disturbance_bound"]):
            p = f"controller.disturbance_bound[{i}]"
            segments.append(
                (
                    seg["t_start"],
                    *[_sized(f"{p}.{k}", _thaw(seg[k]), nv, "nonneg") for k in ("d1", "d2", "d3")],
                )
            )
        theta_hat_E0 = self._theta_E0(robot, partition, c)
        try:
            dist_bound = DisturbanceBound(segments, nv) if segments else DisturbanceBound.zero(nv)
            return RobustAdaptiveSMC(
                partition,
                c=c_gain,
                gamma=gamma,
                delta=delta,
                theta_hat_E0=theta_hat_E0,
                phi=phi,
                coriolis_bound=bound,
                disturbance_bound=dist_bound,
                adapt=c["adapt"],
                reference=getattr(self, "_reference", None),
                duration=self.sc.simulation["duration"],
                control_period=self.sc.simulation["control_period"],
                check_gains="raise" if c.get("check_gains", False) else "warn",
            )
        except RasmcError as exc:
            key = "controller.gamma" if "Gamma" in str(exc) else "controller"
            raise ScenarioError(key, str(exc)) from None

    def designed_controller(self, robot, partition):
        """The paper's law with every gain from :func:`rasmc.design.design`."""
        from rasmc.controllers import DisturbanceBound, NominalCoriolisBound, RobustAdaptiveSMC

        c = self.sc.controller
        nv = robot.nv
        segments = [
            (
                seg["t_start"],
                *[
                    _sized(f"controller.disturbance_bound[{i}].{k}", _thaw(seg[k]), nv, "nonneg")
                    for k in ("d1", "d2", "d3")
                ],
            )
            for i, seg in enumerate(c["disturbance_bound"])
        ]
        cb = c.get("coriolis_bound")
        bound = None
        if cb is not None and cb["type"] == "nominal":
            bound = NominalCoriolisBound(
                robot, margin=cb.get("margin", 0.5), floor=cb.get("floor", 0.0)
            )
        elif cb is not None:
            raise ScenarioError(
                "controller.coriolis_bound.type",
                "must be 'nominal' when the gains are designed (leave the table out for the "
                "designed bound)",
            )
        try:
            return RobustAdaptiveSMC(
                partition,
                theta_hat_E0=self._theta_E0(robot, partition, c),
                coriolis_bound=bound,
                disturbance_bound=DisturbanceBound(segments, nv) if segments else None,
                adapt=c.get("adapt", True),
                reference=self._reference,
                duration=self.sc.simulation["duration"],
                control_period=self.sc.simulation["control_period"],
                precision=c.get("precision"),
            )
        except RasmcError as exc:
            raise ScenarioError("controller", str(exc)) from None

    @staticmethod
    def _theta_E0(robot, partition, c) -> np.ndarray:
        est = list(partition.estimated)
        th = _thaw(c.get("theta_hat_E0", "nominal"))
        nominal = None
        if th == "nominal" or isinstance(th, dict):
            theta_E, _ = partition.true_values(robot, check=False)
            nominal = dict(zip(est, theta_E.tolist(), strict=True))
        if th == "nominal":
            return np.array([nominal[n] for n in est])
        if isinstance(th, dict):
            unknown = [k for k in th if k not in est]
            if unknown:
                raise ScenarioError(
                    f"controller.theta_hat_E0.{unknown[0]}",
                    f"is not an estimated parameter; the estimated ones are: {', '.join(est)}",
                )
            return np.array([th.get(n, nominal[n]) for n in est])
        if len(th) != len(est):
            _fail(
                "controller.theta_hat_E0",
                f'"nominal" or a list of {len(est)} numbers (one per estimated parameter: '
                f"{', '.join(est[:12])}{' ...' if len(est) > 12 else ''})",
                th,
            )
        return np.asarray(th, float)

    # ------------------------------------------------------------- simulation
    def simulate_kwargs(self, robot) -> dict:
        s = self.sc.simulation
        out: dict[str, Any] = {
            "duration": s["duration"],
            "control_period": s["control_period"],
            "substeps": None if s["substeps"] == "auto" else s["substeps"],
            "integrator": s["integrator"],
        }
        nv = robot.nv
        if s.get("q0") is not None:
            out["q0"] = _sized("simulation.q0", _thaw(s["q0"]), nv, scalar=False)
        elif s.get("q0_deg") is not None:
            out["q0"] = np.deg2rad(
                _sized("simulation.q0_deg", _thaw(s["q0_deg"]), nv, scalar=False)
            )
        if s.get("v0") is not None:
            out["v0"] = _sized("simulation.v0", _thaw(s["v0"]), nv, scalar=False)
        if s.get("max_velocity") is not None:
            out["max_velocity"] = s["max_velocity"]
        return out


# --------------------------------------------------------------------------- running
@dataclass
class ScenarioRun:
    """A finished (or partial) run of a scenario, with its metrics.

    Attributes:
        scenario: The scenario that was run.
        result: The :class:`~rasmc.results.SimulationResult`.
        metrics: Whole-run metrics (:meth:`SimulationResult.metrics`) plus ``window``
            (the same over :attr:`Scenario.metrics_window`), ``reaching_time_s``,
            ``theta_hat_final``, ``theta_true`` and ``wall_time_s``.
        out: The folder written, or ``None``.
        wall_time_s: Wall-clock time of the simulation [s].
        health: The verdict (:class:`rasmc.health.Health`) over the metrics window.
    """

    scenario: Scenario
    result: Any
    metrics: dict
    out: Path | None
    wall_time_s: float
    health: Any = None

    def table(self) -> str:
        """Plain-text summary: per joint, errors and torques (and a comparison column)."""
        return _summary_table(self.scenario, self.result, self.metrics)


def _metrics(scenario: Scenario, result, controller, wall: float) -> dict:
    metrics = result.metrics() if result.n_steps else {}
    t_end = float(result.t[-1]) if result.n_steps else 0.0
    t0, t1 = scenario.metrics_window
    if result.n_steps and not np.any(result.window(t0, t1)):
        t0, t1 = t_end * 5.0 / 6.0, t_end  # e.g. a shortened or interrupted run
        metrics["window_fallback"] = list(scenario.metrics_window)
    metrics["window"] = result.metrics(t0, t1) if result.n_steps else {}
    phi = getattr(controller, "phi", None)
    if phi is not None and result.n_steps:
        metrics["reaching_time_s"] = result.reaching_time(phi)
    if result.theta_hat.shape[1] and result.n_steps:
        metrics["theta_hat_final"] = result.theta_hat[-1].tolist()
        metrics["theta_true"] = result.theta_true[-1].tolist()
        metrics["estimated"] = result.estimated_names
    metrics["completed"] = result.completed
    metrics["steps"] = result.n_steps
    metrics["wall_time_s"] = wall
    metrics["run_id"] = result.run_id  # shared with result.npz and scenario.json
    return metrics


def _summary_table(scenario: Scenario, result, metrics: dict) -> str:
    w = metrics.get("window") or {}
    state = "complete" if result.completed else f"PARTIAL ({result.info.get('reason', '')})"
    t_end = float(result.t[-1]) if result.n_steps else 0.0
    ctrl = scenario.controller["type"]
    if ctrl == "rasmc":
        ctrl += f" ({scenario.controller['form'].replace('_', ' ')})"
    lines = [
        f"Scenario {scenario.name!r}: {_robot_label(scenario)}, "
        f"{ctrl}, t = 0..{t_end:.3f} s, {result.n_steps} steps, {state}, "
        f"{metrics.get('wall_time_s', 0.0):.2f} s wall",
    ]
    if not w:
        return "\n".join(lines)
    win = w["window"]
    compare = scenario.outputs.get("compare_max_abs_error")
    if "window_fallback" in metrics:
        compare = None  # the numbers to compare with are for another window
        a, b = metrics["window_fallback"]
        lines.append(
            f"(outputs.metrics_window [{a:g}, {b:g}] s holds no sample of this run: the "
            "window is its last sixth)"
        )
    header = (
        f"{'joint':<22}{'max|e| ' + f'[{win[0]:.2f},{win[1]:.2f}]s':>22}{'rms e':>10}"
        f"{'final |e|':>11}{'max|tau|':>10}{'TV(tau)':>10}"
    )
    label = scenario.outputs.get("compare_label", "compare")
    if compare is not None:
        header += f"{label:>12}"
    lines.append(header)
    for i, name in enumerate(w["joints"]):
        row = (
            f"{name[:21]:<22}{w['max_abs_error'][i]:>22.4g}{w['rms_error'][i]:>10.3g}"
            f"{metrics['final_error'][i]:>11.3g}{metrics['max_abs_torque'][i]:>10.3g}"
            f"{metrics['chattering'][i]:>10.4g}"
        )
        if compare is not None and i < len(compare):
            row += f"{compare[i]:>12.4g}"
        lines.append(row)
    extra = []
    if "reaching_time_s" in metrics:
        extra.append(f"reaching time {metrics['reaching_time_s']:.3f} s")
    if metrics.get("saturated_samples"):
        extra.append(f"{metrics['saturated_samples']} saturated samples")
    if metrics.get("limit_violation_samples"):
        extra.append(f"{metrics['limit_violation_samples']} samples outside joint limits")
    if "theta_hat_final" in metrics:
        err = np.abs(np.subtract(metrics["theta_hat_final"], metrics["theta_true"]))
        extra.append(f"final |θ̂_E − θ_E|: max {err.max():.3g} over {err.size} parameter(s)")
    if extra:
        lines.append("; ".join(extra))
    return "\n".join(lines)


def _robot_label(scenario: Scenario) -> str:
    return str(scenario.robot.get("name") or Path(scenario.robot.get("path", "")).name)


def _write_outputs(run: ScenarioRun, figures: bool, overwrite: bool = False) -> None:
    if run.out is None:
        return
    # The folder is written as a whole (rasmc.results.ResultFolder): files go to a staging
    # sibling that then replaces run.out.
    run.result.save(run.out, overwrite=overwrite, extra=lambda d: _write_files(run, figures, d))


def _write_files(run: ScenarioRun, figures: bool, d: Path) -> None:
    from rasmc.results import to_jsonable

    (d / "metrics.json").write_text(json.dumps(to_jsonable(run.metrics), indent=2) + "\n")
    (d / "table.txt").write_text(run.table() + "\n")
    (d / "scenario.toml").write_text(run.scenario.to_toml(relative_to=d))
    if figures and run.result.n_steps > 1:
        import matplotlib

        if "matplotlib.pyplot" not in sys.modules:
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from rasmc import plots

        fig = plots.plot_result(run.result, d / "figure.png", title=f"{run.scenario.name}")
        plt.close(fig)
        for panel in plots.PANELS:
            ax = plots.plot_panel(run.result, panel)
            ax.figure.tight_layout()
            ax.figure.savefig(d / f"{panel}.png", dpi=110)
            plt.close(ax.figure)


def run_scenario(
    scenario: Scenario | str | os.PathLike | Mapping[str, Any],
    out: str | os.PathLike | None = None,
    *,
    progress: Callable[[float], None] | None = None,
    figures: bool | None = None,
    duration: float | None = None,
    overwrite: bool = False,
) -> ScenarioRun:
    """Build and run a scenario; with ``out``, write its result folder.

    The folder gets ``result.npz`` and ``scenario.json`` (from
    :meth:`~rasmc.results.SimulationResult.save`), ``metrics.json``, ``table.txt``,
    ``scenario.toml`` (the resolved scenario, runnable again) and, if figures are on,
    ``figure.png`` plus one PNG per panel of the paper's Figs. 2/3.

    Args:
        scenario: A :class:`Scenario`, or anything :func:`load_scenario` accepts.
        out: Output folder (created). ``None``: nothing is written.
        progress: Called with the fraction done (0..1), about every 1 % of the run.
        figures: Override ``outputs.figures``.
        duration: Override ``simulation.duration`` [s].
        overwrite: Replace an existing non-empty ``out`` as a whole (else refused, before
            the run starts).

    Returns:
        The :class:`ScenarioRun`.

    Raises:
        ScenarioError: the scenario is invalid.
        OutputExistsError: ``out`` is not empty and ``overwrite`` is false.
        OutputFolderError: ``out`` cannot be written (checked before the run).
        DivergenceError, SimulationInterrupted: the run stopped; ``.partial`` holds the
            result so far, already saved in ``out`` (with its metrics) when given.
    """
    from rasmc.results import check_output_folder

    scenario = load_scenario(scenario)
    if duration is not None:
        scenario = scenario.with_overrides({"simulation.duration": duration})
    objects = scenario.build()
    d = None if out is None else check_output_folder(out, overwrite)
    t0 = time.perf_counter()
    try:
        result = objects.simulate(progress=progress)
    except SimulationError as exc:
        partial = exc.partial
        if partial is not None and d is not None:
            metrics = _metrics(scenario, partial, objects.controller, time.perf_counter() - t0)
            _write_outputs(
                ScenarioRun(scenario, partial, metrics, d, metrics["wall_time_s"]),
                figures=False,
                overwrite=overwrite,
            )
        raise
    wall = time.perf_counter() - t0
    metrics = _metrics(scenario, result, objects.controller, wall)
    window = tuple(metrics["window"]["window"]) if metrics.get("window") else None
    health = result.health(window=window, steady="window_fallback" not in metrics)
    result.info["health"] = health.to_dict()  # written into scenario.json by the save
    metrics["health"] = health.to_dict()
    design = getattr(objects.controller, "design", None)
    if design is not None:
        metrics["design"] = design.to_dict()
    run = ScenarioRun(scenario, result, metrics, d, wall, health)
    _write_outputs(run, scenario.outputs["figures"] if figures is None else figures, overwrite)
    return run
