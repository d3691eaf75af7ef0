"""bingrasp: synthetic bin-picking grasp data for parallel grippers.

The repository root is both the Python package ``bingrasp`` and a Blender 4.2+
extension. This file stays thin: importing ``bingrasp`` never imports bpy, so
``python -m bingrasp.sim`` works in an interpreter without Blender. Blender calls
:func:`register` / :func:`unregister`, which load the add-on from ``addon/``.
"""

from .common.version import __version__  # noqa: F401  (the one home of the version)


def register():
    """Register the Blender add-on (called by Blender when the extension is enabled)."""
    from .addon import register as _register

    _register()


def unregister():
    """Unregister everything :func:`register` registered."""
    from .addon import unregister as _unregister

    _unregister()
