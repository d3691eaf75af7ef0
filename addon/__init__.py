"""The Blender side of bingrasp: bin composition, reachability, rendering and the UI.

Only this package and headless/ import bpy, and only in the modules that need it
(``bl_*``, operators, panels, properties): the pure modules here (scene config,
sampling, reachability, annotations, the simulation subprocess) import without bpy.
Registration lives in :mod:`.registration`; this file loads it only when Blender
calls :func:`register`.
"""


def register():
    from .registration import register as _register

    _register()


def unregister():
    from .registration import unregister as _unregister

    _unregister()


def __getattr__(name):
    if name == "CLASSES":
        from .registration import CLASSES

        return CLASSES
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
