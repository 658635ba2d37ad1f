"""posefair for Blender: smooths location and rotation keys of selected objects and pose bones
on a posefair server (Graph Editor > Key, 3D Viewport > Object > Animation, Pose menus).

Headless: bpy.ops.posefair.smooth(position_cutoff_hz=4, orientation_cutoff_hz=4,
server="HOST:PORT") on the selected objects. The posefair Python package comes with the add-on
(vendor/); grpc, numpy and protobuf are Debian's, which Debian's Blender runs with.
"""
import os
import sys

bl_info = {
    "name": "posefair",
    "author": "posefair",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "Graph Editor > Key; 3D Viewport > Object > Animation; Pose",
    "description": "Noise smoothing of location and rotation keys on a posefair server",
    "category": "Animation",
}

_VENDOR = os.path.join(os.path.dirname(__file__), "vendor")
if os.path.isdir(_VENDOR) and _VENDOR not in sys.path:
    sys.path.insert(0, _VENDOR)

from . import operator  # noqa: E402  (after the vendored package is on sys.path)


def register():
    operator.register()


def unregister():
    operator.unregister()
