r"""Closed-loop simulation: a digital controller driving a true plant.

The plant is its own Pinocchio model (it may carry a payload or other inertias than the
controller's nominal model), with its own viscous and Coulomb friction and an input
disturbance:

.. math::

    \dot v = \mathrm{aba}\big(q, v,\ \mathrm{sat}(τ) + d(t, q, v) − F(v)\big),
    \qquad F(v) = \mathrm{damping} ⊙ v + \mathrm{friction} ⊙ \mathrm{sgn}(v).

The controller runs every ``control_period`` (default 1 ms) on the measured state and its
torque is held constant (zero-order hold) while the plant is integrated with
``substeps`` fixed steps of RK4 (default) on the configuration manifold
(``pinocchio.integrate``). The controller is built from the nominal model only: the
simulator hands it ``t, q, v`` and the reference, never the plant.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from rasmc.controllers.base import Controller
from rasmc.disturbances import Disturbance, ZeroDisturbance
from rasmc.exceptions import (
    ConfigurationError,
    DivergenceError,
    ShapeError,
    SimulationInterrupted,
)
from rasmc.results import SimulationResult, check_output_folder
from rasmc.robot import Robot
from rasmc.trajectories import Reference, check_limits

__all__ = ["INTEGRATORS", "Plant", "PlantEvent", "simulate"]

INTEGRATORS = ("rk4", "euler", "semi_implicit_euler")


@dataclass(frozen=True)
class PlantEvent:
    """From time ``t`` [s] on, the plant's model is ``robot`` (a payload picked up or dropped)."""

    t: float
    robot: Robot
    label: str = ""


@dataclass
class Plant:
    """The true system the controller drives.

    Args:
        robot: The plant's true model (its friction is ``robot.damping``/``robot.friction``).
        disturbance: Input disturbance ``d(t, q, v)`` (default none).
        saturate: Clip the torque at the URDF effort limits (where finite and positive).
        events: Model changes during the run (e.g. from :mod:`rasmc.payload`).
        noise_q: Standard deviation of the position measurement noise [rad] (0: none).
        noise_v: Standard deviation of the velocity measurement noise [rad/s].
        noise_seed: Seed of the measurement noise.
        coulomb_smoothing: ``0`` (default) for the paper's ``ξ sgn(q̇)``; a velocity
            ``ε > 0`` [rad/s] for ``ξ tanh(q̇/ε)``. The sign form is discontinuous at
            ``q̇ = 0``: a round-off velocity switches on the full Coulomb torque, and a
            resting joint chatters about zero velocity (amplitude ~ ``h ξ / M``) instead
            of sticking.
    """

    robot: Robot
    disturbance: Disturbance | None = None
    saturate: bool = True
    events: Sequence[PlantEvent] = field(default_factory=tuple)
    noise_q: float = 0.0
    noise_v: float = 0.0
    noise_seed: int = 0
    coulomb_smoothing: float = 0.0

    def __post_init__(self) -> None:
        if self.disturbance is None:
            self.disturbance = ZeroDisturbance(self.robot.nv)
        if self.disturbance.nv != self.robot.nv:
            raise ShapeError(
                f"The disturbance is for {self.disturbance.nv} joints; "
                f"the plant has {self.robot.nv}."
            )
        self.events = tuple(sorted(self.events, key=lambda ev: ev.t))
        for ev in self.events:
            if ev.robot.nq != self.robot.nq or ev.robot.nv != self.robot.nv:
                raise ShapeError(
                    f"Plant event at t={ev.t} s changes the robot to one with nq={ev.robot.nq}, "
                    f"nv={ev.robot.nv}; the plant has nq={self.robot.nq}, nv={self.robot.nv}."
                )
        if self.noise_q < 0 or self.noise_v < 0:
            raise ConfigurationError("Measurement noise standard deviations must be >= 0.")
        if not self.coulomb_smoothing >= 0:
            raise ConfigurationError(
                f"coulomb_smoothing must be >= 0 [rad/s] (0: sgn); got {self.coulomb_smoothing}."
            )

    def robot_at(self, t: float) -> Robot:
        """The plant's model in force at time ``t``."""
        current = self.robot
        for ev in self.events:
            if t >= ev.t - 1e-12:
                current = ev.robot
        return current

    def to_dict(self) -> dict:
        """JSON-serialisable description, with the true friction per joint."""

        def describe(robot: Robot) -> dict:
            return {
                "spec": robot.spec(),
                "name": robot.name,
                "joints": robot.dof_names,
                "viscous": robot.damping.tolist(),
                "coulomb": robot.friction.tolist(),
                "armature": robot.armature.tolist(),
                "mass": float(sum(i.mass for i in robot.model.inertias)),
                "payloads": [p.to_dict() for p in getattr(robot, "payloads", ())],
            }

        return {
            "robot": describe(self.robot),
            "disturbance": self.disturbance.to_dict(),
            "saturate": self.saturate,
            "effort_limit": self.robot.effort_limit.tolist(),
            "events": [
                {"t": ev.t, "label": ev.label, "robot": describe(ev.robot)} for ev in self.events
            ],
            "noise_q": self.noise_q,
            "noise_v": self.noise_v,
            "noise_seed": self.noise_seed,
            "coulomb_smoothing": self.coulomb_smoothing,
        }


class _Dynamics:
    """The plant's right-hand side with a held torque, for one model."""

    def __init__(self, robot: Robot, disturbance: Disturbance, smoothing: float = 0.0) -> None:
        self.model = robot.model
        self.data = robot.model.createData()
        self.damping = np.array(robot.model.damping)
        self.coulomb = np.array(robot.model.friction)
        self.disturbance = disturbance
        self.continuous = robot.has_continuous_joints
        self.q0 = pin.neutral(robot.model)
        self.smoothing = float(smoothing)
        # Skip the terms that are zero on this plant (the hot loop calls accel 4× a step).
        self.no_disturbance = isinstance(disturbance, ZeroDisturbance)
        self.has_viscous = bool(np.any(self.damping))
        self.has_coulomb = bool(np.any(self.coulomb))

    def coords(self, q):
        return pin.difference(self.model, self.q0, q) if self.continuous else q

    def accel(self, t, q, v, tau):
        u = tau if self.no_disturbance else tau + self.disturbance(t, self.coords(q), v)
        if self.has_viscous:
            u = u - self.damping * v
        if self.has_coulomb:
            slip = np.tanh(v / self.smoothing) if self.smoothing else np.sign(v)
            u = u - self.coulomb * slip
        return pin.aba(self.model, self.data, q, v, u)

    def integrate(self, q, dq):
        """``q ⊕ dq`` (plain addition where the configuration space is a vector space)."""
        return pin.integrate(self.model, q, dq) if self.continuous else q + dq

    def step(self, integrator: str, t, q, v, tau, h):
        if integrator == "rk4":
            hh = 0.5 * h
            a1 = self.accel(t, q, v, tau)
            v2 = v + hh * a1
            a2 = self.accel(t + hh, self.integrate(q, hh * v), v2, tau)
            v3 = v + hh * a2
            a3 = self.accel(t + hh, self.integrate(q, hh * v2), v3, tau)
            v4 = v + h * a3
            a4 = self.accel(t + h, self.integrate(q, h * v3), v4, tau)
            q_new = self.integrate(q, (h / 6.0) * (v + 2.0 * (v2 + v3) + v4))
            v_new = v + (h / 6.0) * (a1 + 2.0 * (a2 + a3) + a4)
            return q_new, v_new
        a = self.accel(t, q, v, tau)
        if integrator == "euler":
            return self.integrate(q, h * v), v + h * a
        v_new = v + h * a  # semi-implicit (symplectic) Euler
        return self.integrate(q, h * v_new), v_new


def _as_configuration(robot: Robot, x, what: str) -> np.ndarray:
    x = np.asarray(x, float).reshape(-1)
    if x.shape == (robot.nq,):
        return x.copy()
    if x.shape == (robot.nv,):
        return robot.configuration(x)
    raise ShapeError(
        f"{what} must have shape ({robot.nq},) or ({robot.nv},) (joint coordinates); got {x.shape}."
    )


def simulate(
    controller: Controller,
    plant: Plant,
    reference,
    duration: float,
    *,
    q0=None,
    v0=None,
    control_period: float = 1e-3,
    substeps: int = 10,
    integrator: str = "rk4",
    max_velocity: float | None = None,
    check_reference: bool = True,
    progress: Callable[[float], None] | None = None,
    scenario: dict | None = None,
    save_to=None,
) -> SimulationResult:
    """Run the closed loop for ``duration`` seconds.

    Args:
        controller: Built from the nominal model; it is :meth:`~Controller.reset` first.
        plant: The true system.
        reference: An object with ``sample(t)`` returning ``.q, .v, .a`` (joint coordinates,
            each ``(nv,)``), e.g. from :mod:`rasmc.trajectories`.
        duration: Length of the run [s].
        q0: Initial configuration ``(nq,)`` or joint coordinates ``(nv,)``. Default: the
            reference at ``t = 0``.
        v0: Initial velocity ``(nv,)``. Default: the reference velocity at ``t = 0``.
        control_period: Sampling period of the digital controller [s] (1 kHz default).
        substeps: Integration steps per control period (plant step = period / substeps).
        integrator: ``"rk4"`` (default), ``"euler"`` or ``"semi_implicit_euler"``.
        max_velocity: A joint speed above this [rad/s] means divergence. Default:
            ``50 × max(velocity limit, 1)`` per joint.
        check_reference: Refuse a reference (from :mod:`rasmc.trajectories`) that leaves
            the plant's position or velocity limits during the run.
        progress: Called with the fraction done (0..1) about every 1 % of the run.
        scenario: Extra description stored in the result (e.g. the scenario file's content).
        save_to: If given, a folder where the result is saved — also when the run is
            interrupted or diverges (then the partial result is saved).

    Returns:
        The :class:`SimulationResult`, ``N = round(duration / control_period) + 1`` rows.

    Raises:
        TrajectoryLimitError: with ``check_reference``, the reference leaves the limits
            (the message names the joint, the time and the limit).
        DivergenceError: the state became non-finite or too fast; ``.partial`` holds the
            result so far.
        SimulationInterrupted: on Ctrl-C; ``.partial`` holds the result so far.
    """
    if integrator not in INTEGRATORS:
        raise ConfigurationError(f"integrator must be one of {INTEGRATORS}; got {integrator!r}.")
    if not (duration > 0 and math.isfinite(duration)):
        raise ConfigurationError(f"duration must be a positive number of seconds; got {duration}.")
    if not (control_period > 0 and math.isfinite(control_period)):
        raise ConfigurationError(f"control_period must be positive [s]; got {control_period}.")
    if int(substeps) != substeps or substeps < 1:
        raise ConfigurationError(f"substeps must be a positive integer; got {substeps}.")
    if save_to is not None:  # before the run, not after it (rasmc.results)
        check_output_folder(save_to)
    nominal, true0 = controller.robot, plant.robot
    if nominal.nq != true0.nq or nominal.nv != true0.nv:
        raise ShapeError(
            f"The controller's model ({nominal.name!r}, nq={nominal.nq}, nv={nominal.nv}) and "
            f"the plant ({true0.name!r}, nq={true0.nq}, nv={true0.nv}) differ in size."
        )
    nq, nv = true0.nq, true0.nv
    n_steps = int(round(duration / control_period))
    N = n_steps + 1
    h = control_period / substeps

    if check_reference and isinstance(reference, Reference):
        check_limits(reference, true0, t_end=duration)
    ref0 = reference.sample(0.0)
    q = _as_configuration(true0, ref0.q if q0 is None else q0, "q0")
    v = np.array(ref0.v if v0 is None else v0, float).reshape(-1)
    if v.shape != (nv,):
        raise ShapeError(f"v0 must have shape ({nv},); got {v.shape}.")
    if max_velocity is None:
        vmax = 50.0 * np.maximum(
            np.where(np.isfinite(true0.velocity_limit), true0.velocity_limit, 1.0), 1.0
        )
    else:
        vmax = np.full(nv, float(max_velocity))

    # Lyapunov bookkeeping (adaptive controllers with a partition and Γ).
    partition = getattr(controller, "partition", None)
    gamma = getattr(controller, "gamma", None)
    phi = getattr(controller, "phi", None)
    L = len(controller.estimated_names)
    gamma_inv = np.linalg.inv(gamma) if gamma is not None and L else np.zeros((0, 0))
    truth_cache: dict[int, tuple[np.ndarray, float]] = {}

    def theta_true_of(robot: Robot) -> np.ndarray:
        key = id(robot)
        if key not in truth_cache:
            if partition is None:
                truth_cache[key] = (np.zeros(0), 0.0)
            else:
                th_E, _ = partition.true_values(robot, check=False)
                truth_cache[key] = (th_E, partition.parameterization.residual(robot))
        return truth_cache[key][0]

    rng = np.random.default_rng(plant.noise_seed)
    effort = true0.effort_limit
    clip = plant.saturate & np.isfinite(effort) & (effort > 0)
    lo_lim, hi_lim = true0.coordinate_limits()

    log = {
        "t": np.zeros(N),
        "q": np.zeros((N, nq)),
        "v": np.zeros((N, nv)),
        "q_measured": np.zeros((N, nq)),
        "v_measured": np.zeros((N, nv)),
        "q_d": np.zeros((N, nq)),
        "v_d": np.zeros((N, nv)),
        "a_d": np.zeros((N, nv)),
        "e": np.zeros((N, nv)),
        "e_dot": np.zeros((N, nv)),
        "S": np.zeros((N, nv)),
        "tau": np.zeros((N, nv)),
        "tau_applied": np.zeros((N, nv)),
        "gain": np.zeros((N, nv)),
        "theta_hat": np.zeros((N, L)),
        "theta_true": np.zeros((N, L)),
        "V": np.full(N, np.nan),
        "V_phi": np.full(N, np.nan),
        "disturbance": np.zeros((N, nv)),
        "saturated": np.zeros((N, nv), bool),
        "limit_violation": np.zeros((N, nv), bool),
    }
    dyn_cache: dict[int, _Dynamics] = {}

    def dynamics_of(robot: Robot) -> _Dynamics:
        if id(robot) not in dyn_cache:
            dyn_cache[id(robot)] = _Dynamics(robot, plant.disturbance, plant.coulomb_smoothing)
        return dyn_cache[id(robot)]

    meta = {
        "controller": controller.to_dict(),
        "controller_robot": nominal.spec(),
        "plant": plant.to_dict(),
        "reference": reference.to_dict() if hasattr(reference, "to_dict") else repr(reference),
        "duration": float(duration),
        "control_period": float(control_period),
        "substeps": int(substeps),
        "integrator": integrator,
        "q0": q.tolist(),
        "v0": v.tolist(),
    }
    if scenario:
        meta["scenario"] = scenario
    names = {"joints": list(true0.dof_names), "estimated": list(controller.estimated_names)}
    events_log: list[dict] = []

    def build(n_rows: int, completed: bool, reason: str = "") -> SimulationResult:
        info = {
            "completed": completed,
            "reason": reason,
            "wall_time_s": _time.perf_counter() - wall0,
            "events": events_log,
            "steps": n_rows,
            "representation_residual": max((v[1] for v in truth_cache.values()), default=0.0),
        }
        res = SimulationResult(
            **{k: a[:n_rows] for k, a in log.items()}, scenario=meta, names=names, info=info
        )
        if save_to is not None:
            res.save(save_to)
        return res

    controller.reset()
    wall0 = _time.perf_counter()
    report_every = max(1, N // 100)
    k = 0
    current = None
    try:
        for k in range(N):
            t = k * control_period
            robot_now = plant.robot_at(t)
            if robot_now is not current:
                if current is not None:
                    label = next((ev.label for ev in plant.events if ev.robot is robot_now), "")
                    events_log.append({"t": t, "type": "model_change", "label": label})
                current = robot_now
                dyn = dynamics_of(robot_now)
                theta_true = theta_true_of(robot_now)
            # Measurement (what the controller sees).
            if plant.noise_q or plant.noise_v:
                q_meas = pin.integrate(true0.model, q, plant.noise_q * rng.standard_normal(nv))
                v_meas = v + plant.noise_v * rng.standard_normal(nv)
            else:
                q_meas, v_meas = q, v
            ref = reference.sample(t)
            q_d, v_d, a_d = (
                np.asarray(ref.q, float),
                np.asarray(ref.v, float),
                np.asarray(ref.a, float),
            )
            tau = np.asarray(
                controller.compute_torque(t, q_meas.copy(), v_meas.copy(), q_d, v_d, a_d), float
            )
            if tau.shape != (nv,) or not np.all(np.isfinite(tau)):
                raise DivergenceError(
                    "The controller returned a non-finite or wrong-shaped torque at "
                    f"t = {t:.4f} s: {tau}."
                )
            tau_app = np.where(clip, np.clip(tau, -effort, effort), tau)
            step = controller.last_step
            coords = dyn.coords(q)
            log["t"][k] = t
            log["q"][k], log["v"][k] = q, v
            log["q_measured"][k], log["v_measured"][k] = q_meas, v_meas
            log["q_d"][k] = true0.configuration(q_d) if true0.has_continuous_joints else q_d
            log["v_d"][k], log["a_d"][k] = v_d, a_d
            log["tau"][k], log["tau_applied"][k] = tau, tau_app
            log["saturated"][k] = tau_app != tau
            log["limit_violation"][k] = (coords < lo_lim - 1e-9) | (coords > hi_lim + 1e-9)
            log["disturbance"][k] = plant.disturbance(t, coords, v)
            if step is not None:
                log["e"][k], log["e_dot"][k], log["S"][k] = step.e, step.e_dot, step.S
                log["gain"][k] = step.gain
                log["theta_hat"][k] = step.theta_hat if L else 0.0
            if L:
                log["theta_true"][k] = theta_true
            if gamma is not None:
                M = robot_now.mass_matrix(q)
                S = step.S
                th_err = step.theta_hat - theta_true
                adapt_term = 0.5 * th_err @ gamma_inv @ th_err
                log["V"][k] = 0.5 * S @ M @ S + adapt_term
                S_phi = S if phi is None else S - phi * np.clip(S / phi, -1, 1)
                log["V_phi"][k] = 0.5 * S_phi @ M @ S_phi + adapt_term
            if k == N - 1:
                break
            for i in range(substeps):
                q, v = dyn.step(integrator, t + i * h, q, v, tau_app, h)
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))) or np.any(np.abs(v) > vmax):
                bad = int(np.argmax(np.abs(v) / vmax)) if np.all(np.isfinite(v)) else 0
                partial = build(k + 1, False, "diverged")
                raise DivergenceError(
                    f"The simulation diverged at t = {t + control_period:.4f} s: joint "
                    f"{true0.dof_names[bad]!r} reached |v| = {abs(v[bad]):.4g} rad/s (limit "
                    f"{vmax[bad]:.4g}). Lower the gains, raise the control rate, or check the "
                    "plant and reference. The result up to that step is in `.partial`"
                    + (f" and saved in {str(save_to)!r}." if save_to is not None else "."),
                    partial=partial,
                )
            if progress is not None and (k + 1) % report_every == 0:
                progress((k + 1) / (N - 1))
    except KeyboardInterrupt:
        partial = build(k, False, "interrupted")
        raise SimulationInterrupted(
            f"Interrupted at t = {k * control_period:.4f} s after {k} of {N} control steps"
            + (
                f"; the partial result is saved in {str(save_to)!r}."
                if save_to is not None
                else "."
            ),
            partial=partial,
        ) from None
    if progress is not None:
        progress(1.0)
    return build(N, True)
