"""The full regressor: ``Y θ`` against RNEA + friction, armature, Slotine–Li form."""

from __future__ import annotations

import numpy as np
import pytest

import rasmc
from helpers import (
    assert_close,
    assert_rel_close,
    paper_C,
    paper_F,
    paper_G,
    paper_M,
    random_states,
    randomize_inertias,
    rnea_plus_friction,
    rng_for,
)
from rasmc.exceptions import ShapeError, UnknownParameterError
from rasmc.regressor import INERTIAL_FIELDS, Regressor

NAMES = ["two_link", "ur5", "panda", "talos_arm", "double_pendulum_continuous"]


@pytest.fixture(scope="module")
def robots():
    return {n: rasmc.load_robot(n) for n in NAMES}


@pytest.fixture(scope="module")
def regressors(robots):
    return {n: Regressor(r) for n, r in robots.items()}


def test_column_layout(regressors, robots):
    for name, reg in regressors.items():
        robot = robots[name]
        nb = robot.model.njoints - 1
        assert reg.p == 10 * nb + 3 * robot.nv == len(reg.names) == len(set(reg.names))
    reg = regressors["two_link"]
    assert reg.names[:10] == tuple(f"link1.{f}" for f in INERTIAL_FIELDS)
    assert reg.names[20:] == (
        "joint1.armature",
        "joint2.armature",
        "joint1.viscous",
        "joint2.viscous",
        "joint1.coulomb",
        "joint2.coulomb",
    )
    assert reg.index("link2.Iyy") == 16
    with pytest.raises(UnknownParameterError, match=r"'link3\.m'.*Valid names:.*'link1\.m'"):
        reg.index("link3.m")


def test_two_link_parameter_values(regressors):
    theta = dict(regressors["two_link"].parameter_table())
    # Point masses at the tips: joint-frame m·c and the axis inertia m·r².
    expected = {
        "link1.m": 0.5,
        "link1.mcx": 0.5,
        "link1.Iyy": 0.5,
        "link1.Izz": 0.5,
        "link2.m": 0.5,
        "link2.mcx": 0.4,
        "link2.Iyy": 0.32,
        "link2.Izz": 0.32,
        "joint1.viscous": 0.6,
        "joint2.viscous": 0.4,
        "joint1.coulomb": 1.2,
        "joint2.coulomb": 0.8,
    }
    for k, val in theta.items():
        assert val == pytest.approx(expected.get(k, 0.0), abs=1e-12), k


@pytest.mark.parametrize("name", NAMES)
def test_regressor_identity(robots, regressors, name):
    robot, reg = robots[name], regressors[name]
    theta = reg.parameters()
    for q, v, a in random_states(robot.model, seed=1001, n=10):
        Y = reg.evaluate(q, v, a)
        assert Y.shape == (robot.nv, reg.p)
        ref = rnea_plus_friction(robot.model, q, v, a)
        assert_rel_close(Y @ theta, ref, 1e-9, name)
        assert_rel_close(robot.inverse_dynamics(q, v, a) + robot.friction_torque(v), ref, 1e-12)


def test_two_link_regressor_matches_paper(regressors):
    reg = regressors["two_link"]
    theta = reg.parameters()
    for q, v, a in random_states(reg.robot.model, seed=1002, n=10, scale=2.0):
        tau = paper_M(q) @ a + paper_C(q, v) @ v + paper_G(q) + paper_F(v)
        assert_close(reg.evaluate(q, v, a) @ theta, tau, atol=1e-10)


def test_talos_arm_has_armature(robots, regressors):
    # Without non-zero armature the identity test could not catch a missing column.
    robot, reg = robots["talos_arm"], regressors["talos_arm"]
    assert np.abs(robot.armature).max() > 1e-3
    theta = reg.parameters()
    cols = [reg.index(f"{d}.armature") for d in robot.dof_names]
    assert_close(theta[cols], robot.armature, atol=0)
    # Dropping the armature part breaks the identity: the column matters.
    q, v, a = random_states(robot.model, seed=1003, n=1)[0]
    theta_wo = theta.copy()
    theta_wo[cols] = 0.0
    ref = rnea_plus_friction(robot.model, q, v, a)
    err = np.linalg.norm(reg.evaluate(q, v, a) @ theta_wo - ref)
    assert err > 1e-3


@pytest.mark.parametrize("name", ["two_link", "ur5", "double_pendulum_continuous"])
def test_regressor_identity_random_inertias(robots, regressors, name):
    # The regressor depends on kinematics only: it must hold for any inertial values.
    robot, reg = robots[name], regressors[name]
    other = randomize_inertias(robot, rng_for(1100))
    theta = reg.parameters(other)
    for q, v, a in random_states(robot.model, seed=1101, n=6):
        assert_rel_close(
            reg.evaluate(q, v, a) @ theta, rnea_plus_friction(other.model, q, v, a), 1e-9, name
        )
        assert_rel_close(reg.torque(q, v, a, robot=other), reg.evaluate(q, v, a) @ theta, 1e-12)


@pytest.mark.parametrize("name", ["two_link", "ur5", "double_pendulum_continuous"])
def test_slotine_li_form(robots, regressors, name):
    robot, reg = robots[name], regressors[name]
    theta = reg.parameters()
    rng = rng_for(1201)
    for q, v, a in random_states(robot.model, seed=1202, n=8):
        vr = rng.standard_normal(robot.nv)
        M = robot.mass_matrix(q)
        C = robot.coriolis_matrix(q, v)
        ref = M @ a + C @ vr + robot.gravity(q) + robot.friction_torque(v)
        assert_rel_close(reg.evaluate(q, v, a, v_ref=vr) @ theta, ref, 1e-9, name)
        # v_ref = v gives the ordinary regressor back.
        assert_rel_close(reg.evaluate(q, v, a, v_ref=v), reg.evaluate(q, v, a), 1e-10)


def test_slotine_li_two_link_paper(regressors):
    reg = regressors["two_link"]
    theta = reg.parameters()
    rng = rng_for(1203)
    for q, v, a in random_states(reg.robot.model, seed=1204, n=8):
        vr = rng.standard_normal(2)
        ref = paper_M(q) @ a + paper_C(q, v) @ vr + paper_G(q) + paper_F(v)
        assert_close(reg.evaluate(q, v, a, v_ref=vr) @ theta, ref, atol=1e-10)


def test_regressor_shape_errors(robots, regressors):
    reg = regressors["double_pendulum_continuous"]
    z = np.zeros(2)
    with pytest.raises(ShapeError, match=r"needs q \(4,\).*got \(2,\)"):
        reg.evaluate(z, z, z)
    q = reg.robot.neutral()
    with pytest.raises(ShapeError, match=r"v_ref has shape \(3,\); it must be \(2,\)"):
        reg.evaluate(q, z, z, v_ref=np.zeros(3))
    with pytest.raises(ShapeError, match="bodies"):
        reg.parameters(robots["ur5"])
