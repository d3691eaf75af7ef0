"""The Blender side of bingrasp: bin composition, reachability, rendering and the UI.

Only this package and headless/ import bpy. Registration is symmetric: every class in
:data:`CLASSES` is registered by :func:`register` and removed by :func:`unregister`,
together with the ``Scene.bingrasp`` settings and the grasp overlay.
"""

import bpy

from . import operators, panels, preferences, properties, session

CLASSES = (
    preferences.BINGRASP_AP_preferences,
    *properties.CLASSES,
    *operators.CLASSES,
    *panels.CLASSES,
)

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(CLASSES)


def register():
    _register_classes()
    properties.register_scene_property()
    session.start()


def unregister():
    session.stop()
    properties.unregister_scene_property()
    _unregister_classes()
