"""Turn a checked :class:`~rasmc.scenario.Scenario` into the library's objects.

What the schema cannot check needs the robot: vector sizes (``nv``), parameter, joint and
frame names. Every error here is a :class:`~rasmc.exceptions.ScenarioError` naming the key.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np

from rasmc.exceptions import RasmcError, ScenarioError
from rasmc.scenario.schema import _thaw, show

if TYPE_CHECKING:
    from rasmc.scenario.load import Scenario

__all__ = ["ScenarioObjects", "build"]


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

        args = {"scenario": self.scenario.to_dict(), **self.simulate_kwargs, **kwargs}
        return simulate(self.controller, self.plant, self.reference, **args)


def _sized(path: str, x: Any, n: int, noun: str = "number", scalar: bool = True) -> np.ndarray:
    """A checked number or list as ``n`` values (a list must have ``n``)."""
    x = _thaw(x)
    if isinstance(x, list) and len(x) != n:
        article = "an" if noun[0] in "aeiou" else "a"
        rule = f"{article} {noun} or a list of {n} {noun}s" if scalar else f"a list of {n} {noun}s"
        raise ScenarioError(path, f"must be {rule}, got {show(x)}")
    return np.broadcast_to(np.asarray(x, float), (n,)).copy()


def _select(path: str, patterns: Any, names: list[str]) -> list[str]:
    """Parameter names matching ``"all"`` or a list of shell patterns, in order."""
    if patterns == "all":
        return list(names)
    out: list[str] = []
    for i, pattern in enumerate(patterns):
        hits = [n for n in names if fnmatch.fnmatchcase(n, pattern)]
        if not hits:
            shown = ", ".join(names[:40]) + (" ..." if len(names) > 40 else "")
            msg = f"no parameter matches {pattern!r}; the parameters are: {shown}"
            raise ScenarioError(f"{path}[{i}]", msg)
        out += [n for n in hits if n not in out]
    return out


def _per_name(
    path: str, values: Any, names: list[str], noun: str, what: str, alt: str = ""
) -> list[float]:
    """One value per name, from a number, a list or a name = value table."""
    values = _thaw(values)
    if isinstance(values, (int, float)):
        return [float(values)] * len(names)
    if isinstance(values, dict):
        unknown = [k for k in values if k not in names]
        if unknown:
            msg = f"is not {what} parameter; the {what.split()[-1]} parameters are: "
            raise ScenarioError(f"{path}.{unknown[0]}", msg + ", ".join(names))
        missing = [n for n in names if n not in values]
        if missing:
            raise ScenarioError(path, f"gives no value for {', '.join(missing)}")
        return [float(values[n]) for n in names]
    if len(values) != len(names):
        listed = ", ".join(names[:12]) + (" ..." if len(names) > 12 else "")
        msg = f"must be {alt}a list of {len(names)} {noun}s (one per {what.split()[-1]} parameter:"
        raise ScenarioError(path, f"{msg} {listed}), got {show(values)}")
    return [float(v) for v in values]


def _robot(sc: Scenario):
    from rasmc.robot import Robot, example_robot_names
    from rasmc.robots import project_robot_names, robot_path

    r = sc.robot
    kwargs = {"locked_joints": tuple(r["locked_joints"]), "fix_base": r["fix_base"]}
    key = "robot.path" if "path" in r else "robot.name"
    try:
        if "path" in r:
            return Robot.from_urdf(Path(sc.base_dir) / r["path"], **kwargs)
        if r["name"] in project_robot_names():
            return Robot.from_urdf(robot_path(r["name"]), **kwargs)
        if r["name"] in example_robot_names():
            return Robot.from_example_robot_data(r["name"], **kwargs)
        names = ", ".join([*project_robot_names(), *example_robot_names()])
        msg = f"no robot named {r['name']!r} (for a URDF file use robot.path); robots: {names}"
        raise ScenarioError(key, msg)
    except ScenarioError:
        raise
    except RasmcError as exc:
        key = "robot.locked_joints" if type(exc).__name__ == "UnknownJointError" else key
        raise ScenarioError(key, str(exc)) from None


def _payload(robot, pay: Mapping):
    from rasmc.payload import Payload, payload_joint

    inertia = list(pay["inertia"])
    if len(inertia) == 3:
        I3 = np.diag(inertia)
    else:
        ixx, ixy, iyy, ixz, iyz, izz = inertia
        I3 = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    frame = pay.get("frame") or robot.end_effector_frame()
    try:
        payload = Payload(pay["mass"], np.asarray(pay["com"], float), I3, frame)
    except RasmcError as exc:
        raise ScenarioError("plant.payload.inertia", str(exc)) from None
    try:
        payload_joint(robot, payload)
    except RasmcError as exc:
        raise ScenarioError("plant.payload.frame", str(exc)) from None
    return payload


def _plant(sc: Scenario, nominal, payload):
    from rasmc.disturbances import SumDisturbance, disturbance_from_dict
    from rasmc.simulation import Plant

    p, nv = sc.plant, nominal.nv
    true = nominal.copy()
    friction = {
        k: _sized(f"plant.{k}", p[k], nv, "non-negative number") if k in p else None
        for k in ("viscous", "coulomb")
    }
    if any(v is not None for v in friction.values()):
        true = true.with_friction(damping=friction["viscous"], friction=friction["coulomb"])
    terms = []
    for i, d in enumerate(p["disturbance"]):
        for key in ("value", "amplitude", "omega", "phase", "zeta"):
            if isinstance(d.get(key), tuple):
                _sized(f"plant.disturbance[{i}].{key}", d[key], nv)
        try:
            terms.append(disturbance_from_dict(_thaw(d) | {"nv": nv}))
        except RasmcError as exc:
            raise ScenarioError(f"plant.disturbance[{i}]", str(exc)) from None
    noise = p["noise"]
    kwargs = {
        "disturbance": (terms[0] if len(terms) == 1 else SumDisturbance(terms)) if terms else None,
        "saturate": p["saturate"],
        "coulomb_smoothing": p["coulomb_smoothing"],
        "noise_q": noise["q"],
        "noise_v": noise["v"],
        "noise_seed": noise["seed"],
    }
    try:
        if payload is None:
            return Plant(true, **kwargs)
        from rasmc.payload import payload_plant

        pay = p["payload"]
        pick = pay["pick_up_time"] if pay["pick_up_time"] > 0 else None
        return payload_plant(true, payload, pick, pay.get("drop_time"), **kwargs)
    except RasmcError as exc:
        raise ScenarioError("plant", str(exc)) from None


def _reference(sc: Scenario, robot):
    from rasmc.trajectories import FourierSeries, reference_from_dict

    d = _thaw(sc.reference)
    posture = d.pop("posture", None)
    if posture is not None:  # positions are offsets from a posture of the robot
        base = robot.mid_range() if posture == "mid_range" else robot.reference_coordinates
        for key in {"constant": ("q",), "quintic": ("q0", "q1")}.get(d["kind"], ("waypoints",)):
            rows = d.get(key, [0.0] if key == "waypoints" else 0.0)
            rows = rows if key == "waypoints" else [rows]
            at = [
                f"reference.{key}" + (f"[{i}]" if key == "waypoints" else "")
                for i in range(len(rows))
            ]
            shifted = [
                (base + _sized(w, r, robot.nv)).tolist() for w, r in zip(at, rows, strict=True)
            ]
            d[key] = shifted if key == "waypoints" else shifted[0]
    try:
        if d["kind"] == "exciting":
            ref = FourierSeries.exciting(robot, **{k: v for k, v in d.items() if k != "kind"})
        else:
            if d["kind"] == "constant" and "q" not in d:
                d["q"] = robot.coordinates(robot.q_reference).tolist()
            ref = reference_from_dict(d)
    except RasmcError as exc:
        raise ScenarioError("reference", str(exc)) from None
    if ref.nv != robot.nv:
        raise ScenarioError(
            "reference",
            f"has {ref.nv} joint coordinate(s), but robot {robot.name!r} has "
            f"nv = {robot.nv} ({', '.join(robot.dof_names)})",
        )
    return ref


def _partition(sc: Scenario, robot, payload):
    from rasmc import partitions
    from rasmc.parameters import (
        Partition,
        base_parameters,
        full_parameters,
        paper_two_link_parameters,
    )
    from rasmc.regressor import Regressor

    c, d = sc.controller, _thaw(sc.partition)
    if c["type"] == "computed_torque" and c["model"] == "nominal":
        return None
    if "helper" in d:
        helper = d.pop("helper")
        d.pop("parameterization")
        if helper == "estimate_links":
            if "payload" in d["links"] and payload is None:
                raise ScenarioError("partition.links", '"payload" needs a [plant.payload] table')
            d["links"] = [payload if x == "payload" else x for x in d["links"]]
        func = getattr(
            partitions, "estimate_links" if helper == "estimate_links" else "default_partition"
        )
        try:
            return func(robot, **d)
        except RasmcError as exc:
            key = "partition.links" if "link" in str(exc).lower() else "partition"
            raise ScenarioError(key, str(exc)) from None
    reg, kind = Regressor(robot), d["parameterization"]
    try:
        if kind == "paper_two_link":
            par = paper_two_link_parameters(reg, r1=d.get("r1", 1.0))
        else:
            par = (base_parameters if kind == "base" else full_parameters)(reg)
    except RasmcError as exc:
        raise ScenarioError("partition.parameterization", str(exc)) from None
    names = list(par.names)
    estimated = _select("partition.estimated", d["estimated"], names)
    robust = _select("partition.robust", d["robust"], names) if "robust" in d else None
    rest = robust if robust is not None else [n for n in names if n not in estimated]
    nominal = d["robust_nominal"]
    if nominal == "nominal":
        values = dict(zip(names, par.values(robot, check=False).tolist(), strict=True))
        nominal = [values[n] for n in rest]
    nominal = _per_name("partition.robust_nominal", nominal, rest, "number", "a robust")
    bound = _per_name(
        "partition.robust_bound", d["robust_bound"], rest, "non-negative number", "a robust"
    )
    try:
        return Partition(par, estimated, robust, robust_nominal=nominal, robust_bound=bound)
    except RasmcError as exc:
        raise ScenarioError("partition", str(exc)) from None


def _theta_E0(robot, partition, c: Mapping) -> np.ndarray:
    est = list(partition.estimated)
    th = c.get("theta_hat_E0", "nominal")
    if th == "nominal" or isinstance(th, Mapping):
        nominal = dict(zip(est, partition.true_values(robot, check=False)[0].tolist(), strict=True))
        th = nominal if th == "nominal" else {**nominal, **th}  # unknown names: refused below
    path = "controller.theta_hat_E0"
    return np.asarray(_per_name(path, th, est, "number", "an estimated", '"nominal" or '))


def _controller(sc: Scenario, robot, partition, reference):
    from rasmc import controllers as ctl

    c, nv = sc.controller, robot.nv
    if c["type"] == "computed_torque":
        kp = _sized("controller.kp", c["kp"], nv, "positive number")
        kd = _sized("controller.kd", c["kd"], nv, "positive number")
        if c["model"] == "nominal":
            return ctl.ComputedTorque(robot, kp=kp, kd=kd, include_friction=c["include_friction"])
        theta = np.concatenate([_theta_E0(robot, partition, c), partition.robust_nominal])
        par = partition.parameterization
        full = np.zeros(par.size)
        for name, value in zip([*partition.estimated, *partition.robust], theta, strict=True):
            full[par.index(name)] = value
        return ctl.ComputedTorque.from_parameters(par, full, kp=kp, kd=kd)
    designed = "c" not in c  # no gain given: all designed from the model (rasmc.design)
    L, gamma = partition.n_estimated, _thaw(c.get("gamma"))
    if isinstance(gamma, list) and len(gamma) != L:
        rule = f"a positive number or a list of {L} positive numbers"
        if isinstance(gamma[0], list):
            rule = f"a positive number, a list of {L} positive numbers or a {L}×{L} symmetric"
            rule += " positive definite matrix"
        raise ScenarioError("controller.gamma", f"must be {rule}, got {show(gamma)}")
    cb = c.get("coriolis_bound") or {"type": "nominal"}
    bound = None
    if designed and cb["type"] != "nominal":
        msg = "must be 'nominal' when the gains are designed (leave the table out for the "
        raise ScenarioError("controller.coriolis_bound.type", msg + "designed bound)")
    if cb["type"] == "nominal" and (c.get("coriolis_bound") or not designed):
        bound = ctl.NominalCoriolisBound(
            robot, margin=cb.get("margin", 0.5), floor=cb.get("floor", 0.0)
        )
    elif cb["type"] == "paper_two_link":
        if nv != 2:
            msg = f"'paper_two_link' is for a two-joint arm; {robot.name!r} has nv = {nv}"
            raise ScenarioError("controller.coriolis_bound.type", msg)
        bound = ctl.PaperTwoLinkCoriolisBound(eta_bar=cb.get("eta_bar", 1.0))
    elif cb["type"] == "zero":
        bound = ctl.ZeroCoriolisBound(nv)
    segments = [
        (
            seg["t_start"],
            *[
                _sized(f"controller.disturbance_bound[{i}].{k}", seg[k], nv, "non-negative number")
                for k in ("d1", "d2", "d3")
            ],
        )
        for i, seg in enumerate(c["disturbance_bound"])
    ]
    gains = {
        k: _sized(f"controller.{k}", c[k], nv, "positive number") if k in c else None
        for k in ("c", "delta", "phi")
    }
    theta = _theta_E0(robot, partition, c)
    sim = sc.simulation
    extra = {"precision": c.get("precision")} if designed else {}
    extra = extra or {"check_gains": "raise" if c.get("check_gains") else "warn"}
    try:
        dist = ctl.DisturbanceBound(segments, nv) if segments else None
        if dist is None and not designed:
            dist = ctl.DisturbanceBound.zero(nv)
        return ctl.RobustAdaptiveSMC(
            partition,
            c=gains["c"],
            gamma=gamma,
            delta=gains["delta"],
            theta_hat_E0=theta,
            phi=gains["phi"],
            coriolis_bound=bound,
            disturbance_bound=dist,
            adapt=c["adapt"],
            reference=reference,
            duration=sim["duration"],
            control_period=sim["control_period"],
            **extra,
        )
    except RasmcError as exc:
        key = "controller.gamma" if "Gamma" in str(exc) else "controller"
        raise ScenarioError(key, str(exc)) from None


def _simulate_kwargs(sc: Scenario, nv: int) -> dict:
    s = sc.simulation
    out = {
        k: s[k]
        for k in ("duration", "control_period", "substeps", "integrator", "max_velocity")
        if k in s
    }
    if out.get("substeps") == "auto":
        out["substeps"] = None  # chosen from the plant by rasmc.simulation
    if "q0" in s:
        out["q0"] = _sized("simulation.q0", s["q0"], nv, scalar=False)
    elif "q0_deg" in s:
        out["q0"] = np.deg2rad(_sized("simulation.q0_deg", s["q0_deg"], nv, scalar=False))
    if "v0" in s:
        out["v0"] = _sized("simulation.v0", s["v0"], nv, scalar=False)
    return out


def build(sc: Scenario) -> ScenarioObjects:
    """The objects of a scenario (see :meth:`Scenario.build`)."""
    robot = _robot(sc)
    payload = _payload(robot, sc.plant["payload"]) if "payload" in sc.plant else None
    plant = _plant(sc, robot, payload)
    reference = _reference(sc, robot)
    partition = _partition(sc, robot, payload)
    controller = _controller(sc, robot, partition, reference)
    kwargs = MappingProxyType(_simulate_kwargs(sc, robot.nv))
    return ScenarioObjects(sc, robot, plant, reference, controller, partition, kwargs)
