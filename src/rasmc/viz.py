"""3D views of a robot and its motion in meshcat: a live viewer and offline HTML replays.

Two ways to look at a motion ``q(t)`` (and the desired ``q_d(t)`` as a translucent
"ghost" robot overlaid on the actual one, with the end-effector paths of both as lines):

* :class:`Viewer` starts a meshcat server on the loopback interface (``127.0.0.1``) and
  drives it live: :meth:`Viewer.show` places the robot, :meth:`Viewer.play` replays a
  trajectory at real time (or ``speed`` times faster), :meth:`Viewer.animate` hands the
  whole motion to the browser as a meshcat animation (with play / pause / time scrubber).
  Use it as a context manager so the server process ends with the block.
* :func:`export_html` writes one self-contained HTML file (meshcat's JavaScript, the
  meshes and the animation embedded; nothing is fetched from the network) that replays
  the motion offline in any browser. The file's URL can carry a time: ``file.html#t=1.5``
  opens the replay paused at 1.5 s after the start of the motion.

In a Jupyter notebook, ``viewer.jupyter_cell()`` embeds the live viewer and
:func:`inline_html` embeds an exported file. :func:`replay` is the entry point of the
command line (``rasmc viz RESULT_DIR [--html FILE]``).

Trajectory arrays everywhere: ``t`` shape ``(N,)`` [s], non-decreasing; ``q`` and
``q_desired`` shape ``(N, nq)`` (radians for revolute joints, metres for prismatic ones).
"""

from __future__ import annotations

import base64
import contextlib
import html as _html
import os
import queue
import re
import subprocess
import sys
import threading
import time
import warnings
import weakref
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from rasmc.exceptions import ConfigurationError, ShapeError, VisualizationError

if TYPE_CHECKING:  # pragma: no cover
    from rasmc.robot import Robot

__all__ = [
    "ACTUAL_PATH_COLOR",
    "DEFAULT_FPS",
    "DESIRED_PATH_COLOR",
    "GHOST_COLOR",
    "HOST",
    "Viewer",
    "export_html",
    "inline_html",
    "replay",
]

#: The only interface the meshcat server started by :class:`Viewer` listens on.
HOST = "127.0.0.1"
#: Default frame rate [frames/s] of :func:`export_html` keyframes and of :meth:`Viewer.play`.
DEFAULT_FPS = 30.0
#: RGBA colour of the desired-motion ghost robot (components in [0, 1]).
GHOST_COLOR = (0.1, 0.85, 0.35, 0.35)
#: RGB colour of the actual end-effector path.
ACTUAL_PATH_COLOR = (0.95, 0.3, 0.05)
#: RGB colour of the desired end-effector path.
DESIRED_PATH_COLOR = (0.05, 0.65, 0.2)

_ACTUAL = "actual"
_DESIRED = "desired"
_PATHS = "paths"
_MAX_PATH_POINTS = 5000
_SEND_TIMEOUT_MS = 30_000

# The meshcat server, run as ``python -c _SERVER_CODE``. It is meshcat's own
# ZMQWebSocketBridge with two changes: the web server listens on 127.0.0.1 only (meshcat
# 0.3.2 binds the HTTP/WebSocket port on every interface), and one extra request,
# ``rasmc_clients``, answers how many browsers are connected. The process ends by itself
# if the Python process that started it goes away.
_SERVER_CODE = r"""
import os, sys, threading, time
from meshcat.servers.zmqserver import ZMQWebSocketBridge

HOST = "127.0.0.1"


class LoopbackBridge(ZMQWebSocketBridge):
    def make_app(self):
        app = super().make_app()
        listen = app.listen

        def listen_on_loopback(port, **kwargs):
            kwargs["address"] = HOST
            return listen(port, **kwargs)

        app.listen = listen_on_loopback
        return app

    def handle_zmq(self, frames):
        if frames[0] == b"rasmc_clients":
            self.zmq_socket.send(str(len(self.websocket_pool)).encode())
        else:
            super().handle_zmq(frames)


def watch_parent(parent):
    while os.getppid() == parent:
        time.sleep(0.5)
    os._exit(0)


threading.Thread(target=watch_parent, args=(os.getppid(),), daemon=True).start()
bridge = LoopbackBridge(host=HOST)
print("zmq_url=" + bridge.zmq_url, flush=True)
print("web_url=" + bridge.web_url, flush=True)
sys.stdout = open(os.devnull, "w")
bridge.run()
"""

# Inserted into meshcat's static HTML between its library and its scene commands. It counts
# the scene commands as the viewer handles them; once all are in, it (re)starts the
# animation from t = 0, or, if the URL ends with ``#t=SECONDS``, pauses it at that time.
# ``window.rasmc`` then offers seek(t) / play() / pause() and the animation's duration.
_HOOK_JS = """<script>
(function () {
  "use strict";
  var expected = %(expected)d;
  var handled = 0;
  var proto = MeshCat.Viewer.prototype;
  var handle = proto.handle_command_bytearray;
  proto.handle_command_bytearray = function (bytes) {
    handle.call(this, bytes);
    handled += 1;
    if (handled === expected) { ready(this); }
  };
  function hashTime() {
    var m = /(?:^#|&)t=([-+0-9.eE]+)/.exec(window.location.hash);
    var t = m ? parseFloat(m[1]) : NaN;
    return isFinite(t) ? t : null;
  }
  function seek(viewer, t) {
    var animator = viewer.animator;
    var time = Math.max(0, Math.min(animator.duration, t));
    animator.play();
    animator.pause();
    animator.seek(time);
    animator.display_progress(time);
  }
  function start(viewer) {
    var t = hashTime();
    if (t === null) {
      viewer.animator.reset();
      viewer.animator.play();
    } else {
      seek(viewer, t);
    }
  }
  function ready(viewer) {
    start(viewer);
    window.addEventListener("hashchange", function () { start(viewer); });
    window.rasmc = {
      viewer: viewer,
      duration: viewer.animator.duration,
      seek: function (t) { seek(viewer, t); },
      play: function () { viewer.animator.play(); },
      pause: function () { viewer.animator.pause(); }
    };
    document.documentElement.setAttribute("data-rasmc-ready", "1");
  }
})();
</script>
"""


# ---------------------------------------------------------------------------- inputs
def _as_times(t: Any) -> np.ndarray:
    arr = np.asarray(t, dtype=float)
    if arr.ndim != 1 or arr.shape[0] < 1:
        raise ShapeError(
            f"t has shape {arr.shape}; it must be a 1-D array of N >= 1 sample times [s], "
            "shape (N,)."
        )
    if not np.all(np.isfinite(arr)):
        raise ConfigurationError("t holds NaN or infinite values; sample times must be finite.")
    if np.any(np.diff(arr) < 0):
        k = int(np.argmax(np.diff(arr) < 0))
        raise ConfigurationError(
            f"t must be non-decreasing; t[{k + 1}] = {arr[k + 1]} < t[{k}] = {arr[k]}."
        )
    return arr


def _as_configurations(robot: Robot, x: Any, n: int, what: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.shape != (n, robot.nq):
        hint = ""
        if arr.shape == (robot.nq, n) and n != robot.nq:
            hint = " (it looks transposed: rows are samples, columns are coordinates)"
        raise ShapeError(
            f"{what} has shape {arr.shape}; it must be (N, nq) = ({n}, {robot.nq}): one "
            f"configuration of {robot.name!r} per sample time of t{hint}."
        )
    if not np.all(np.isfinite(arr)):
        bad = int(np.argmax(~np.all(np.isfinite(arr), axis=1)))
        raise ConfigurationError(f"{what}[{bad}] holds NaN or infinite values.")
    return arr


def _check_trajectory(
    robot: Robot, t: Any, q: Any, q_desired: Any = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Validate ``t (N,)``, ``q (N, nq)`` and optional ``q_desired (N, nq)``."""
    times = _as_times(t)
    n = times.shape[0]
    qs = _as_configurations(robot, q, n, "q")
    qd = None if q_desired is None else _as_configurations(robot, q_desired, n, "q_desired")
    return times, qs, qd


def _as_configuration(robot: Robot, q: Any, what: str) -> np.ndarray:
    arr = np.asarray(q, dtype=float)
    if arr.shape != (robot.nq,):
        raise ShapeError(f"{what} has shape {arr.shape}; {robot.name!r} needs shape ({robot.nq},).")
    if not np.all(np.isfinite(arr)):
        raise ConfigurationError(f"{what} holds NaN or infinite values.")
    return arr


def _positive(value: float, what: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(f"{what} must be a positive number, not {value!r}.") from exc
    if not np.isfinite(v) or v <= 0:
        raise ConfigurationError(f"{what} must be a positive finite number, not {value!r}.")
    return v


def _frame_times(duration: float, fps: float) -> np.ndarray:
    """Keyframe times [s] from 0 to ``duration`` at ``fps``, the last one at ``duration``."""
    count = int(np.floor(duration * fps + 1e-9)) + 1
    times = np.arange(count) / fps
    if duration - times[-1] > 1e-9:
        times = np.append(times, duration)
    return times


def _interpolate(model: pin.Model, t: np.ndarray, q: np.ndarray, s: float) -> np.ndarray:
    """Configuration at time ``s`` [s] (clamped to ``[t[0], t[-1]]``), on the manifold."""
    if t.shape[0] == 1 or s <= t[0]:
        return q[0]
    if s >= t[-1]:
        return q[-1]
    i = int(np.searchsorted(t, s, side="right")) - 1
    i = min(max(i, 0), t.shape[0] - 2)
    dt = t[i + 1] - t[i]
    alpha = 0.0 if dt <= 0 else (s - t[i]) / dt
    return pin.interpolate(model, q[i], q[i + 1], float(alpha))


# ------------------------------------------------------------------- scene objects
def _rgb_int(rgb: Any) -> int:
    r, g, b = (int(round(255 * float(np.clip(c, 0.0, 1.0)))) for c in list(rgb)[:3])
    return (r << 16) | (g << 8) | b


def _node_name(name: str) -> str:
    """A meshcat path component: no ``/`` (the path separator), never empty."""
    cleaned = re.sub(r"[/\s]+", "_", str(name)).strip("_")
    return cleaned or "robot"


def _column_major(matrix: np.ndarray) -> list[float]:
    return [float(x) for x in np.asarray(matrix, float).T.flatten()]


@dataclass
class _Part:
    """One visual geometry of the robot as placed in the scene."""

    name: str  # node name under the robot's actual/desired groups
    index: int  # index in robot.visual_model.geometryObjects
    joint: int  # parent joint (0: fixed to the world)


def _import_meshcat():
    """Import meshcat (lazily, so ``import rasmc`` stays light), quieting its import warnings.

    meshcat 0.3.2 imports ``zmq.eventloop.ioloop``, which pyzmq >= 17 flags as deprecated.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat
        import meshcat.animation
        import meshcat.geometry
        import meshcat.visualizer
    return meshcat


def _scene_element_types():
    """The scene element classes, built on meshcat's."""
    mg = _import_meshcat().geometry

    class Shape(mg.Mesh):
        """A mesh whose object matrix (a fixed transform in the node frame) is explicit."""

        def __init__(self, geometry, material, matrix: np.ndarray) -> None:
            super().__init__(geometry, material)
            self.intrinsic = np.asarray(matrix, float)

        def lower(self) -> dict:
            data = super().lower()
            data["object"]["matrix"] = _column_major(self.intrinsic)
            return data

    class MeshFileGeometry(mg.Geometry):
        """A mesh file (obj/dae/stl) merged into one geometry; the material is ours."""

        def __init__(self, contents, mesh_format: str) -> None:
            super().__init__()
            self.contents = contents
            self.mesh_format = mesh_format

        def lower(self, object_data) -> dict:
            return {
                "type": "_meshfile_geometry",
                "uuid": self.uuid,
                "format": self.mesh_format,
                "data": self.contents,
            }

    class ColladaObject(mg.Mesh):
        """A Collada file shown with its own materials (and embedded textures)."""

        def __init__(self, text: str, resources: dict[str, str], matrix: np.ndarray) -> None:
            mg.SceneElement.__init__(self)
            self.text = text
            self.resources = resources
            self.intrinsic = np.asarray(matrix, float)

        def lower(self) -> dict:
            return {
                "metadata": {"version": 4.5, "type": "Object"},
                "geometries": [],
                "materials": [],
                "object": {
                    "uuid": self.uuid,
                    "type": "_meshfile_object",
                    "format": "dae",
                    "data": self.text,
                    "resources": self.resources,
                    "matrix": _column_major(self.intrinsic),
                },
            }

    return mg, Shape, MeshFileGeometry, ColladaObject


_Y_TO_Z = np.array(  # three.js cylinders and cones run along y; coal's along z
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)
_IMAGE_MIME = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}


def _collada_resources(path: Path) -> dict[str, str]:
    """Textures a Collada file names, as data URIs keyed by the name used in the file."""
    out: dict[str, str] = {}
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return out
    for element in root.iter():
        if element.tag.endswith("library_images"):
            for init in element.iter():
                if init.tag.endswith("init_from") and init.text:
                    name = init.text.strip()
                    image = Path(name) if Path(name).is_absolute() else path.parent / name
                    mime = _IMAGE_MIME.get(image.suffix.lower())
                    if mime and image.is_file():
                        data = base64.b64encode(image.read_bytes()).decode("ascii")
                        out[name] = f"data:{mime};base64,{data}"
    return out


def _triangles(geometry) -> tuple[np.ndarray, np.ndarray] | None:
    """Vertices ``(V, 3)`` and triangles ``(T, 3)`` of a coal BVH or convex mesh."""
    import coal

    if isinstance(geometry, coal.BVHModelBase):
        vertices = np.asarray(geometry.vertices(), dtype=np.float32)
        tri = geometry.tri_indices
        faces = [tri(k) for k in range(geometry.num_tris)]
    elif isinstance(geometry, coal.ConvexBase):
        vertices = np.asarray(geometry.points(), dtype=np.float32)
        poly = geometry.polygons
        faces = [poly(k) for k in range(geometry.num_polygons)]
    else:
        return None
    if vertices.size == 0 or not faces:
        return None
    triangles = np.array([[f[0], f[1], f[2]] for f in faces], dtype=np.uint32)
    return vertices, triangles


class _SceneBuilder:
    """Turns a robot's visual GeometryObjects into meshcat objects (cached per part)."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.mg, self.Shape, self.MeshFileGeometry, self.ColladaObject = _scene_element_types()
        self._triangle_cache: dict[int, tuple[np.ndarray, np.ndarray] | None] = {}
        self.parts: list[_Part] = []
        model = robot.visual_model
        used: set[str] = set()
        if model is not None:
            for i, obj in enumerate(model.geometryObjects):
                name = _node_name(obj.name)
                while name in used:
                    name += "_"
                used.add(name)
                self.parts.append(_Part(name=name, index=i, joint=int(obj.parentJoint)))
        if not self.parts:
            warnings.warn(
                f"Robot {robot.name!r} has no visual geometry (missing meshes?): the 3D view "
                "shows only the end-effector paths.",
                UserWarning,
                stacklevel=3,
            )

    def material(self, rgba: Any):
        rgba = np.asarray(rgba, float).ravel()
        opacity = float(rgba[3]) if rgba.size > 3 else 1.0
        extra = {} if opacity >= 1.0 else {"depthWrite": False}
        return self.mg.MeshPhongMaterial(
            color=_rgb_int(rgba), opacity=opacity, transparent=opacity < 1.0, **extra
        )

    def compact_mesh(self, part: _Part, material):
        """The already loaded triangles (scale applied) as a binary triangle mesh."""
        if part.index not in self._triangle_cache:
            geom = self.robot.visual_model.geometryObjects[part.index].geometry
            self._triangle_cache[part.index] = _triangles(geom)
        tri = self._triangle_cache[part.index]
        if tri is None:
            return None
        return self.Shape(self.mg.TriangularMeshGeometry(*tri), material, np.eye(4))

    def primitive(self, geom, material):
        import coal

        mg = self.mg
        if isinstance(geom, coal.Sphere):
            return self.Shape(mg.Sphere(float(geom.radius)), material, np.eye(4))
        if isinstance(geom, coal.Box):
            return self.Shape(mg.Box([float(x) for x in 2 * geom.halfSide]), material, np.eye(4))
        if isinstance(geom, coal.Cylinder):
            cyl = mg.Cylinder(2 * float(geom.halfLength), float(geom.radius))
            return self.Shape(cyl, material, _Y_TO_Z)
        if isinstance(geom, coal.Cone):
            # three.js cones point to +y (the apex is the top); coal's apex is at +z.
            cone = mg.Cylinder(
                2 * float(geom.halfLength), radiusTop=0.0, radiusBottom=float(geom.radius)
            )
            return self.Shape(cone, material, _Y_TO_Z)
        if isinstance(geom, coal.Capsule):
            return self.Shape(
                mg.TriangularMeshGeometry(
                    *_capsule(float(geom.radius), 2 * float(geom.halfLength))
                ),
                material,
                np.eye(4),
            )
        if isinstance(geom, coal.Ellipsoid):
            return self.Shape(mg.Sphere(1.0), material, np.diag([*map(float, geom.radii), 1.0]))
        return None

    def mesh_file(self, obj, material, keep_file_materials: bool):
        path = Path(obj.meshPath)
        suffix = path.suffix.lower()
        scale = np.diag([*np.asarray(obj.meshScale, float).ravel()[:3], 1.0])
        if not path.is_file() or suffix not in (".dae", ".stl", ".obj"):
            return None
        if suffix == ".dae":
            text = path.read_text(errors="replace")
            if keep_file_materials and not obj.overrideMaterial:
                return self.ColladaObject(text, _collada_resources(path), scale)
            return self.Shape(self.MeshFileGeometry(text, "dae"), material, scale)
        if suffix == ".obj":
            return self.Shape(
                self.MeshFileGeometry(path.read_text(errors="replace"), "obj"), material, scale
            )
        stl = self.mg.StlMeshGeometry.from_file(str(path))
        return self.Shape(self.MeshFileGeometry(stl.contents, "stl"), material, scale)

    def scene_object(self, part: _Part, rgba: Any | None, compact: bool):
        """The meshcat object of ``part``: own colours if ``rgba`` is None, else ``rgba``."""
        import coal

        obj = self.robot.visual_model.geometryObjects[part.index]
        material = self.material(obj.meshColor if rgba is None else rgba)
        geom = obj.geometry
        try:
            if isinstance(geom, coal.ShapeBase) and not isinstance(geom, coal.ConvexBase):
                shape = self.primitive(geom, material)
                if shape is not None:
                    return shape
            if compact:
                shape = self.compact_mesh(part, material)
                if shape is not None:
                    return shape
            if obj.meshPath:
                shape = self.mesh_file(obj, material, keep_file_materials=rgba is None)
                if shape is not None:
                    return shape
            shape = self.compact_mesh(part, material)
            if shape is not None:
                return shape
        except (OSError, ValueError, RuntimeError) as exc:
            warnings.warn(
                f"Could not load the visual geometry {obj.name!r} of {self.robot.name!r}: "
                f"{exc}. It is left out of the view.",
                UserWarning,
                stacklevel=3,
            )
            return None
        warnings.warn(
            f"The visual geometry {obj.name!r} of {self.robot.name!r} "
            f"({type(geom).__name__}, mesh {obj.meshPath!r}) cannot be shown in meshcat; "
            "it is left out of the view.",
            UserWarning,
            stacklevel=3,
        )
        return None


def _capsule(radius: float, length: float, n: int = 24, m: int = 8):
    """Vertices and triangles of a capsule along z: a cylinder with hemispherical ends."""
    rings = []
    for cap, sign in ((range(m, -1, -1), -1.0), (range(0, m + 1), 1.0)):
        for k in cap:
            phi = 0.5 * np.pi * k / m
            rings.append((radius * np.cos(phi), sign * (0.5 * length + radius * np.sin(phi))))
    theta = 2 * np.pi * np.arange(n) / n
    vertices = np.array(
        [[r * np.cos(a), r * np.sin(a), z] for (r, z) in rings for a in theta], dtype=np.float32
    )
    faces = []
    for i in range(len(rings) - 1):
        for j in range(n):
            a, b = i * n + j, i * n + (j + 1) % n
            c, d = a + n, b + n
            faces += [[a, b, d], [a, d, c]]
    return vertices, np.array(faces, dtype=np.uint32)


# --------------------------------------------------------------------- kinematics
class _Kinematics:
    """Placements of the visual geometries and of the end-effector frame."""

    def __init__(self, robot: Robot, frame: str) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.frame_id = robot.frame_id(frame)
        self.geom_model = robot.visual_model if robot.visual_model is not None else None
        self.geom_data = None if self.geom_model is None else pin.GeometryData(self.geom_model)

    def placements(self, q: np.ndarray) -> list[np.ndarray]:
        """Homogeneous transforms ``(4, 4)`` of every visual geometry at ``q``."""
        pin.forwardKinematics(self.model, self.data, q)
        if self.geom_model is None:
            return []
        pin.updateGeometryPlacements(self.model, self.data, self.geom_model, self.geom_data)
        return [np.array(m.homogeneous) for m in self.geom_data.oMg]

    def tool_path(self, qs: np.ndarray) -> np.ndarray:
        """End-effector positions ``(3, N)`` [m] of the configurations ``qs`` ``(N, nq)``."""
        out = np.empty((3, qs.shape[0]))
        for k, q in enumerate(qs):
            pin.forwardKinematics(self.model, self.data, q)
            out[:, k] = pin.updateFramePlacement(self.model, self.data, self.frame_id).translation
        return out

    def key_points(self, qs: np.ndarray) -> np.ndarray:
        """Joint origins and the end-effector, ``(3, M)`` [m], over the configurations."""
        pts = []
        for q in qs:
            pin.forwardKinematics(self.model, self.data, q)
            pts += [np.array(m.translation) for m in self.data.oMi]
            pts.append(pin.updateFramePlacement(self.model, self.data, self.frame_id).translation)
        return np.array(pts).T


def _camera_position(points: np.ndarray) -> np.ndarray:
    """A world camera position [m] that frames ``points`` ``(3, M)`` seen from the origin.

    meshcat 0.3.2 orbits around the world origin, so the camera looks there. A planar arm is
    seen square-on (along the normal of its plane); any other arm from an oblique view.
    """
    pts = np.asarray(points, float)
    radius = max(float(np.max(np.linalg.norm(pts, axis=0))), 0.3) if pts.size else 1.0
    direction = np.array([1.0, -1.6, 0.8])
    centred = pts - pts.mean(axis=1, keepdims=True)
    if pts.shape[1] >= 3:
        _, s, vt = np.linalg.svd(centred.T, full_matrices=False)
        if s[0] > 1e-9 and s[-1] < 0.05 * s[0]:
            normal = vt[-1]
            if normal @ np.array([0.1, -1.0, 0.3]) < 0:
                normal = -normal
            direction = normal + np.array([0.0, 0.0, 0.25])
    direction = direction / np.linalg.norm(direction)
    return 1.5 * radius * direction


def _path_points(points: np.ndarray) -> np.ndarray:
    if points.shape[1] <= _MAX_PATH_POINTS:
        return points
    keep = np.unique(np.linspace(0, points.shape[1] - 1, _MAX_PATH_POINTS).round().astype(int))
    return points[:, keep]


# ------------------------------------------------------------------------ server
def _stop_process(proc: subprocess.Popen | None) -> None:
    if proc is None or proc.poll() is not None:
        return
    proc.terminate()
    try:
        proc.wait(timeout=3)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=3)


def _read_urls(proc: subprocess.Popen, timeout: float) -> tuple[str, str, threading.Thread]:
    """Read ``zmq_url=...`` and ``web_url=...`` from the server's stdout within ``timeout``.

    Returns the two URLs and the thread that reads the pipe (it ends with the process).
    """
    lines: queue.Queue[str | None] = queue.Queue()

    def reader() -> None:
        assert proc.stdout is not None
        for raw in iter(proc.stdout.readline, b""):
            lines.put(raw.decode("utf-8", "replace").strip())
        lines.put(None)

    thread = threading.Thread(target=reader, name="meshcat-server-stdout", daemon=True)
    thread.start()
    urls: dict[str, str] = {}
    deadline = time.monotonic() + timeout
    while len(urls) < 2:
        try:
            line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            break
        if line is None:
            break
        key, _, value = line.partition("=")
        if key in ("zmq_url", "web_url"):
            urls[key] = value
    if len(urls) < 2:
        raise TimeoutError
    return urls["zmq_url"], urls["web_url"], thread


class Viewer:
    """A live meshcat view of a robot, on a server that listens on 127.0.0.1 only.

    The actual robot is drawn with its own colours; the desired motion appears as a
    translucent ghost (:data:`GHOST_COLOR`) once a desired configuration is given; the
    end-effector paths are lines (:data:`ACTUAL_PATH_COLOR`, :data:`DESIRED_PATH_COLOR`).

    Example::

        with Viewer(robot) as viewer:
            print(viewer.url())              # open it in a browser
            viewer.wait_for_browser(60)
            viewer.play(t, q, q_desired, speed=0.5)

    Args:
        robot: The robot to show (its ``visual_model`` supplies the geometry).
        frame: Name of the frame whose path is drawn. Default:
            ``robot.end_effector_frame()``.
        zmq_url: Connect to an already running meshcat server (e.g. ``meshcat-server``)
            at this ZeroMQ URL instead of starting one; that server is left running on
            :meth:`close`.
        compact_meshes: Send meshes as binary triangle arrays (one colour per part) rather
            than the mesh files with their own materials. Smaller, plainer.
        ghost_color: RGBA colour of the desired-motion ghost, components in [0, 1].
        startup_timeout: Seconds to wait for the server to start.

    Raises:
        VisualizationError: the server could not be started or reached.
        UnknownJointError: ``frame`` is not a frame of the robot.
    """

    def __init__(
        self,
        robot: Robot,
        *,
        frame: str | None = None,
        zmq_url: str | None = None,
        compact_meshes: bool = False,
        ghost_color: tuple[float, float, float, float] = GHOST_COLOR,
        startup_timeout: float = 20.0,
    ) -> None:
        self.robot = robot
        self.frame = frame if frame is not None else robot.end_effector_frame()
        self._kin = _Kinematics(robot, self.frame)  # validates the frame name
        self._builder = _SceneBuilder(robot)
        self.compact_meshes = bool(compact_meshes)
        self.ghost_color = tuple(float(c) for c in ghost_color)
        self._proc: subprocess.Popen | None = None
        self._stderr = None
        self._vis = None
        self._closed = False
        self._loaded: set[str] = set()
        self._root_name = _node_name(robot.name)
        self._reader: threading.Thread | None = None
        try:
            if zmq_url is None:
                zmq_url = self._start_server(startup_timeout)
            self._connect(zmq_url)
            self._load(_ACTUAL)
            q0 = robot.q_reference if robot.q_reference.shape == (robot.nq,) else robot.neutral()
            self._place(_ACTUAL, self._kin.placements(q0))
            self._set_camera(self._kin.key_points(q0[None, :]))
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ lifetime
    def _start_server(self, timeout: float) -> str:
        import tempfile

        self._stderr = tempfile.TemporaryFile()
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-u", "-c", _SERVER_CODE],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=self._stderr,
                start_new_session=True,
            )
        except OSError as exc:
            raise VisualizationError(f"Could not start the meshcat server: {exc}.") from exc
        # Ends the server if this Viewer is garbage-collected or Python exits unclosed.
        self._finalizer = weakref.finalize(self, _stop_process, self._proc)
        try:
            zmq_url, self._web_url, self._reader = _read_urls(self._proc, timeout)
        except TimeoutError:
            _stop_process(self._proc)
            self._stderr.seek(0)
            tail = self._stderr.read().decode("utf-8", "replace")[-2000:]
            raise VisualizationError(
                f"The meshcat server did not start within {timeout:g} s "
                f"(exit code {self._proc.poll()}). Its error output:\n{tail}"
            ) from None
        return zmq_url

    def _connect(self, zmq_url: str) -> None:
        """Connect a meshcat window (one REQ socket, with timeouts) to the server."""
        import zmq

        meshcat = _import_meshcat()
        # meshcat's ViewerWindow.__init__ would open a second socket and leave the first
        # one unclosed; the window is set up here with the same attributes instead.
        window = meshcat.visualizer.ViewerWindow.__new__(meshcat.visualizer.ViewerWindow)
        window.server_proc = self._proc
        window.zmq_url = zmq_url

        def connect() -> None:
            window.connect_zmq()
            for option in (zmq.RCVTIMEO, zmq.SNDTIMEO):
                window.zmq_socket.setsockopt(option, _SEND_TIMEOUT_MS)
            window.zmq_socket.setsockopt(zmq.LINGER, 0)

        try:
            connect()
            if self._proc is None:  # someone else's server: ask it for its web URL
                self._web_url = window.request_web_url()
                # As meshcat does: reconnect after asking, or the server's replies stall.
                window.zmq_socket.close(linger=0)
                connect()
        except zmq.ZMQError as exc:
            with contextlib.suppress(AttributeError):
                window.zmq_socket.close(linger=0)
            raise VisualizationError(
                f"Could not reach the meshcat server at {zmq_url}: {exc}."
            ) from exc
        window.web_url = self._web_url
        self._zmq_url = zmq_url
        self._vis = meshcat.Visualizer(window=window)

    def close(self) -> None:
        """Close the connection and end the server process this viewer started."""
        if self._closed:
            return
        self._closed = True
        if self._vis is not None:
            with contextlib.suppress(Exception):
                self._vis.window.zmq_socket.close(linger=0)
        _stop_process(self._proc)
        if self._reader is not None and self._proc is not None and self._proc.stdout is not None:
            self._reader.join(timeout=2)  # it ends at the pipe's end of file
            if not self._reader.is_alive():
                self._proc.stdout.close()
        if self._stderr is not None:
            self._stderr.close()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self._closed else self.url()
        return f"Viewer({self.robot.name!r}, {state})"

    # ----------------------------------------------------------------- accessors
    def url(self) -> str:
        """The viewer's web page, ``http://127.0.0.1:PORT/static/``."""
        return self._web_url

    @property
    def zmq_url(self) -> str:
        """ZeroMQ URL of the server (``tcp://127.0.0.1:PORT``)."""
        return self._zmq_url

    @property
    def server_pid(self) -> int | None:
        """PID of the server process started by this viewer (None if it connected to one)."""
        return None if self._proc is None else self._proc.pid

    @property
    def visualizer(self):
        """The underlying ``meshcat.Visualizer`` (scene root ``/meshcat``)."""
        self._check_open()
        return self._vis

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has been called."""
        return self._closed

    def _check_open(self) -> None:
        if self._closed:
            raise VisualizationError("The viewer is closed; create a new Viewer.")

    @contextlib.contextmanager
    def _guard(self, what: str) -> Iterator[None]:
        self._check_open()
        import zmq

        try:
            yield
        except zmq.ZMQError as exc:
            alive = "" if self._proc is None or self._proc.poll() is None else " (it has exited)"
            raise VisualizationError(
                f"meshcat server at {self._zmq_url} did not answer while {what}{alive}: {exc}."
            ) from exc

    def _node(self, *names: str):
        return self._vis[self._root_name + "/" + "/".join(names)]

    # ---------------------------------------------------------------- browsers
    def browser_count(self) -> int:
        """Number of browser pages connected to the server (only for its own server)."""
        if self._proc is None:
            raise VisualizationError(
                "browser_count() needs the server started by this Viewer (zmq_url was given)."
            )
        with self._guard("counting browsers"):
            sock = self._vis.window.zmq_socket
            sock.send(b"rasmc_clients")
            return int(sock.recv().decode())

    def wait_for_browser(self, timeout: float | None = 60.0) -> None:
        """Block until a browser shows the viewer's page.

        Args:
            timeout: Seconds to wait; None waits for ever.

        Raises:
            VisualizationError: no browser connected within ``timeout``.
        """
        if self._proc is None:  # someone else's server: meshcat's own blocking wait
            with self._guard("waiting for a browser"):
                self._vis.wait()
            return
        deadline = None if timeout is None else time.monotonic() + float(timeout)
        while self.browser_count() == 0:
            if deadline is not None and time.monotonic() > deadline:
                raise VisualizationError(
                    f"No browser opened {self.url()} within {timeout:g} s. Open that address "
                    "(it is on this machine only), or write an HTML file with export_html()."
                )
            time.sleep(0.1)

    def open(self) -> None:
        """Open the viewer's page in the default web browser."""
        import webbrowser

        webbrowser.open(self.url(), new=2)

    # ------------------------------------------------------------------- scene
    def _load(self, which: str) -> None:
        if which in self._loaded:
            return
        rgba = None if which == _ACTUAL else self.ghost_color
        compact = self.compact_meshes or which == _DESIRED
        with self._guard(f"loading the {which} robot"):
            for part in self._builder.parts:
                obj = self._builder.scene_object(part, rgba, compact)
                if obj is not None:
                    self._node(which, part.name).set_object(obj)
        self._loaded.add(which)

    def _place(self, which: str, placements: list[np.ndarray], moving_only: bool = False) -> None:
        with self._guard(f"placing the {which} robot"):
            for part in self._builder.parts:
                if moving_only and part.joint == 0:
                    continue
                self._node(which, part.name).set_transform(placements[part.index])

    def _set_camera(self, points: np.ndarray) -> None:
        x, y, z = _camera_position(points)
        with self._guard("placing the camera"):
            # meshcat's camera sits in a y-up frame rotated +90 deg about x: (x, z, -y).
            self._vis["/Cameras/default/rotated/<object>"].set_property(
                "position", [float(x), float(z), float(-y)]
            )

    def _draw_path(self, which: str, points: np.ndarray) -> None:
        mg = self._builder.mg
        color = ACTUAL_PATH_COLOR if which == _ACTUAL else DESIRED_PATH_COLOR
        pts = _path_points(np.asarray(points, float)).astype(np.float32)
        with self._guard("drawing a path"):
            self._node(_PATHS, which).set_object(
                mg.Line(
                    mg.PointsGeometry(pts),
                    mg.LineBasicMaterial(color=_rgb_int(color), linewidth=2),
                )
            )

    def show(self, q: Any, q_desired: Any = None) -> None:
        """Place the robot at ``q`` ``(nq,)`` and, if given, the ghost at ``q_desired``.

        Raises:
            ShapeError: a configuration does not have shape ``(nq,)``.
        """
        q = _as_configuration(self.robot, q, "q")
        qd = None if q_desired is None else _as_configuration(self.robot, q_desired, "q_desired")
        self._place(_ACTUAL, self._kin.placements(q))
        if qd is not None:
            self._load(_DESIRED)
            self._place(_DESIRED, self._kin.placements(qd))
            self.set_visible(_DESIRED, True)

    def set_visible(self, which: str, visible: bool) -> None:
        """Show or hide ``"actual"`` (robot), ``"desired"`` (ghost) or ``"paths"``."""
        if which not in (_ACTUAL, _DESIRED, _PATHS):
            raise ConfigurationError(
                f"Unknown scene part {which!r}; use 'actual', 'desired' or 'paths'."
            )
        with self._guard("changing visibility"):
            self._node(which).set_property("visible", bool(visible))

    def show_paths(self, q: Any, q_desired: Any = None) -> None:
        """Draw the end-effector path of ``q`` ``(N, nq)`` (and of ``q_desired``) as lines."""
        qs = np.asarray(q, dtype=float)
        if qs.ndim != 2:
            raise ShapeError(f"q has shape {qs.shape}; it must be (N, nq = {self.robot.nq}).")
        n = qs.shape[0]
        qs = _as_configurations(self.robot, qs, n, "q")
        self._draw_path(_ACTUAL, self._kin.tool_path(_decimate(qs)))
        if q_desired is not None:
            qd = _as_configurations(self.robot, q_desired, n, "q_desired")
            self._draw_path(_DESIRED, self._kin.tool_path(_decimate(qd)))

    def play(
        self,
        t: Any,
        q: Any,
        q_desired: Any = None,
        speed: float = 1.0,
        *,
        fps: float = DEFAULT_FPS,
        paths: bool = True,
    ) -> int:
        """Replay a motion live, at real time times ``speed``; blocks until the end.

        Each display frame shows the configuration interpolated at the current time (on
        the configuration manifold), so ``speed`` and ``fps`` do not depend on the
        sampling of ``t``. The last frame is the last sample.

        Args:
            t: Sample times, shape ``(N,)`` [s], non-decreasing.
            q: Actual configurations, shape ``(N, nq)``.
            q_desired: Desired configurations, shape ``(N, nq)``, shown as the ghost.
            speed: Playback rate: 1 is real time, 2 twice as fast, 0.5 slow motion.
            fps: Display frames per second [1/s].
            paths: Draw the end-effector paths first.

        Returns:
            The number of frames displayed.

        Raises:
            ShapeError: an array has the wrong shape.
            ConfigurationError: ``t`` decreases, values are not finite, or ``speed`` or
                ``fps`` is not positive.
        """
        t, q, qd = _check_trajectory(self.robot, t, q, q_desired)
        speed = _positive(speed, "speed")
        period = 1.0 / _positive(fps, "fps")
        if qd is not None:
            self._load(_DESIRED)
            self.set_visible(_DESIRED, True)
        if paths:
            self.show_paths(q, qd)
        duration = float(t[-1] - t[0])
        model = self.robot.model
        frames = 0
        start = time.perf_counter()
        while True:
            s = min((time.perf_counter() - start) * speed, duration)
            self._place(_ACTUAL, self._kin.placements(_interpolate(model, t, q, t[0] + s)))
            if qd is not None:
                self._place(_DESIRED, self._kin.placements(_interpolate(model, t, qd, t[0] + s)))
            frames += 1
            if s >= duration:
                return frames
            next_frame = start + frames * period
            time.sleep(max(0.0, next_frame - time.perf_counter()))

    def animate(
        self,
        t: Any,
        q: Any,
        q_desired: Any = None,
        *,
        fps: float = DEFAULT_FPS,
        play: bool = True,
        repetitions: int = 1,
        paths: bool = True,
    ) -> int:
        """Send the motion to the browser as a meshcat animation (play/pause/scrub there).

        The motion is resampled at ``fps`` (keyframes at ``k / fps`` seconds after
        ``t[0]``, the last one at ``t[-1]``); each moving geometry gets one clip with a
        position and a quaternion track. Geometry fixed to the world is not animated.

        Args:
            t: Sample times, shape ``(N,)`` [s], non-decreasing.
            q: Actual configurations, shape ``(N, nq)``.
            q_desired: Desired configurations, shape ``(N, nq)``, animated as the ghost.
            fps: Keyframe rate [1/s].
            play: Start playing at once.
            repetitions: How many times the animation plays.
            paths: Draw the end-effector paths.

        Returns:
            The number of keyframes.
        """
        ma = _import_meshcat().animation
        t, q, qd = _check_trajectory(self.robot, t, q, q_desired)
        fps = _positive(fps, "fps")
        times = _frame_times(float(t[-1] - t[0]), fps)
        model = self.robot.model
        frames_q = np.array([_interpolate(model, t, q, t[0] + s) for s in times])
        frames_qd = (
            None if qd is None else np.array([_interpolate(model, t, qd, t[0] + s) for s in times])
        )
        roles = [(_ACTUAL, frames_q)] + ([] if frames_qd is None else [(_DESIRED, frames_qd)])
        anim = ma.Animation(default_framerate=fps)
        for which, qs in roles:
            self._load(which)
            self._place(which, self._kin.placements(qs[0]))
            for k, (s, qk) in enumerate(zip(times, qs, strict=True)):
                placements = self._kin.placements(qk)
                frame_index = k if abs(s * fps - k) < 1e-6 else s * fps
                with anim.at_frame(self._vis, frame_index) as frame:
                    for part in self._builder.parts:
                        if part.joint != 0:
                            node = frame[self._root_name + "/" + which + "/" + part.name]
                            node.set_transform(placements[part.index])
        if frames_qd is not None:
            self.set_visible(_DESIRED, True)
        if paths:
            self._draw_path(_ACTUAL, self._kin.tool_path(frames_q))
            if frames_qd is not None:
                self._draw_path(_DESIRED, self._kin.tool_path(frames_qd))
        pts = self._kin.key_points(_decimate(frames_q, 60))
        self._set_camera(pts)
        with self._guard("sending the animation"):
            self._vis.set_animation(anim, play=play, repetitions=int(repetitions))
        return len(times)

    # ------------------------------------------------------------------- html
    def static_html(self) -> str:
        """The current scene as one self-contained HTML page (meshcat's static HTML)."""
        with self._guard("fetching the static HTML"):
            return self._vis.static_html()

    def jupyter_cell(self, height: int = 400):
        """An ``IPython.display.HTML`` that embeds the live viewer (an iframe of the URL).

        Make it the last expression of a notebook cell. The notebook's browser must reach
        127.0.0.1 on this machine; otherwise use :meth:`render_static` or
        :func:`inline_html` on an exported file.
        """
        self._check_open()
        return self._vis.jupyter_cell(height=height)

    def render_static(self, height: int = 400):
        """An ``IPython.display.HTML`` embedding a snapshot of the scene (iframe srcdoc)."""
        return inline_html(self.static_html(), height=height)


def _decimate(qs: np.ndarray, limit: int = _MAX_PATH_POINTS) -> np.ndarray:
    if qs.shape[0] <= limit:
        return qs
    keep = np.unique(np.linspace(0, qs.shape[0] - 1, limit).round().astype(int))
    return qs[keep]


# ------------------------------------------------------------------------ export
def _add_replay_hook(page: str, title: str) -> str:
    """Insert :data:`_HOOK_JS` (seek by ``#t=``) before meshcat's scene commands."""
    match = re.search(r"<script>\s*var viewer = new MeshCat\.Viewer", page)
    if match is None:
        warnings.warn(
            "meshcat's static HTML has an unexpected layout: the replay plays, but '#t=' "
            "seeking is not available.",
            UserWarning,
            stacklevel=3,
        )
        return page
    expected = page.count('fetch("data:', match.start())
    hook = _HOOK_JS % {"expected": expected}
    page = page[: match.start()] + hook + page[match.start() :]
    return page.replace("<title>MeshCat</title>", f"<title>{_html.escape(title)}</title>", 1)


def export_html(
    robot: Robot,
    t: Any,
    q: Any,
    path: str | os.PathLike,
    q_desired: Any = None,
    fps: float = DEFAULT_FPS,
    frame: str | None = None,
    *,
    compact_meshes: bool = False,
    repetitions: int = 1,
) -> Path:
    """Write a self-contained HTML file that replays the motion offline.

    The file holds meshcat's viewer, the robot's meshes, the end-effector paths and a
    meshcat animation resampled at ``fps`` (one clip, with a position and a quaternion
    track, per moving geometry of the actual robot and of the ghost). It plays when
    opened, from a local file, without any server or network access; the viewer's
    "Animations" controls pause and scrub it; ``file.html#t=1.5`` opens it paused at 1.5 s
    after ``t[0]``.

    The size grows with ``duration × fps × moving parts`` (about 100 bytes per part and
    keyframe) on top of the meshes and meshcat's script (~0.9 MB).

    Args:
        robot: The robot.
        t: Sample times, shape ``(N,)`` [s], non-decreasing.
        q: Actual configurations, shape ``(N, nq)``.
        path: The HTML file to write (parent folders are created).
        q_desired: Desired configurations, shape ``(N, nq)``, shown as a translucent ghost.
        fps: Keyframes per second [1/s] of the replay; the motion is interpolated at
            ``k / fps``.
        frame: Frame whose path is drawn. Default: ``robot.end_effector_frame()``.
        compact_meshes: Embed meshes as binary triangle arrays with one colour per part
            instead of the mesh files with their own materials (smaller file).
        repetitions: How many times the replay plays after loading.

    Returns:
        The path of the written file.

    Raises:
        ShapeError: an array has the wrong shape.
        ConfigurationError: ``t`` decreases, values are not finite, ``fps`` is not positive.
        UnknownJointError: ``frame`` is not a frame of the robot.
        VisualizationError: the meshcat server (used to assemble the page) failed.
    """
    t, q, qd = _check_trajectory(robot, t, q, q_desired)
    fps = _positive(fps, "fps")
    out = Path(path)
    with Viewer(robot, frame=frame, compact_meshes=compact_meshes) as viewer:
        viewer.animate(t, q, qd, fps=fps, play=True, repetitions=repetitions)
        page = viewer.static_html()
    page = _add_replay_hook(page, f"{robot.name} (rasmc)")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(page, encoding="utf-8")
    return out


def inline_html(html_or_path: str | os.PathLike, height: int = 400):
    """Embed an HTML page (text or a file, e.g. from :func:`export_html`) in a notebook.

    Returns an ``IPython.display.HTML`` holding an iframe whose ``srcdoc`` is the page, so
    the notebook shows it without a server.
    """
    from IPython.display import HTML

    if isinstance(html_or_path, os.PathLike) or (
        isinstance(html_or_path, str) and not html_or_path.lstrip().startswith("<")
    ):
        page = Path(html_or_path).read_text(encoding="utf-8")
    else:
        page = str(html_or_path)
    srcdoc = page.replace("&", "&amp;").replace('"', "&quot;")
    return HTML(
        f'<div style="height: {int(height)}px; width: 100%; resize: both; overflow: hidden">'
        f'<iframe srcdoc="{srcdoc}" style="width: 100%; height: 100%; border: none">'
        "</iframe></div>"
    )


# ---------------------------------------------------------------------- command line
def replay(
    robot: Robot,
    t: Any,
    q: Any,
    q_desired: Any = None,
    html: str | os.PathLike | None = None,
    speed: float = 1.0,
    open_browser: bool = False,
    *,
    frame: str | None = None,
    fps: float = DEFAULT_FPS,
    wait: float | None = 120.0,
    hold: bool = True,
) -> Path | None:
    """Show a motion: write it as an HTML file, or play it live in a browser.

    This is what ``rasmc viz RESULT_DIR [--html FILE]`` runs.

    With ``html``, writes the file with :func:`export_html` (no server left running) and
    opens it in the browser if ``open_browser``. Without it, starts a :class:`Viewer`,
    prints its URL, opens it if ``open_browser``, waits up to ``wait`` seconds for a
    browser, plays the motion at ``speed``, then (if ``hold``) keeps the scene served
    until Ctrl-C. The server ends with the function.

    Args:
        robot: The robot.
        t: Sample times, shape ``(N,)`` [s].
        q: Actual configurations, shape ``(N, nq)``.
        q_desired: Desired configurations, shape ``(N, nq)``, shown as a ghost.
        html: If given, the HTML file to write instead of playing live.
        speed: Live playback rate (1 = real time).
        open_browser: Open the page in the default browser.
        frame: Frame whose path is drawn. Default: ``robot.end_effector_frame()``.
        fps: Keyframe rate of the HTML file / display rate of the live replay [1/s].
        wait: Seconds to wait for a browser before playing live (None: for ever).
        hold: After a live replay, keep serving the scene until KeyboardInterrupt.

    Returns:
        The HTML path if ``html`` was given, else None.

    Raises:
        VisualizationError: the server failed, or no browser connected within ``wait``.
    """
    t, q, qd = _check_trajectory(robot, t, q, q_desired)
    speed = _positive(speed, "speed")
    if html is not None:
        out = export_html(robot, t, q, html, q_desired=qd, fps=fps, frame=frame)
        print(f"Wrote {out} ({out.stat().st_size / 1e6:.1f} MB).")
        if open_browser:
            import webbrowser

            webbrowser.open(out.resolve().as_uri(), new=2)
        return out
    with Viewer(robot, frame=frame) as viewer:
        print(f"meshcat viewer: {viewer.url()}", flush=True)
        if open_browser:
            viewer.open()
        viewer.show(q[0], None if qd is None else qd[0])
        viewer.show_paths(q, qd)
        print("Waiting for a browser to open that page...", flush=True)
        viewer.wait_for_browser(wait)
        viewer.play(t, q, qd, speed=speed, fps=fps, paths=False)
        if hold:
            print("Done. Press Ctrl-C to stop the viewer.", flush=True)
            with contextlib.suppress(KeyboardInterrupt):
                while True:
                    time.sleep(0.5)
    return None
