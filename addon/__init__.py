"""The Blender side of bingrasp: bin composition, reachability, rendering and the UI.

Only this package and headless/ import bpy. Registration is symmetric: every class in
:data:`CLASSES` is registered by :func:`register` and removed by :func:`unregister`.
"""

import bpy

from . import operators, panels, preferences

CLASSES = (
    preferences.BINGRASP_AP_preferences,
    operators.BINGRASP_OT_check_interpreter,
    panels.BINGRASP_PT_main,
)

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(CLASSES)


def register():
    _register_classes()


def unregister():
    _unregister_classes()
