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

The package's modules, one concept each: :mod:`~rasmc.viz.server` (the loopback meshcat
server), :mod:`~rasmc.viz.scene` (meshcat objects, placements, camera),
:mod:`~rasmc.viz.motion` (trajectory checks and resampling), :mod:`~rasmc.viz.viewer`
(:class:`Viewer`), :mod:`~rasmc.viz.export` (:func:`export_html`),
:mod:`~rasmc.viz.notebook` (:func:`inline_html`), :mod:`~rasmc.viz.playback`
(:func:`replay`) and :mod:`~rasmc.viz.assets` (which files a view may read, and what it
embedded: :class:`EmbedSummary`).
"""

# The errors the module rasmc.viz named before it became a package (viz.VisualizationError).
from rasmc.exceptions import ConfigurationError, ShapeError, VisualizationError  # noqa: F401
from rasmc.viz.assets import AssetPathWarning, EmbeddedFile, EmbedSummary
from rasmc.viz.export import export_html
from rasmc.viz.motion import DEFAULT_FPS
from rasmc.viz.notebook import inline_html
from rasmc.viz.playback import replay
from rasmc.viz.scene import ACTUAL_PATH_COLOR, DESIRED_PATH_COLOR, GHOST_COLOR
from rasmc.viz.server import HOST
from rasmc.viz.viewer import Viewer

__all__ = [
    "ACTUAL_PATH_COLOR",
    "AssetPathWarning",
    "DEFAULT_FPS",
    "DESIRED_PATH_COLOR",
    "EmbedSummary",
    "EmbeddedFile",
    "GHOST_COLOR",
    "HOST",
    "Viewer",
    "export_html",
    "inline_html",
    "replay",
]
