"""Registering the add-on's classes, the ``Scene.bingrasp`` and ``Scene.bingrasp_compose`` settings and the overlay.

Registration is symmetric: every class in :data:`CLASSES` is registered by
:func:`register` and removed by :func:`unregister`.
"""

import bpy

from . import composition_operators, composition_panel, config_properties, library_ui, preferences, properties, session, simulation_ui

CLASSES = (
    preferences.BINGRASP_AP_preferences,
    *properties.CLASSES,
    *config_properties.CLASSES,
    *library_ui.CLASSES,
    *simulation_ui.CLASSES,
    *composition_operators.CLASSES,
    *composition_panel.CLASSES,
)

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(CLASSES)


def register():
    _register_classes()
    properties.register_scene_property()
    config_properties.register_scene_property()
    session.start()


def unregister():
    session.stop()
    config_properties.unregister_scene_property()
    properties.unregister_scene_property()
    _unregister_classes()
