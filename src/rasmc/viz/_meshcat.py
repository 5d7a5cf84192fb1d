"""The lazy import of meshcat, shared by the scene and the server modules."""

from __future__ import annotations

import warnings


def import_meshcat():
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
