"""The Composition panel (sidebar tab "BinGrasp") and one sub-panel per config section. Drawing only.

The sub-panels are generated from the section specs, like the property groups, so a
new config field is drawn without code here.
"""

import bpy

from ..scene.config import SECTIONS


class BINGRASP_PT_compose(bpy.types.Panel):
    bl_label = "Composition"
    bl_idname = "BINGRASP_PT_compose"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "BinGrasp"

    def draw(self, context):
        layout = self.layout
        panel = context.scene.bingrasp_compose
        col = layout.column(align=True)
        row = col.row(align=True)
        row.active = not panel.use_builtin_library
        row.prop(panel, "library_dir", text="")
        col.prop(panel, "use_builtin_library")
        row = layout.row(align=True)
        row.prop(panel, "seed")
        row.prop(panel, "scene_index")
        if not panel.config.initialised:
            layout.operator("bingrasp.reset_config", text="Set Up Composition Settings", icon="PRESET").only_lists = True
        row = layout.row(align=True)
        row.scale_y = 1.3
        row.operator("bingrasp.compose_bin", icon="MESH_CUBE")
        row.operator("bingrasp.check_reachability", icon="CHECKMARK")

        box = layout.box()
        row = box.row(align=True)
        row.prop(panel, "preview_preset", text="")
        row.prop(panel, "preview_percentage", text="")
        row.operator("bingrasp.render_preview", text="Preview", icon="RENDER_STILL")

        box = layout.box()
        box.prop(panel, "out_dir")
        row = box.row(align=True)
        row.prop(panel, "scene_count")
        row.prop(panel, "start")
        box.prop(panel, "force")
        if panel.running:
            box.prop(panel, "progress", text=panel.message or "Rendering", slider=True)
            box.label(text="Esc cancels after the current scene", icon="INFO")
        else:
            box.operator("bingrasp.render_dataset", icon="RENDER_ANIMATION")
            if panel.message:
                box.label(text=panel.message)

        row = layout.row(align=True)
        row.operator("bingrasp.save_config", icon="EXPORT")
        row.operator("bingrasp.load_config", icon="IMPORT")
        row.operator("bingrasp.reset_config", text="", icon="LOOP_BACK").only_lists = False


def _draw_list(layout, group, spec, section):
    box = layout.box()
    header = box.row()
    header.label(text=spec.args["name"])
    add = header.operator("bingrasp.config_item_add", text="", icon="ADD")
    add.section, add.field = section, spec.name
    for k, item in enumerate(getattr(group, spec.name)):
        row = box.row(align=True)
        if spec.item == "INT_TABLE":
            row.prop(item, "key", text="")
        row.prop(item, "value", text="")
        rm = row.operator("bingrasp.config_item_remove", text="", icon="X")
        rm.section, rm.field, rm.index = section, spec.name, k


def _draw_section(self, context):
    layout = self.layout
    layout.use_property_split = True
    layout.use_property_decorate = False
    props = context.scene.bingrasp_compose.config
    group = getattr(props, self.section)
    for spec in group.specs:
        if spec.prop == "COLLECTION":
            _draw_list(layout, group, spec, self.section)
        elif spec.prop == "ENUM_FLAG":
            layout.prop(group, spec.name, expand=True)
        else:
            layout.prop(group, spec.name)


def _section_panel(section: str):
    return type(
        f"BINGRASP_PT_compose_{section}",
        (bpy.types.Panel,),
        {
            "bl_label": section.capitalize(),
            "bl_idname": f"BINGRASP_PT_compose_{section}",
            "bl_space_type": "VIEW_3D",
            "bl_region_type": "UI",
            "bl_category": "BinGrasp",
            "bl_parent_id": "BINGRASP_PT_compose",
            "bl_options": {"DEFAULT_CLOSED"},
            "section": section,
            "draw": _draw_section,
        },
    )


SECTION_PANELS = tuple(_section_panel(section) for section in SECTIONS)

CLASSES = (BINGRASP_PT_compose, *SECTION_PANELS)
