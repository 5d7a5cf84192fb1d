r"""Partitions that fit the use: which base parameters to estimate, which to bound.

The paper splits the parameters into ``θ_E`` (estimated on line) and ``θ_R`` (not estimated,
with a nominal value ``θ̂_R`` and a bound ``A`` with ``|θ̂_R − θ_R| ≤ A``; eqs. (3)–(5), (21)).
The helpers here build such a :class:`~rasmc.parameters.Partition` of the *base*
(identifiable) parameter set of any URDF:

- :func:`estimate_links` — estimate every base parameter that involves chosen links (e.g.
  "the last link, which carries the payload"), bound all the others;
- :func:`default_partition` — estimate all the base inertial parameters (armature included),
  bound the friction.

**How the split is made, and why it is valid.** Each base parameter is a fixed linear
combination of full parameters, ``θ_b = T θ_full`` (:func:`~rasmc.parameters.base_parameters`).
A base parameter is *estimated* when its combination involves a column of a chosen link (or
one of ``extra_estimated``); otherwise it is *robust*. Every base parameter lands in exactly
one group, and ``Y_b θ_b = Y θ_full`` holds for every robot with the nominal robot's
kinematics, whatever its inertias and friction, so ``Y_E θ_E + Y_R θ_R`` is the plant's exact
torque. A robust base parameter does not depend on the chosen links at all: if the plant
differs from the nominal model only in the chosen links (say a payload attached to them),
every robust *inertial* parameter of the plant equals its nominal value exactly.

**Bounds.** For a robust parameter with nominal value ``θ̂_R,j`` (from the nominal robot),

    ``A_j = relative_uncertainty · |θ̂_R,j| + floor_j``,

with ``floor_j = absolute_floor`` for inertial parameters (in the parameter's own SI unit:
kg, kg·m or kg·m², mixed in a base combination), ``viscous_bound`` [N·m·s/rad] for viscous
and ``coulomb_bound`` [N·m] for Coulomb friction. These bounds are the *user's statement*
of how wrong the nominal model may be: the code cannot know the plant, and the paper's
guarantee holds only if the statement is true. In a simulation it can be checked with
:meth:`Partition.bounds_hold` against the plant (the simulator knows it, the controller
does not).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rasmc.exceptions import ConfigurationError, ParameterError, UnknownParameterError
from rasmc.parameters import Parameterization, Partition, base_parameters
from rasmc.regressor import INERTIAL_FIELDS, Regressor
from rasmc.robot import Robot

__all__ = [
    "FRICTION_MODES",
    "default_partition",
    "describe_partition",
    "estimate_links",
    "link_columns",
    "nominal_estimate",
    "resolve_links",
]

#: Accepted values of the ``friction`` argument.
FRICTION_MODES = ("robust", "estimated")

#: Default absolute floor of the bound of a robust inertial base parameter (SI units).
DEFAULT_ABSOLUTE_FLOOR = 1e-3
#: Default floor of the bound of a robust viscous-friction parameter [N·m·s/rad].
DEFAULT_VISCOUS_BOUND = 0.5
#: Default floor of the bound of a robust Coulomb-friction parameter [N·m].
DEFAULT_COULOMB_BOUND = 1.0

_COEFF_TOL = 1e-12


def _regressor_of(obj) -> tuple[Regressor, Parameterization | None]:
    if isinstance(obj, Parameterization):
        return obj.regressor, obj
    if isinstance(obj, Regressor):
        return obj, None
    if isinstance(obj, Robot):
        return Regressor(obj), None
    raise ConfigurationError(
        "Give a rasmc.Robot, a rasmc.regressor.Regressor or a base Parameterization; got "
        f"{type(obj).__name__}."
    )


def _base_of(
    regressor: Regressor, par: Parameterization | None
) -> tuple[Parameterization, np.ndarray]:
    if par is None:
        par = base_parameters(regressor)
    T = par.from_full
    if T is None:
        raise ParameterError(
            f"The {par.kind} parameterisation has no exact map from the full parameters; "
            "these helpers classify base parameters by that map. Pass a Robot, a Regressor "
            "or the result of base_parameters()."
        )
    return par, np.asarray(T, float)


def resolve_links(robot: Robot, links) -> list[str]:
    """Regressor link names of ``links``.

    Each item may be a link name (``"wrist_3_link"``), the name of the joint that carries it
    (``"wrist_3_joint"``), an integer index into :attr:`Robot.link_names` (``-1``: the last
    link), or a :class:`~rasmc.payload.Payload` (the link carrying its frame). A single item
    may be given without a list.

    Raises:
        UnknownParameterError: a name is neither a link nor a joint (lists the links).
    """
    from rasmc.payload import Payload, payload_link

    if isinstance(links, (str, int, Payload)):
        links = [links]
    bodies = [robot.body_name(j) for j in range(1, robot.model.njoints)]
    out: list[str] = []
    for item in links:
        if isinstance(item, Payload):
            name = payload_link(robot, item)
        elif isinstance(item, (int, np.integer)) and not isinstance(item, bool):
            try:
                name = robot.link_names[int(item)]
            except IndexError:
                raise ConfigurationError(
                    f"Link index {item} is out of range: {robot.name!r} has "
                    f"{len(robot.link_names)} moving links {robot.link_names}."
                ) from None
        elif item in bodies:
            name = item
        elif isinstance(item, str) and robot.model.existJointName(item):
            name = robot.body_name(robot.model.getJointId(item))
        else:
            raise UnknownParameterError(str(item), bodies)
        if name not in out:
            out.append(name)
    return out


def link_columns(regressor: Regressor, links: Sequence[str]) -> np.ndarray:
    """Indices of the full regressor's 10 inertial columns of each link in ``links``."""
    cols = [regressor.index(f"{lk}.{f}") for lk in links for f in INERTIAL_FIELDS]
    return np.array(cols, int)


def _friction_columns(regressor: Regressor) -> tuple[np.ndarray, np.ndarray]:
    dofs = regressor.robot.dof_names
    visc = np.array([regressor.index(f"{d}.viscous") for d in dofs], int)
    coul = np.array([regressor.index(f"{d}.coulomb") for d in dofs], int)
    return visc, coul


def _nonneg(x, what: str) -> float:
    x = float(x)
    if not (np.isfinite(x) and x >= 0):
        raise ConfigurationError(f"{what} must be finite and >= 0; got {x}.")
    return x


def estimate_links(
    regressor_or_robot,
    links,
    *,
    relative_uncertainty: float = 0.3,
    absolute_floor: float = DEFAULT_ABSOLUTE_FLOOR,
    friction: str = "robust",
    viscous_bound: float = DEFAULT_VISCOUS_BOUND,
    coulomb_bound: float = DEFAULT_COULOMB_BOUND,
    extra_estimated: Sequence[str] = (),
    nominal: Robot | None = None,
) -> Partition:
    """Estimate the base parameters that involve ``links``; bound all the others.

    Args:
        regressor_or_robot: The nominal :class:`~rasmc.Robot`, its
            :class:`~rasmc.regressor.Regressor`, or a base parameterisation from
            :func:`~rasmc.parameters.base_parameters` (reused, as computing it costs a QR).
        links: The links whose parameters are unknown: names, joint names, indices or a
            :class:`~rasmc.payload.Payload` (see :func:`resolve_links`).
        relative_uncertainty: ``r`` in ``A_j = r |θ̂_R,j| + floor_j`` (≥ 0).
        absolute_floor: Floor of the bound of a robust inertial parameter (SI units, ≥ 0).
        friction: ``"robust"`` (bounded, nominal from the robot's URDF friction) or
            ``"estimated"``.
        viscous_bound: Floor of the bound of a robust viscous parameter [N·m·s/rad].
        coulomb_bound: Floor of the bound of a robust Coulomb parameter [N·m].
        extra_estimated: Full parameter names (e.g. ``"elbow_joint.armature"``): every base
            parameter that involves one of them is estimated too.
        nominal: The robot whose values give ``θ̂_R`` (default: the regressor's robot).

    Returns:
        The partition of the base parameters. Estimated parameters keep the base set's
        order; :func:`nominal_estimate` gives their nominal values for ``θ̂_E(0)``.

    Raises:
        UnknownParameterError: a link or parameter name does not exist.
        ConfigurationError: a bound or ``friction`` is out of range.
    """
    if friction not in FRICTION_MODES:
        raise ConfigurationError(f"friction must be one of {FRICTION_MODES}; got {friction!r}.")
    rel = _nonneg(relative_uncertainty, "relative_uncertainty")
    floor = _nonneg(absolute_floor, "absolute_floor")
    vb = _nonneg(viscous_bound, "viscous_bound")
    cb = _nonneg(coulomb_bound, "coulomb_bound")
    regressor, par = _regressor_of(regressor_or_robot)
    par, T = _base_of(regressor, par)
    robot = regressor.robot
    chosen = list(link_columns(regressor, resolve_links(robot, links)))
    chosen += [regressor.index(n) for n in extra_estimated]
    visc, coul = _friction_columns(regressor)
    if friction == "estimated":
        chosen += list(visc) + list(coul)
    involved = np.abs(T) > _COEFF_TOL
    est_mask = (
        involved[:, np.array(chosen, int)].any(axis=1) if chosen else np.zeros(par.size, bool)
    )
    values = par.values(nominal if nominal is not None else robot)
    estimated = [n for n, e in zip(par.names, est_mask, strict=True) if e]
    robust_idx = np.flatnonzero(~est_mask)
    robust = [par.names[i] for i in robust_idx]
    is_visc = involved[:, visc].any(axis=1)
    is_coul = involved[:, coul].any(axis=1)
    floors = np.where(is_visc, vb, np.where(is_coul, cb, floor))[robust_idx]
    nominal_R = values[robust_idx]
    bound = rel * np.abs(nominal_R) + floors
    return Partition(par, estimated, robust, robust_nominal=nominal_R, robust_bound=bound)


def default_partition(
    regressor_or_robot,
    *,
    relative_uncertainty: float = 0.3,
    friction: str = "robust",
    viscous_bound: float = DEFAULT_VISCOUS_BOUND,
    coulomb_bound: float = DEFAULT_COULOMB_BOUND,
    nominal: Robot | None = None,
) -> Partition:
    """A partition for any URDF: estimate all base inertial parameters, bound the friction.

    Every base parameter that involves a link's inertia or a joint's armature is estimated;
    viscous and Coulomb friction are robust with nominal values from the URDF
    ``<dynamics>`` and bounds ``relative_uncertainty·|nominal| + viscous_bound`` [N·m·s/rad]
    and ``relative_uncertainty·|nominal| + coulomb_bound`` [N·m] (or estimated too, with
    ``friction="estimated"``). The bounds are a statement about the real friction that
    the user must make; the defaults (0.5 N·m·s/rad, 1 N·m) suit arms of the UR5/Panda size.
    """
    regressor, par = _regressor_of(regressor_or_robot)
    robot = regressor.robot
    armature = [f"{d}.armature" for d in robot.dof_names]
    return estimate_links(
        par if par is not None else regressor,
        [robot.body_name(j) for j in range(1, robot.model.njoints)],
        relative_uncertainty=relative_uncertainty,
        friction=friction,
        viscous_bound=viscous_bound,
        coulomb_bound=coulomb_bound,
        extra_estimated=armature,
        nominal=nominal,
    )


def nominal_estimate(partition: Partition, robot: Robot | None = None) -> np.ndarray:
    """``θ_E`` of ``robot`` (default: the nominal robot), e.g. as the initial ``θ̂_E(0)``."""
    robot = partition.parameterization.regressor.robot if robot is None else robot
    theta_E, _ = partition.true_values(robot, check=False)
    return theta_E


def describe_partition(partition: Partition) -> list[dict]:
    """One row per parameter: name, group, expression, and for robust ones ``θ̂_R`` and ``A``."""
    par = partition.parameterization
    rows = [
        {"name": n, "group": "estimated", "expression": par.expressions[par.index(n)]}
        for n in partition.estimated
    ]
    for n, nom, a in zip(
        partition.robust, partition.robust_nominal, partition.robust_bound, strict=True
    ):
        rows.append(
            {
                "name": n,
                "group": "robust",
                "expression": par.expressions[par.index(n)],
                "nominal": float(nom),
                "bound": float(a),
            }
        )
    return rows
