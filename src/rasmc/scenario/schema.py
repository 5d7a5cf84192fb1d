"""The scenario schema: one pydantic model per section, and errors in the project's form.

Every model is strict (``"6"`` is not a number, ``true`` is not 1) and forbids unknown keys.
:func:`validate` turns the first pydantic error into a
:class:`~rasmc.exceptions.ScenarioError` that starts with the key's path and says what is
allowed and what was given, e.g. ``controller.gamma: must be a positive number or a list of
positive numbers, got -1``. ``rasmc schema`` prints :func:`json_schema`.
"""

from __future__ import annotations

import difflib
import functools
import math
import operator
import typing
from collections.abc import Mapping
from types import MappingProxyType
from typing import Annotated, Any, ClassVar, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    WrapValidator,
    create_model,
    model_validator,
)
from pydantic_core import PydanticCustomError

from rasmc._names import INTEGRATORS
from rasmc.exceptions import ScenarioError

__all__ = ["ScenarioModel", "json_schema", "show", "validate"]

_HERE = "\0"  # replaced by "[<the table's path>]" when the error is reported
_TAG = "\1"  # replaced by the table's type or kind


def show(value: Any) -> str:
    """A value as it would be written in TOML (for error messages)."""
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {show(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(show(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, str) else str(value)


def _freeze(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return MappingProxyType({k: _freeze(v) for k, v in obj.items()})
    return tuple(_freeze(v) for v in obj) if isinstance(obj, (list, tuple)) else obj


def _thaw(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {k: _thaw(v) for k, v in obj.items()}
    return [_thaw(v) for v in obj] if isinstance(obj, (list, tuple)) else obj


def _err(msg: str, at: str = "") -> PydanticCustomError:
    """An error whose message is final; ``at`` extends the key path (``".phi"``, ``"[0]"``)."""
    return PydanticCustomError("rasmc", "{msg}", {"msg": msg, "at": at})


def _rule(text: str) -> WrapValidator:
    """Report any failure of the wrapped type as ``must be <text>, got <value>``."""

    def check(value: Any, handler: Any) -> Any:
        try:
            return handler(value)
        except ValidationError:
            raise _err(f"must be {text}, got {show(value)}") from None

    return WrapValidator(check)


def _choice(*values: str) -> Any:
    return Annotated[Literal[values], _rule("one of " + ", ".join(map(repr, values)))]


def _need(ok: bool) -> None:
    if not ok:
        raise ValueError("out of range")


def _one_list(value: Any) -> Any:
    return [value] if isinstance(value, (str, Mapping)) else value


_F = Annotated[float, Field(allow_inf_nan=False)]
_P = Annotated[float, Field(gt=0, allow_inf_nan=False)]
_N = Annotated[float, Field(ge=0, allow_inf_nan=False)]
_L = Field(min_length=1)
Num = Annotated[_F, _rule("a number")]
Pos = Annotated[_P, _rule("a positive number")]
NonNeg = Annotated[_N, _rule("a non-negative number")]
Int0 = Annotated[int, Field(ge=0), _rule("an integer >= 0")]
Int1 = Annotated[int, Field(ge=1), _rule("an integer >= 1")]
Bool = Annotated[bool, _rule("true or false")]
Str = Annotated[str, _rule("a string")]
Vec = Annotated[_F | Annotated[list[_F], _L], _rule("a number or a list of numbers")]
PosVec = Annotated[
    _P | Annotated[list[_P], _L], _rule("a positive number or a list of positive numbers")
]
NonNegVec = Annotated[
    _N | Annotated[list[_N], _L],
    _rule("a non-negative number or a list of non-negative numbers"),
]
List = Annotated[list[_F], _L, _rule("a list of numbers")]
NonNegList = Annotated[list[_N], _L, _rule("a list of non-negative numbers")]
Names = Annotated[
    list[Annotated[str, Field(min_length=1)]], BeforeValidator(_one_list), _rule("a list of names")
]
Values = Annotated[  # θ̂ values: "nominal", one per parameter, or name = value
    Literal["nominal"] | Annotated[list[_F], _L] | dict[str, _F],
    _rule('"nominal", a list of numbers or a table name = value'),
]


def _tree(value: Any, handler: Any) -> Any:
    """A number or a nested list of numbers; a bad element is named by its index."""

    def walk(x: Any, at: str) -> None:
        if isinstance(x, list) and x:
            for i, v in enumerate(x):
                walk(v, f"{at}[{i}]")
        elif isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            raise _err(f"must be a number, got {show(x)}", at)

    walk(value, "")
    return handler(value)


Tree = Annotated[_F | list[_F | list[_F]], WrapValidator(_tree)]


class Table(BaseModel):
    """A TOML table: strict, closed (unknown keys are refused with close matches)."""

    model_config = ConfigDict(strict=True, extra="forbid", frozen=True)
    where: ClassVar[str] = ""  # how messages name this table (default "[<path>]")

    @model_validator(mode="before")
    @classmethod
    def _keys(cls, data: Any) -> Any:
        if not isinstance(data, Mapping):
            raise _err(f"must be a table {_HERE}, got {show(data)}")
        allowed = sorted(cls.model_fields)
        for key in data:
            if key not in allowed:
                close = difflib.get_close_matches(str(key), allowed, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                where = cls.where or _HERE
                msg = f"unknown key{hint}; valid keys in {where}: {', '.join(allowed)}"
                raise _err(msg, f".{key}")
        return data


def _union(key: str, default: str | None, *models: type[Table]) -> Any:
    """A union chosen by the value of ``key`` (``default`` when the table leaves it out)."""

    def tag(v: Any) -> str | None:
        if isinstance(v, BaseModel):
            return f"={key}={getattr(v, key, None) or ''}"
        return f"={key}={v.get(key, default or '')}" if isinstance(v, Mapping) else None

    tags = [typing.get_args(m.model_fields[key].annotation)[0] or "" for m in models]
    members = [Annotated[m, Tag(f"={key}={t}")] for m, t in zip(models, tags, strict=True)]
    return Annotated[functools.reduce(operator.or_, members), Discriminator(tag)]


# ------------------------------------------------------------------------ [robot]
class Robot(Table):
    """The controller's nominal model: exactly one of ``name`` / ``path``."""

    name: Str | None = Field(None, description="a project robot or example-robot-data name")
    path: Str | None = Field(None, description="a URDF file, relative to the scenario file")
    locked_joints: Names = Field([], description="joints held at the reference posture")
    fix_base: Bool = Field(False, description="lock a floating root joint")

    @model_validator(mode="after")
    def _one(self) -> Robot:
        given = [k for k in ("name", "path") if getattr(self, k) is not None]
        if len(given) != 1:
            raise _err(
                "give exactly one of robot.name (a project or example-robot-data robot) "
                f"and robot.path (a URDF file); got {given or 'neither'}"
            )
        return self


# ------------------------------------------------------------------------ [plant]
class Noise(Table):
    """Measurement noise: standard deviations [rad], [rad/s]."""

    q: NonNeg = 0.0
    v: NonNeg = 0.0
    seed: Int0 = 0


class Payload(Table):
    """An unknown load rigidly attached to a frame (default: the end effector)."""

    mass: Pos = Field(description="[kg]")
    com: Annotated[list[_F], Field(min_length=3, max_length=3), _rule("a list of 3 numbers")] = (
        Field([0.0, 0.0, 0.0], description="centre of mass in the frame [m]")
    )
    inertia: Annotated[
        list[_F],
        AfterValidator(lambda x: _need(len(x) in (3, 6)) or x),
        _rule("a list of 3 or 6 numbers"),
    ] = Field([0.0, 0.0, 0.0], description="about the CoM [kg·m²]: 3 (diagonal) or 6 numbers")
    frame: Str | None = None
    pick_up_time: NonNeg = Field(0.0, description="[s]: carried from then on")
    drop_time: NonNeg | None = Field(None, description="[s]: released then")

    @model_validator(mode="after")
    def _times(self) -> Payload:
        if self.drop_time is not None and self.drop_time <= self.pick_up_time:
            msg = f"must be later than plant.payload.pick_up_time = {self.pick_up_time}"
            raise _err(f"{msg}, got {show(self.drop_time)}", ".drop_time")
        return self


def _kinds(key: str, what: str, **kinds: dict[str, Any]) -> Any:
    """One closed table per kind, chosen by ``key``; a field is ``T`` (required) or ``(T, d)``."""
    models = []
    for kind, fields in kinds.items():
        spec = {
            k: (v[0] if v[1] is not None else v[0] | None, v[1])
            if isinstance(v, tuple)
            else (v, ...)
            for k, v in fields.items()
        }
        name = f"{what.split()[1]}_{kind}"
        model = create_model(name, __base__=Table, **{key: (Literal[kind], ...)}, **spec)
        model.where = f"{what} \1"
        models.append(model)
    return _union(key, None, *models)


Disturbance = _kinds(
    "type",
    "a disturbance of type",
    zero={},
    constant={"value": Vec, "t_start": (NonNeg, None)},
    sinusoidal={
        "amplitude": Vec,
        "omega": (PosVec, Field(description="[rad/s]")),
        "phase": (Vec, None),
    },
    viscous={"zeta": (Vec, Field(description="[N·m·s/rad]")), "t_start": (NonNeg, None)},
    multisine={
        "amplitude": NonNegVec,
        **dict.fromkeys(("f_min", "f_max"), (Pos, None)),
        "n_tones": (Int1, None),
        "seed": (Int0, None),
    },
)


class Plant(Table):
    """The true system (the controller never sees it)."""

    saturate: Bool = Field(True, description="clip torques at the URDF effort limits")
    viscous: NonNegVec | None = Field(None, description="true viscous friction [N·m·s/rad]")
    coulomb: NonNegVec | None = Field(None, description="true Coulomb friction [N·m]")
    coulomb_smoothing: NonNeg = Field(0.0, description="[rad/s]: ξ tanh(q̇/ε) (0: ξ sgn(q̇))")
    noise: Noise = Noise()
    payload: Payload | None = None
    disturbance: Annotated[list[Disturbance], BeforeValidator(_one_list)] = Field(
        [], description="input disturbances d(t, q, q̇), summed"
    )


# -------------------------------------------------------------------- [reference]
_POSTURE = (  # q, q0/q1 or the waypoints are offsets from this posture
    _choice("mid_range", "reference"),
    Field(None, description="positions are offsets from the mid-range or reference posture"),
)
Reference = _kinds(
    "kind",
    "a reference of kind",
    constant={
        "q": (Tree, Field(None, description="default: the robot's reference posture")),
        "posture": _POSTURE,
    },
    quintic={**dict.fromkeys(("q0", "q1", "t0", "t1"), Tree), "posture": _POSTURE},
    minimum_jerk={**dict.fromkeys(("waypoints", "times"), Tree), "posture": _POSTURE},
    sinusoid={
        **dict.fromkeys(("offset", "amplitude", "frequency_hz"), Tree),
        "phase": (Tree, None),
    },
    fourier_series=dict.fromkeys(("offset", "a", "b", "base_frequency_hz"), Tree),
    exciting={  # FourierSeries.exciting: a random exciting motion inside the limits
        **dict.fromkeys(
            ("lower", "upper", "velocity", "acceleration", "base_frequency_hz", "margin", "center"),
            (Tree, None),
        ),
        **dict.fromkeys(("harmonics", "samples"), (Int1, None)),
        "seed": (Int0, None),
    },
)


# ------------------------------------------------------------------- [controller]
CoriolisBound = _kinds(  # f_ij of eq. (21)
    "type",
    "a Coriolis bound of type",
    nominal=dict.fromkeys(("margin", "floor"), (NonNeg, None)),
    paper_two_link={"eta_bar": (NonNeg, None)},
    zero={},
)


class Segment(Table):
    """A segment of the disturbance bound (d¹, d², d³) of eq. (9), from ``t_start`` on."""

    where: ClassVar[str] = "a disturbance-bound segment"
    t_start: NonNeg = 0.0
    d1: NonNegVec = 0.0
    d2: NonNegVec = 0.0
    d3: NonNegVec = 0.0


Gamma = Annotated[
    _P | Annotated[list[_P], _L] | Annotated[list[Annotated[list[_F], _L]], _L],
    _rule("a positive number or a list of positive numbers (or an L×L SPD matrix)"),
]


_GAINS = {"c": 3.0, "gamma": 0.05, "delta": 2.0}  # the defaults once any gain is given


class Rasmc(Table):
    """The paper's robust adaptive sliding-mode controller (eqs. 10, 12, 21-25).

    With the boundary layer and none of ``c``, ``gamma``, ``delta``, ``phi`` given, every
    gain is designed from the nominal model (:func:`rasmc.design.design`).
    """

    where: ClassVar[str] = "[controller] of type \1"
    type: Literal["rasmc"] = "rasmc"
    form: _choice("boundary_layer", "sign") = "boundary_layer"
    c: PosVec | None = Field(None, description="C_s > 0 [1/s] (eq. 8); default 3 if any gain")
    gamma: Gamma | None = Field(None, description="Γ (eq. 12): a number, L numbers, an L×L matrix")
    delta: PosVec | None = Field(None, description="δ > 0 [N·m] (eq. 21); default 2 if any gain")
    phi: PosVec | None = Field(None, description="boundary layer φ > 0 [rad/s] (eq. 23)")
    precision: Pos | None = Field(None, description="designed gains: target |e_i| [rad]")
    check_gains: Bool | None = Field(
        None, description="given gains: true refuses those beyond the sampled limits"
    )
    theta_hat_E0: Values = "nominal"
    adapt: Bool = Field(True, description="false freezes θ̂_E")
    coriolis_bound: CoriolisBound | None = None
    disturbance_bound: Annotated[list[Segment], BeforeValidator(_one_list)] = []

    @model_validator(mode="before")
    @classmethod
    def _given_gains(cls, d: Any) -> Any:
        if not isinstance(d, Mapping):
            return d
        given = any(k in d for k in ("c", "gamma", "delta", "phi"))
        return _GAINS | dict(d) if given or d.get("form") == "sign" else d

    @model_validator(mode="after")
    def _check(self) -> Rasmc:
        if isinstance(self.gamma, list) and isinstance(self.gamma[0], list):
            if any(len(r) != len(self.gamma) for r in self.gamma):
                raise _err(f"must be a square matrix of numbers, got {show(self.gamma)}", ".gamma")
        if self.form == "boundary_layer" and self.phi is None and self.c is not None:
            raise _err(
                "is required when controller.form = 'boundary_layer' and gains are given (the "
                "layer thickness φ > 0 [rad/s]); leave out c, gamma and delta too for designed "
                "gains, or use form = 'sign' for the discontinuous law",
                ".phi",
            )
        if self.form == "sign" and self.phi is not None:
            raise _err(
                "must not be given when controller.form = 'sign'; remove it, or set "
                "form = 'boundary_layer'",
                ".phi",
            )
        last = -math.inf
        for i, seg in enumerate(self.disturbance_bound):
            if seg.t_start <= last:
                msg = f"must be later than the previous segment's t_start = {last}"
                raise _err(f"{msg}, got {seg.t_start}", f".disturbance_bound[{i}].t_start")
            last = seg.t_start
        return self


class ComputedTorque(Table):
    """Computed torque on the nominal model or on the adaptive controller's estimates."""

    where: ClassVar[str] = "[controller] of type \1"
    type: Literal["computed_torque"]
    kp: PosVec = Field(9.0, description="[1/s²]")
    kd: PosVec = Field(6.0, description="[1/s]")
    include_friction: Bool = True
    model: _choice("nominal", "estimates") = "nominal"
    theta_hat_E0: Values = "nominal"


# -------------------------------------------------------------------- [partition]
class Explicit(Table):
    """Estimated / robust parameters named one by one (or by shell patterns)."""

    helper: Literal[None] = Field(None, exclude=True)
    parameterization: _choice("base", "full", "paper_two_link") = "base"
    r1: Pos | None = Field(None, description="paper_two_link only [m]")
    estimated: Annotated[Literal["all"] | Names, _rule('"all" or a list of names')] = "all"
    robust: Names | None = Field(None, description="default: every parameter not estimated")
    robust_nominal: Values = "nominal"
    robust_bound: Annotated[
        _N | Annotated[list[_N], _L] | dict[str, _N],
        _rule("a non-negative number, a list of them or a table name = value"),
    ] = 0.0

    @model_validator(mode="after")
    def _r1(self) -> Explicit:
        if self.r1 is not None and self.parameterization != "paper_two_link":
            raise _err("is only used with parameterization = 'paper_two_link'", ".r1")
        return self


class _Helper(Table):
    where: ClassVar[str] = "[partition] with helper = \1"
    parameterization: _choice("base") = "base"
    relative_uncertainty: NonNeg | None = None
    friction: _choice("robust", "estimated") | None = None
    viscous_bound: NonNeg | None = None
    coulomb_bound: NonNeg | None = None


class DefaultHelper(_Helper):
    helper: Literal["default"]


class EstimateLinks(_Helper):
    helper: Literal["estimate_links"]
    links: Annotated[
        list[Annotated[str, Field(min_length=1)] | int],
        BeforeValidator(lambda v: [v] if isinstance(v, (str, int)) else v),
        _L,
        _rule(
            '"payload" (the link carrying plant.payload), or a list of link names, '
            "joint names or link indices (-1: the last link)"
        ),
    ]
    absolute_floor: NonNeg | None = None
    extra_estimated: Names | None = None


# ---------------------------------------------------------- [simulation], [outputs]
class Simulation(Table):
    """Length, sampling and integration of the run; the initial state."""

    duration: Pos = Field(6.0, description="[s]")
    control_period: Pos = Field(1e-3, description="[s]")
    substeps: Annotated[
        Literal["auto"] | Annotated[int, Field(ge=1)], _rule('an integer >= 1 or "auto"')
    ] = Field("auto", description='plant steps per control period; "auto": from the plant')
    integrator: _choice(*INTEGRATORS) = "auto"
    q0: List | None = Field(None, description="joint coordinates [rad]")
    q0_deg: List | None = Field(None, description="joint coordinates [deg]")
    v0: List | None = Field(None, description="[rad/s]; default: the reference at t = 0")
    max_velocity: Pos | None = Field(None, description="[rad/s]: faster means divergence")

    @model_validator(mode="after")
    def _q0(self) -> Simulation:
        if self.q0 is not None and self.q0_deg is not None:
            raise _err("give either q0 [rad] or q0_deg [deg], not both", ".q0_deg")
        return self


_WINDOW = "a list [t_start, t_end] of two non-negative numbers with t_start < t_end"


class Outputs(Table):
    """What the result folder gets besides result.npz and scenario.json."""

    figures: Bool = Field(True, description="write figure.png and one PNG per panel")
    metrics_window: (
        Annotated[
            list[_N],
            Field(min_length=2, max_length=2),
            AfterValidator(lambda w: _need(w[0] < w[1]) or w),
            _rule(_WINDOW),
        ]
        | None
    ) = Field(None, description="[s]; default: the last sixth of the run")
    compare_label: Str = "compare"
    compare_max_abs_error: NonNegList | None = Field(
        None, description="[rad]: printed next to the window's max |e_i|"
    )


class ScenarioModel(Table):
    """A whole scenario file (``extends`` is resolved before validation)."""

    where: ClassVar[str] = "the top level"
    name: Str = "scenario"
    description: Str = ""
    extends: Str | None = Field(None, exclude=True, description="a preset or a file")
    robot: Robot
    plant: Plant = Plant()
    reference: Reference
    controller: _union("type", "rasmc", Rasmc, ComputedTorque) = Field({}, validate_default=True)
    partition: _union("helper", None, Explicit, DefaultHelper, EstimateLinks) = Explicit()
    simulation: Simulation = Simulation()
    outputs: Outputs = Outputs()


def _path(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif not str(part).startswith("="):  # a union's tag
            out += f".{part}"
    return out.lstrip(".")


def validate(data: Mapping[str, Any]) -> dict:
    """Check a (merged) scenario mapping; return it with every default filled in.

    Raises:
        ScenarioError: for the first problem, naming the key's path.
    """
    try:
        model = ScenarioModel.model_validate(data)
    except ValidationError as exc:
        e = exc.errors(include_url=False)[0]
        path, ctx = _path(e["loc"]), e.get("ctx") or {}
        if e["type"] == "rasmc":
            table, path = path, (path + ctx["at"]).lstrip(".")
            table = table if ctx["at"].startswith(".") else path
            msg = ctx["msg"].replace(_HERE, f"[{table}]" if table else "the top level")
        elif e["type"] == "missing":
            msg = "is required"
        elif e["type"] == "union_tag_invalid":
            key, given = ctx["tag"][1:].split("=", 1)
            expected = [t.strip("'").split("=")[-1] for t in ctx["expected_tags"].split(", ")]
            path += f".{key}" if path else key
            msg = "must be one of " + ", ".join(repr(t) for t in expected if t)
            msg = f"{msg}, got {given!r}" if given else "is required"
        elif e["type"] == "union_tag_not_found":
            msg = f"must be a table [{path}], got {show(e['input'])}"
        else:  # pragma: no cover - every field carries a rule
            msg = e["msg"]
        msg = msg.replace(_TAG, repr(_tag_of(e["loc"])))
        raise ScenarioError(path, msg) from None
    return model.model_dump(exclude_none=True)


def _tag_of(loc: tuple) -> str:
    tags = [str(p).split("=")[-1] for p in loc if str(p).startswith("=")]
    return tags[-1] if tags else ""


def json_schema() -> dict:
    """The JSON Schema of scenario files (for editors and validators)."""
    schema = ScenarioModel.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "rasmc scenario"
    # A file that extends another may leave out what the other gives.
    schema["if"] = {"not": {"required": ["extends"]}}
    schema["then"] = {"required": schema.pop("required")}
    return schema
