"""Fixes of the robot loading, spec, payload and mesh handling (a review's findings)."""

from __future__ import annotations

import numpy as np
import pytest

import rasmc
from rasmc.exceptions import ConfigurationError
from rasmc.payload import Payload, attach_payload, detach_payload


# ------------------------------------------------------------------ detach_payload
@pytest.mark.parametrize(
    "payload",
    [
        Payload.point_mass(1.0, "tool"),
        Payload.point_mass(0.3, "tool", com=(0.05, 0.0, -0.02)),
        Payload.sphere(2.0, 0.1, "tool", com=(0.0, 0.01, 0.0)),
    ],
    ids=["point", "point-off", "sphere"],
)
def test_detach_from_the_point_mass_arm_restores_its_inertias(two_link, payload):
    # two_link's bodies are point masses: the remainder's eigenvalues are ~0, so the
    # round-off of the subtraction (~1e-16) must not read as a non-PSD inertia.
    back = detach_payload(attach_payload(two_link, payload), payload)
    for j in range(1, two_link.model.njoints):
        np.testing.assert_allclose(
            back.model.inertias[j].toDynamicParameters(),
            two_link.model.inertias[j].toDynamicParameters(),
            rtol=0,
            atol=1e-12,
        )
    assert back.payloads == ()


def test_detach_still_refuses_more_rotational_inertia_than_the_body_has(two_link):
    loaded = attach_payload(two_link, Payload.point_mass(1.0, "tool"))
    with pytest.raises(ConfigurationError, match="positive semidefinite"):
        detach_payload(loaded, Payload.sphere(1.0, 0.1, "tool"))  # same mass, more inertia


# ------------------------------------------------------------- copies keep the record
def test_copies_keep_payloads_and_locked_joints():
    robot = rasmc.load_robot("two_link", locked_joints=["joint2"])
    payload = Payload.point_mass(0.7, "tool")
    loaded = attach_payload(robot, payload)
    assert loaded.locked_joint_names == ["joint2"]  # attach_payload's rename kept it
    for copy in (loaded.copy(), loaded.with_friction(damping=[0.1], friction=[0.2])):
        assert copy.locked_joint_names == ["joint2"]
        assert copy.payloads == (payload,)
        recorded = rasmc.Plant(copy).to_dict()["robot"]["payloads"]
        assert [Payload.from_dict(p) for p in recorded] == [payload]
    # and the copy's list is its own
    copy = loaded.copy()
    copy.locked_joint_names.append("x")
    assert loaded.locked_joint_names == ["joint2"]


# ------------------------------------------------------------------- mimic joints
_I = '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>'
_LIMIT = '<limit lower="-1" upper="1" effort="10" velocity="1"/>'


def _mimic_urdf(follower: str = "j2") -> str:
    links = "".join(
        f'<link name="{n}"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>{_I}</inertial></link>'
        for n in ("l1", "l2")
    )
    return (
        f'<robot name="m"><link name="base"/>{links}'
        f'<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
        f'<axis xyz="0 1 0"/>{_LIMIT}</joint>'
        f'<joint name="{follower}" type="revolute"><parent link="l1"/><child link="l2"/>'
        f'<origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>{_LIMIT}'
        '<mimic joint="j1" multiplier="2.5" offset="0.1"/></joint></robot>'
    )


def test_a_free_mimic_joint_is_loaded_with_a_warning_naming_it():
    from rasmc.robot import MimicJointWarning

    with pytest.warns(MimicJointWarning) as caught:
        robot = rasmc.Robot.from_urdf(_mimic_urdf())
    message = str(caught[0].message)
    for part in (
        "'j2' mimics 'j1'",
        "multiplier 2.5",
        "offset 0.1",
        "independent",
        "locked_joints",
    ):
        assert part in message, message
    assert robot.nv == 2  # not coupled: two independent joints, as the warning says


def test_a_locked_mimic_joint_loads_silently():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robot = rasmc.Robot.from_urdf(_mimic_urdf(), locked_joints=["j2"])
    assert robot.joint_names == ["j1"]
    # a gripper's mimic finger locked by default: only the gripper notice
    from rasmc.robot import GripperLockedNotice

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.simplefilter("ignore", GripperLockedNotice)
        robot = rasmc.Robot.from_urdf(_mimic_urdf("finger_joint"))
    assert robot.joint_names == ["j1"] and robot.locked_joint_names == ["finger_joint"]
