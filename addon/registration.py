"""Registering the add-on's classes, the ``Scene.bingrasp`` settings and the overlay.

Registration is symmetric: every class in :data:`CLASSES` is registered by
:func:`register` and removed by :func:`unregister`.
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
