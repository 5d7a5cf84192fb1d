"""Robots shared by the test modules (loaded once per module, as each module had them)."""

from __future__ import annotations

import pytest

import rasmc

PANDA_FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]


@pytest.fixture(scope="module")
def two_link():
    """The paper's two-link arm from robots/two_link.urdf."""
    return rasmc.load_robot("two_link")


@pytest.fixture(scope="module")
def ur5():
    """UR5 from example-robot-data."""
    return rasmc.load_robot("ur5")


@pytest.fixture(scope="module")
def panda():
    """Panda from example-robot-data with its fingers locked (nv = 7)."""
    return rasmc.load_robot("panda", locked_joints=PANDA_FINGERS)
