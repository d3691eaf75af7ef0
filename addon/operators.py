"""Operators: thin wrappers that turn properties into options and call plain functions."""

import bpy
from bpy.props import StringProperty

from .interpreter import check_interpreter
from .preferences import get_preferences


class BINGRASP_OT_check_interpreter(bpy.types.Operator):
    """Check that the simulation Python can import pybullet, trimesh and bingrasp.sim"""

    bl_idname = "bingrasp.check_interpreter"
    bl_label = "Check Simulation Python"
    bl_options = {"REGISTER"}

    python_path: StringProperty(
        name="Python",
        description="Interpreter to check (empty: the one in the add-on preferences)",
        subtype="FILE_PATH",
        default="",
    )

    def execute(self, context):
        path = self.python_path
        if not path:
            prefs = get_preferences(context)
            path = prefs.python_path if prefs else ""
        report = check_interpreter(bpy.path.abspath(path) if path else path)
        self.report({"INFO"} if report.ok else {"WARNING"}, report.summary())
        return {"FINISHED"}
