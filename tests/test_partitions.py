import numpy as np
import pytest

import rasmc
from claims import assert_bounds_cover
from helpers import parse_expression, random_states, rnea_plus_friction
from rasmc.exceptions import ConfigurationError, UnknownParameterError
from rasmc.parameters import base_parameters
from rasmc.partitions import (
    default_partition,
    describe_partition,
    estimate_links,
    nominal_estimate,
    resolve_links,
)
from rasmc.payload import Payload, attach_payload
from rasmc.regressor import Regressor


@pytest.fixture(scope="module")
def base(ur5):
    return base_parameters(Regressor(ur5))


@pytest.fixture(scope="module")
def payload():
    return Payload.box(2.0, (0.1, 0.1, 0.1), "tool0", com=(0.0, 0.0, 0.05))


def test_split_follows_the_expressions(ur5, base, payload):
    part = estimate_links(base, payload)
    assert set(part.estimated) | set(part.robust) == set(base.names)
    assert not set(part.estimated) & set(part.robust)
    for name in base.names:
        terms = parse_expression(base.expressions[base.index(name)])
        involves = any(t.startswith("wrist_3_link.") for t in terms)
        assert (name in part.estimated) == involves, name
    # nominal values and the stated bounds
    values = base.values(ur5)
    nominal = np.array([values[base.index(n)] for n in part.robust])
    np.testing.assert_allclose(part.robust_nominal, nominal)
    friction = np.array([n.endswith((".viscous", ".coulomb")) for n in part.robust])
    floors = np.where(
        friction, np.where([n.endswith(".viscous") for n in part.robust], 0.5, 1.0), 1e-3
    )
    np.testing.assert_allclose(part.robust_bound, 0.3 * np.abs(nominal) + floors)
    np.testing.assert_allclose(nominal_estimate(part), base.values(ur5)[part._est_idx])


def test_robust_parameters_do_not_see_the_payload(ur5, base, payload):
    """With zero uncertainty the bounds still hold: robust values of the plant are nominal."""
    part = estimate_links(
        base,
        payload,
        relative_uncertainty=0.0,
        absolute_floor=0.0,
        viscous_bound=0.0,
        coulomb_bound=0.0,
    )
    loaded = attach_payload(ur5, payload)
    assert np.all(part.bounds_hold(loaded))
    theta_E, theta_R = part.true_values(loaded)
    assert np.abs(theta_E - nominal_estimate(part)).max() > 0.1
    for q, v, a in random_states(loaded.model, seed=3, n=5):
        Y_E, Y_R = part.evaluate(q, v, a)
        np.testing.assert_allclose(
            Y_E @ theta_E + Y_R @ theta_R, rnea_plus_friction(loaded.model, q, v, a), atol=1e-8
        )
    # a payload on another link breaks the statement, and bounds_hold says so
    other = attach_payload(ur5, Payload.point_mass(2.0, "forearm_link", com=(0.1, 0, 0)))
    assert not np.all(part.bounds_hold(other))


def test_default_partition_and_friction_modes(ur5, base):
    part = default_partition(base)
    assert all(n.endswith((".viscous", ".coulomb")) for n in part.robust)
    assert len(part.robust) == 2 * ur5.nv
    plant_ok = ur5.with_friction(damping=0.4, friction=0.9)
    plant_bad = ur5.with_friction(damping=0.4, friction=1.5)
    assert np.all(part.bounds_hold(plant_ok)) and not np.all(part.bounds_hold(plant_bad))
    est = default_partition(base, friction="estimated")
    assert est.n_robust == 0 and est.n_estimated == base.size
    rows = describe_partition(part)
    assert len(rows) == base.size and rows[-1]["group"] == "robust" and "bound" in rows[-1]


def test_links_are_resolved(ur5, payload):
    assert resolve_links(ur5, payload) == ["wrist_3_link"]
    assert resolve_links(ur5, ["wrist_3_joint", -1, "wrist_3_link"]) == ["wrist_3_link"]
    with pytest.raises(UnknownParameterError):
        resolve_links(ur5, "nope")
    with pytest.raises(ConfigurationError):
        resolve_links(ur5, 17)


def test_errors(base):
    with pytest.raises(ConfigurationError):
        estimate_links(base, -1, friction="maybe")
    with pytest.raises(ConfigurationError):
        estimate_links(base, -1, relative_uncertainty=-0.1)
    with pytest.raises(ConfigurationError):
        estimate_links("ur5", -1)


def test_any_urdf_panda_locked_and_kinova():
    """The bounds A of the default split are real: a plant inside them (heavier robust links,
    more friction) passes ``bounds_hold``, one outside does not (``claims.assert_bounds_cover``).
    """
    for robot in (
        rasmc.load_robot("panda", locked_joints=["panda_finger_joint1", "panda_finger_joint2"]),
        rasmc.load_robot("kinova"),
    ):
        part = estimate_links(robot, -1)
        assert part.n_estimated > 0 and part.n_robust > 0
        assert np.all(part.bounds_hold(robot))
        assert_bounds_cover(part, robot)
