"""Panels in the 3D viewport sidebar, tab "BinGrasp". Drawing only; no logic."""

import bpy

from .preferences import get_preferences


class BINGRASP_PT_main(bpy.types.Panel):
    bl_label = "BinGrasp"
    bl_idname = "BINGRASP_PT_main"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "BinGrasp"

    def draw(self, context):
        layout = self.layout
        prefs = get_preferences(context)
        if prefs is not None:
            layout.prop(prefs, "python_path")
            layout.prop(prefs, "library_dir")
        layout.operator("bingrasp.check_interpreter", icon="CHECKMARK")
