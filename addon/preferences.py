"""Add-on preferences: the simulation interpreter, the default grasp library, the render device."""

import bpy
from bpy.props import EnumProperty, StringProperty

ADDON_PACKAGE = __package__.rpartition(".")[0]
"""The extension's module name (``bingrasp`` or ``bl_ext.<repo>.bingrasp`` inside Blender)."""


class BINGRASP_AP_preferences(bpy.types.AddonPreferences):
    bl_idname = ADDON_PACKAGE

    python_path: StringProperty(
        name="Simulation Python",
        description="Python interpreter with bingrasp[sim] installed (pybullet, trimesh); it runs the grasp simulation",
        subtype="FILE_PATH",
        default="",
    )
    library_dir: StringProperty(
        name="Grasp Library",
        description="Default grasp library folder (holds index.json)",
        subtype="DIR_PATH",
        default="",
    )
    render_device: EnumProperty(
        name="Render Device",
        description="Device Cycles renders on",
        items=[("CPU", "CPU", "Render on the CPU"), ("GPU", "GPU", "Render on the GPU configured in Blender's preferences")],
        default="CPU",
    )

    def draw(self, context):
        layout = self.layout
        row = layout.row(align=True)
        row.prop(self, "python_path")
        row.operator("bingrasp.check_interpreter", text="", icon="CHECKMARK")
        layout.prop(self, "library_dir")
        layout.prop(self, "render_device")


def get_preferences(context):
    """The add-on's preferences, or None when the add-on is registered without being enabled (tests)."""
    addon = context.preferences.addons.get(ADDON_PACKAGE)
    return addon.preferences if addon else None
