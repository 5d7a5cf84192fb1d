"""Property-based tests (hypothesis): mutated inputs give a rasmc error or a valid object.

Random mutations of a valid URDF (attribute values, deleted, duplicated or renamed
elements, truncated or spliced text), of a scenario (values replaced or removed, spliced
TOML text) and random damage to a result folder's files must end in a
:class:`~rasmc.exceptions.RasmcError` or in a valid object — never in another exception
type (a numpy, zipfile, XML, TOML or Pinocchio error escaping).
"""

from __future__ import annotations

import copy
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rasmc.exceptions import RasmcError
from rasmc.results import load_result
from rasmc.robot import Robot
from test_hardening import tiny_result, urdf

SETTINGS = settings(
    max_examples=80,
    deadline=None,
    derandomize=True,  # the same examples on every run: a failure is reproducible
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

BASE = urdf(
    l1_visual='<visual><geometry><mesh filename="package://pkg/part.stl"/></geometry></visual>'
    '<collision><geometry><cylinder radius="0.1" length="1"/></geometry></collision>'
)
ELEMENTS = list(ET.fromstring(BASE).iter())
NASTY = [
    "",
    " ",
    "nan",
    "-nan",
    "inf",
    "-1",
    "0",
    "1e999",
    "-1e-320",
    "abc",
    "0 0",
    "0 0 0",
    "1 2 3 4",
    "0 0 1",
    "../x",
    "package://../x",
    "/",
    "base",
    "l1",
    "l2",
    "j1",
    "revolute",
    "continuous",
    "prismatic",
    "fixed",
    "floating",
    "planar",
    "ü",
    "1,2,3",
]
values = st.one_of(
    st.sampled_from(NASTY),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.text(max_size=8),
)


def _check_load(text: str) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")  # missing meshes warn; that is allowed
        try:
            robot = Robot.from_urdf(text)
        except RasmcError:
            return
    # What rasmc accepts, urdfdom reads whole: it dropped nothing with a complaint.
    assert not [w for w in caught if "urdfdom reported" in str(w.message)]
    # A valid object: its dynamics are finite at the reference posture.
    q = robot.q_reference
    M = robot.mass_matrix(q)
    assert M.shape == (robot.nv, robot.nv)
    assert np.all(np.isfinite(M)) and np.all(np.isfinite(robot.gravity(q)))


@st.composite
def mutated_urdfs(draw) -> str:
    root = copy.deepcopy(ET.fromstring(BASE))
    for _ in range(draw(st.integers(1, 3))):
        elements = list(root.iter())
        el = elements[draw(st.integers(0, len(elements) - 1))]
        kind = draw(st.sampled_from(["attr", "new-attr", "delete", "duplicate", "rename"]))
        if kind == "attr" and el.attrib:
            el.set(draw(st.sampled_from(sorted(el.attrib))), draw(values))
        elif kind == "new-attr":
            el.set(
                draw(st.sampled_from(["name", "type", "xyz", "rpy", "value", "link", "lower"])),
                draw(values),
            )
        elif kind in ("delete", "duplicate") and el is not root:
            parent = next(p for p in root.iter() if el in list(p))
            if kind == "delete":
                parent.remove(el)
            else:
                parent.append(copy.deepcopy(el))
        elif kind == "rename" and el is not root:
            el.tag = draw(st.sampled_from(["link", "joint", "inertial", "limit", "axis", "x"]))
    return ET.tostring(root, encoding="unicode")


@SETTINGS
@given(mutated_urdfs())
def test_mutated_urdf_gives_a_rasmc_error_or_a_valid_robot(text):
    _check_load(text)


@SETTINGS
@given(st.integers(0, len(BASE)), st.integers(0, len(BASE)), st.text(max_size=12))
def test_spliced_urdf_text_gives_a_rasmc_error_or_a_valid_robot(start, stop, insert):
    start, stop = min(start, stop), max(start, stop)
    _check_load(BASE[:start] + insert + BASE[stop:])


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    d = tmp_path_factory.mktemp("saved") / "r"
    tiny_result().save(d)
    return {name: (d / name).read_bytes() for name in ("result.npz", "scenario.json")}


@SETTINGS
@given(
    st.sampled_from(["result.npz", "scenario.json"]),
    st.sampled_from(["truncate", "flip", "overwrite"]),
    st.floats(0.0, 1.0),
    st.binary(min_size=1, max_size=16),
)
def test_damaged_result_files_give_a_rasmc_error_or_the_result(
    tmp_path_factory, saved, name, how, where, junk
):
    d = tmp_path_factory.mktemp("damaged")
    for n, data in saved.items():
        (d / n).write_bytes(data)
    data = bytearray(saved[name])
    at = int(where * (len(data) - 1))
    if how == "truncate":
        data = data[:at]
    elif how == "flip":
        data[at] ^= 0xFF
    else:
        data[at : at + len(junk)] = junk
    (d / name).write_bytes(bytes(data))
    try:
        res = load_result(d)
    except RasmcError:
        return
    assert res.n_steps == res.q.shape[0] == len(res.t)


# ------------------------------------------------------------------ scenarios
def _scenario_bases() -> list[dict]:
    from rasmc.scenario import preset_path
    from rasmc.scenario.load import _read as _read_toml

    return [_read_toml(preset_path(n)) for n in ("paper_example1", "two_link_computed_torque")]


def _key_paths(d: dict, prefix: tuple = ()):
    for k, v in d.items():
        yield (*prefix, k)
        if isinstance(v, dict):
            yield from _key_paths(v, (*prefix, k))


SCALARS = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-3, 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=6),
    st.sampled_from(["abc", "nan", "-1", "../../x", "two_link", "ur5", "sign", "rasmc"]),
)
SCENARIO_VALUES = st.one_of(
    SCALARS,
    st.lists(SCALARS, max_size=4),
    st.dictionaries(st.sampled_from(["a", "name", "q", "kind"]), SCALARS, max_size=2),
)


@settings(SETTINGS, max_examples=60)
@given(st.integers(0, 1), st.data())
def test_mutated_scenario_gives_a_rasmc_error_or_a_buildable_scenario(which, data):
    from rasmc.scenario import load_scenario

    d = copy.deepcopy(_scenario_bases()[which])
    paths = list(_key_paths(d))
    for _ in range(data.draw(st.integers(1, 2))):
        path = data.draw(st.sampled_from(paths))
        node = d
        for key in path[:-1]:
            node = node.get(key) if isinstance(node, dict) else None
        if not isinstance(node, dict):
            continue  # an earlier mutation removed or replaced the parent table
        if data.draw(st.booleans()):
            node[path[-1]] = data.draw(SCENARIO_VALUES)
        else:
            node.pop(path[-1], None)
    try:
        scenario = load_scenario(d)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            objects = scenario.build()
    except RasmcError:
        return
    assert objects.controller.robot.nv == objects.plant.robot.nv


@settings(SETTINGS, max_examples=60)
@given(st.integers(0, 2000), st.integers(0, 2000), st.text(max_size=10))
def test_spliced_scenario_file_gives_a_rasmc_error_or_a_scenario(
    tmp_path_factory, start, stop, insert
):
    from rasmc.scenario import load_scenario, preset_path

    text = preset_path("paper_example1").read_text()
    start, stop = sorted((min(start, len(text)), min(stop, len(text))))
    path = tmp_path_factory.mktemp("toml") / "s.toml"
    path.write_text(text[:start] + insert + text[stop:])
    try:
        scenario = load_scenario(path)
    except RasmcError:
        return
    assert scenario.duration > 0
