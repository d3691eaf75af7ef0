"""Panels and lists in the 3D viewport sidebar, tab "BinGrasp". Drawing only; no logic."""

import bpy

from ..scene.grasp_filter import grasp_visible, sort_order
from .preferences import get_preferences


class BINGRASP_UL_objects(bpy.types.UIList):
    """The library's objects: name, number of grasps, mean quality."""

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        row = layout.row(align=True)
        row.label(text=item.name, icon="MESH_DATA")
        row.label(text=f"{item.num_grasps}")
        row.label(text=f"{item.mean_quality:.2f}")


class BINGRASP_UL_grasps(bpy.types.UIList):
    """One object's grasps, filtered by quality and reachability, sorted by quality."""

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        row = layout.row(align=True)
        row.label(text=item.grasp_id, icon="CHECKMARK" if item.reachable else "X")
        row.label(text=f"q {item.quality:.2f}")
        row.label(text=f"{100 * item.success_rate:.0f}% of {item.n_trials}")
        row.label(text=item.reason.replace("_", " ") if item.reason else f"{item.width_mm:.0f} mm")

    def filter_items(self, context, data, propname):
        settings = context.scene.bingrasp
        grasps = getattr(data, propname)
        flags = [
            self.bitflag_filter_item if grasp_visible(g.quality, g.reachable, g.reason, settings.min_quality, settings.reason_filter) else 0
            for g in grasps
        ]
        order = sort_order([g.quality for g in grasps], descending=not self.use_filter_sort_reverse)
        return flags, order


class BINGRASP_PT_library(bpy.types.Panel):
    bl_label = "Grasp Library"
    bl_idname = "BINGRASP_PT_library"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "BinGrasp"

    def draw(self, context):
        layout = self.layout
        settings = context.scene.bingrasp
        row = layout.row(align=True)
        row.prop(settings, "library_dir", text="")
        row.operator("bingrasp.load_library", text="", icon="FILE_REFRESH")
        layout.template_list("BINGRASP_UL_objects", "", settings, "objects", settings, "active_object_index", rows=4)
        row = layout.row(align=True)
        row.prop(settings, "min_quality", slider=True)
        row.prop(settings, "reason_filter", text="")
        layout.template_list("BINGRASP_UL_grasps", "", settings, "grasps", settings, "active_grasp_index", rows=6)
        row = layout.row(align=True)
        if settings.show_grasps:
            row.operator("bingrasp.show_grasps", text="Hide Grasps", icon="HIDE_ON").show = False
        else:
            row.operator("bingrasp.show_grasps", text="Show Grasps", icon="HIDE_OFF").show = True
        row.prop(settings, "colour_by_reason", text="", icon="COLOR")
        layout.operator("bingrasp.add_to_scene", icon="IMPORT")


class BINGRASP_PT_simulation(bpy.types.Panel):
    bl_label = "Grasp Simulation"
    bl_idname = "BINGRASP_PT_simulation"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "BinGrasp"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        settings = context.scene.bingrasp
        prefs = get_preferences(context)
        if prefs is not None:
            row = layout.row(align=True)
            row.prop(prefs, "python_path", text="Python")
            row.operator("bingrasp.check_interpreter", text="", icon="CHECKMARK")
        layout.prop(settings, "sim_source")
        if settings.sim_source == "FILES":
            layout.prop(settings, "sim_files_dir")
            layout.prop(settings, "sim_unit")
        col = layout.column(align=True)
        col.prop(settings, "sim_preset")
        col.prop(settings, "sim_workers")
        col.prop(settings, "sim_seed")
        if settings.sim_running:
            layout.prop(settings, "sim_progress", text=settings.sim_message or "Running", slider=True)
        else:
            layout.operator("bingrasp.run_simulation", icon="PLAY")
            if settings.sim_message:
                layout.label(text=f"Last run: {settings.sim_message}")


CLASSES = (BINGRASP_UL_objects, BINGRASP_UL_grasps, BINGRASP_PT_library, BINGRASP_PT_simulation)
