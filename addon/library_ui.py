"""The Grasp Library feature: its operators (load, list, show, add to scene) and its panel and lists.

Operators are thin: they read their properties, call :mod:`.library_actions` or
:mod:`.library_browser`, and report; bad input is a WARNING report and CANCELLED.
"""

from __future__ import annotations

import bpy
from bpy.props import BoolProperty

from ..common.library import LibraryError
from ..scene.grasp_filter import grasp_visible, sort_order
from . import library_actions, library_browser


class BINGRASP_OT_load_library(bpy.types.Operator):
    """Read the grasp library's index and list its objects"""

    bl_idname = "bingrasp.load_library"
    bl_label = "Load Library"
    bl_options = {"REGISTER"}

    def execute(self, context):
        try:
            library, grasp_problem = library_actions.load_library(context)
        except LibraryError as err:
            self.report({"WARNING"}, str(err))
            return {"CANCELLED"}
        if grasp_problem:
            self.report({"WARNING"}, grasp_problem)
        self.report({"INFO"}, f"Grasp library {library.root}: {len(library_actions.settings_of(context).objects)} objects")
        return {"FINISHED"}


class BINGRASP_OT_load_grasps(bpy.types.Operator):
    """List the grasps of the active library object"""

    bl_idname = "bingrasp.load_grasps"
    bl_label = "Load Grasps"
    bl_options = {"INTERNAL"}

    def execute(self, context):
        settings = library_actions.settings_of(context)
        if not 0 <= settings.active_object_index < len(settings.objects):
            settings.grasps.clear()
            return {"CANCELLED"}
        try:
            library_actions.load_grasps(context)
        except LibraryError as err:
            self.report({"WARNING"}, str(err))
            return {"CANCELLED"}
        return {"FINISHED"}


class BINGRASP_OT_show_grasps(bpy.types.Operator):
    """Draw the grasps of library objects in the scene as gripper glyphs"""

    bl_idname = "bingrasp.show_grasps"
    bl_label = "Show Grasps"
    bl_options = {"REGISTER"}

    show: BoolProperty(name="Show", default=True)

    def execute(self, context):
        count = library_actions.show_grasps(context, self.show)
        if self.show:
            self.report({"INFO"}, f"Showing {count} grasps")
        return {"FINISHED"}


class BINGRASP_OT_add_to_scene(bpy.types.Operator):
    """Bring the active library object into the scene, with its grasps"""

    bl_idname = "bingrasp.add_to_scene"
    bl_label = "Add to Scene"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        settings = library_actions.settings_of(context)
        if not 0 <= settings.active_object_index < len(settings.objects):
            self.report({"WARNING"}, "No library object selected; load a library first")
            return {"CANCELLED"}
        object_id = settings.objects[settings.active_object_index].object_id
        try:
            library = library_browser.open_library(library_actions.library_dir(context))
            obj = library_browser.add_object_to_scene(context, library, object_id)
        except (LibraryError, ValueError) as err:
            self.report({"WARNING"}, str(err))
            return {"CANCELLED"}
        if settings.show_grasps:
            library_actions.show_grasps(context, True)
        self.report({"INFO"}, f"Added {obj.name} ({object_id})")
        return {"FINISHED"}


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


CLASSES = (
    BINGRASP_OT_load_library,
    BINGRASP_OT_load_grasps,
    BINGRASP_OT_show_grasps,
    BINGRASP_OT_add_to_scene,
    BINGRASP_UL_objects,
    BINGRASP_UL_grasps,
    BINGRASP_PT_library,
)
