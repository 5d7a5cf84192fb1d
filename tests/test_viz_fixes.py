"""Review fixes of the 3D views: what a coloured mesh file puts into the page, the camera of
an exported replay."""

from __future__ import annotations

import base64
import re
import warnings

import numpy as np
import pytest
import umsgpack

import rasmc
from helpers import command_strings
from rasmc import viz
from rasmc.viz.assets import PLACEHOLDER_IMAGE

SECRET_BYTES = b"\x89PNG\r\n\x1a\n SECRET-TEXTURE-BYTES"

# A one-triangle Collada file whose <library_images> names {images}.
COLLADA = """<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_images>{images}</library_images>
  <library_geometries>
    <geometry id="g"><mesh>
      <source id="pos"><float_array id="pa" count="9">0 0 0 0.1 0 0 0 0.1 0</float_array>
        <technique_common><accessor source="#pa" count="3" stride="3">
          <param name="X" type="float"/><param name="Y" type="float"/>
          <param name="Z" type="float"/>
        </accessor></technique_common></source>
      <vertices id="v"><input semantic="POSITION" source="#pos"/></vertices>
      <triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/>
        <p>0 1 2</p></triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n">
    <instance_geometry url="#g"/>
  </node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
"""

# The link's two meshes have a URDF colour: meshcat draws them in it, not in the files' own.
COLOURED_URDF = """<robot name="arm">
  <material name="steel"><color rgba="0.5 0.6 0.7 1"/></material>
  <link name="base"><visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual></link>
  <link name="l1">
    <inertial><mass value="1"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/part.dae"/></geometry>
      <material name="steel"/></visual>
    <visual><geometry><mesh filename="meshes/tri.obj"/></geometry>
      <material name="steel"/></visual>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"""


def _page_text(page: str) -> str:
    """The page with its meshcat commands (base64 msgpack) decoded into their strings."""
    payloads = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"', page)
    decoded = [umsgpack.unpackb(base64.b64decode(p)) for p in payloads]
    text = (
        s.decode("latin-1") if isinstance(s, bytes) else s
        for c in decoded
        for s in command_strings(c)
    )
    return page + "\n".join(text)


@pytest.fixture
def coloured_site(tmp_path):
    """A robot whose coloured Collada names an image outside (absolute), one outside
    (relative), one inside and an inline one; its coloured OBJ names an MTL file outside."""
    outside = tmp_path / "home" / "alice" / "private"
    meshes = tmp_path / "robot" / "meshes"
    outside.mkdir(parents=True)
    meshes.mkdir(parents=True)
    secret = outside / "secret_texture.png"
    secret.write_bytes(SECRET_BYTES)
    (outside / "evil.mtl").write_text("newmtl SECRET_MATERIAL\nKd 1 0 0\n")
    (meshes / "in.png").write_bytes(b"\x89PNG inside")
    relative = "../../home/alice/private/secret_texture.png"
    images = "".join(
        f'<image id="i{k}"><init_from>{name}</init_from></image>'
        for k, name in enumerate([str(secret), relative, "in.png", PLACEHOLDER_IMAGE])
    )
    (meshes / "part.dae").write_text(COLLADA.format(images=images))
    mtl = str(outside / "evil.mtl")
    (meshes / "tri.obj").write_text(f"mtllib {mtl}\nv 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\n")
    urdf = tmp_path / "robot" / "arm.urdf"
    urdf.write_text(COLOURED_URDF)
    return {
        "urdf": urdf,
        "secret": str(secret),
        "relative": relative,
        "mtl": mtl,
        "out": tmp_path / "share" / "arm.html",
    }


def test_a_coloured_collada_or_obj_puts_no_outside_path_into_the_page(coloured_site):
    """Review bug 1: with a URDF <material> the Collada text went into the page unchecked."""
    s = coloured_site
    robot = rasmc.Robot.from_urdf(str(s["urdf"]))
    assert all(obj.overrideMaterial for obj in robot.visual_model.geometryObjects[1:])
    t = np.array([0.0, 0.5])
    q = np.array([[0.0], [0.5]])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = viz.export_html(robot, t, q, s["out"], q_desired=q)
    text = _page_text(out.read_text(encoding="utf-8"))
    for needle in ("secret_texture", "alice/private", "evil.mtl", "SECRET"):
        assert needle not in text, needle
    messages = [str(w.message) for w in caught if issubclass(w.category, viz.AssetPathWarning)]
    for ref in (s["secret"], s["relative"], s["mtl"]):
        assert any(repr(ref) in m for m in messages), (ref, messages)
    left = [ref for ref, _ in out.summary.left_out]
    assert sorted(left) == sorted([s["secret"], s["relative"], s["mtl"]])
    # The URDF colour replaces the file's materials: no image or MTL file is read at all,
    # not even the one inside; the inside and inline references go too (the browser would
    # otherwise ask for in.png beside the page).
    assert out.summary.textures == [] and out.summary.materials == []
    assert [f.path.name for f in out.summary.meshes] == ["part.dae", "tri.obj"]
    assert "in.png" not in text


# ------------------------------------------------------------------ the camera
def _pinhole_ndc(points, eye, target, fov_deg, aspect):
    """Normalised device coordinates ``(M, 2)`` of world points ``(M, 3)`` seen by a camera
    at ``eye`` looking at ``target``, world z up, vertical field of view ``fov_deg``; and the
    depths along the view axis (a point is in view if both coordinates are in [-1, 1] and its
    depth is positive)."""
    f = (target - eye) / np.linalg.norm(target - eye)
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    rel = np.asarray(points, float) - eye
    depth = rel @ f
    tan_v = np.tan(np.radians(fov_deg) / 2)
    ndc = np.column_stack([(rel @ r) / (depth * tan_v * aspect), (rel @ u) / (depth * tan_v)])
    return ndc, depth


def _box_corners(lo, hi):
    return np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )


@pytest.mark.parametrize("aspect", [4 / 3, 1.0, 0.6])
def test_the_camera_view_holds_the_bounding_box_of_a_tall_arm(aspect):
    """The view is centred on the points' bounding box and sees all of it, for landscape and
    portrait pages (projected with a pinhole camera built here, not meshcat's)."""
    from rasmc.viz.scene import CAMERA_FOV, _camera_view

    rng = np.random.default_rng(3)
    # A tall arm away from the origin: 0.2 m wide, 1.2 m high, standing at (0.5, 0.3, 0).
    pts = np.array([0.5, 0.3, 0.0])[:, None] + rng.uniform(0, 1, (3, 200)) * [[0.2], [0.2], [1.2]]
    view = _camera_view(pts)
    lo, hi = pts.min(axis=1), pts.max(axis=1)
    assert np.allclose(view.target, (lo + hi) / 2)
    eye = view.position(CAMERA_FOV, aspect)
    ndc, depth = _pinhole_ndc(_box_corners(lo, hi), eye, view.target, CAMERA_FOV, aspect)
    assert np.all(depth > 0) and np.all(np.abs(ndc) <= 1.0), ndc
    assert np.max(np.abs(ndc)) > 0.4  # and the box is not a speck in the middle
    # About the origin (the live viewer, whose orbit centre cannot move) all is seen too.
    origin = _camera_view(pts, target=np.zeros(3))
    ndc0, depth0 = _pinhole_ndc(
        _box_corners(lo, hi), origin.position(CAMERA_FOV, aspect), np.zeros(3), CAMERA_FOV, aspect
    )
    assert np.all(depth0 > 0) and np.all(np.abs(ndc0) <= 1.0), ndc0


def _mesh_box(robot, qs):
    """Bounding box ``(lo, hi)`` [m] of every visual mesh vertex over the configurations."""
    import pinocchio as pin

    model, data = robot.model, robot.model.createData()
    gm = robot.visual_model
    gd = pin.GeometryData(gm)
    found = []
    for q in qs:
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, gm, gd)
        for k, obj in enumerate(gm.geometryObjects):
            v = np.asarray(obj.geometry.vertices())
            found.append(v @ gd.oMg[k].rotation.T + gd.oMg[k].translation)
    found = np.vstack(found)
    return found.min(axis=0), found.max(axis=0)


@pytest.mark.viewer
@pytest.mark.parametrize("size", [(400, 300), (300, 400)])
def test_the_exported_replay_frames_a_tall_arm(panda, tmp_path, size):
    """Review bug 2: the page looked at the world origin and cut off the Panda's top. In the
    browser, the corners of the box around every mesh vertex over the motion project into
    the view, and the box's centre near the middle."""
    from _browser import Browser

    q0 = panda.q_reference
    q_up = np.zeros(panda.nq)  # upright: the arm's tallest pose
    t = np.array([0.0, 0.2])
    qs = np.array([q0, q_up])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = viz.export_html(panda, t, qs, tmp_path / "panda.html", compact_meshes=True)
    lo, hi = _mesh_box(panda, qs)
    assert hi[2] > 1.0  # a tall arm indeed
    points = np.vstack([_box_corners(lo, hi), (lo + hi) / 2]).tolist()
    with Browser(*size, timeout=60) as browser:
        browser.navigate(out.resolve().as_uri())
        browser.wait_for(
            "document.documentElement.getAttribute('data-rasmc-ready') === '1'",
            timeout=90,
            what="the page's scene",
        )
        browser.next_frames()
        ndc = np.array(
            browser.evaluate(
                "(function () { var c = window.rasmc.viewer.camera; c.updateMatrixWorld(true);"
                " var V = c.position.constructor;"
                f" return {points}.map(function (p) {{"
                " return new V(p[0], p[2], -p[1]).project(c).toArray(); }); })()"
            )
        )
    corners, centre = ndc[:8], ndc[8]
    assert np.all(np.abs(corners[:, :2]) <= 1.0), corners  # inside the view
    assert np.all(np.abs(corners[:, 2]) < 1.0)  # between the near and far planes
    assert np.max(np.abs(corners[:, :2])) > 0.4  # not a speck
    assert np.all(np.abs(centre[:2]) < 0.15), centre
