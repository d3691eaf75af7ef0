"""Scene-level settings of the add-on (``scene.bingrasp``): library browser and simulation."""

import bpy
from bpy.props import BoolProperty, CollectionProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty, StringProperty

from ..common import rejection

REASON_ITEMS = [
    ("ALL", "All", "Show every grasp"),
    ("REACHABLE", "Reachable", "Only grasps that passed the reachability check"),
    ("REJECTED", "Rejected", "Only grasps that failed the reachability check"),
    *((r.name, r.label, r.description) for r in (rejection.BY_NAME[n] for n in rejection.REASONS)),
]


def _redraw_viewports(context):
    screen = getattr(context, "screen", None)
    for area in getattr(screen, "areas", []):
        if area.type == "VIEW_3D":
            area.tag_redraw()


def _on_active_object(self, context):
    bpy.ops.bingrasp.load_grasps("EXEC_DEFAULT")


def _on_active_grasp(self, context):
    if self.show_grasps:
        bpy.ops.bingrasp.show_grasps("EXEC_DEFAULT", show=True)
    _redraw_viewports(context)


class BINGRASP_PG_library_object(bpy.types.PropertyGroup):
    object_id: StringProperty(name="Object ID")
    num_grasps: IntProperty(name="Grasps", min=0)
    mean_quality: FloatProperty(name="Mean Quality", min=0.0, max=1.0, default=0.0)


class BINGRASP_PG_grasp(bpy.types.PropertyGroup):
    grasp_id: StringProperty(name="Grasp ID")
    quality: FloatProperty(name="Quality", min=0.0, max=1.0)
    success_rate: FloatProperty(name="Success", min=0.0, max=1.0)
    width_mm: FloatProperty(name="Width (mm)", min=0.0)
    n_trials: IntProperty(name="Trials", min=0)
    reachable: BoolProperty(name="Reachable", default=True)
    reason: StringProperty(name="Reason", default="", description="Reachability reason; empty when reachable or unchecked")


class BINGRASP_PG_settings(bpy.types.PropertyGroup):
    library_dir: StringProperty(name="Library", subtype="DIR_PATH", description="Grasp library folder (holds index.json)")
    objects: CollectionProperty(type=BINGRASP_PG_library_object)
    active_object_index: IntProperty(default=0, update=_on_active_object)
    grasps: CollectionProperty(type=BINGRASP_PG_grasp)
    active_grasp_index: IntProperty(default=0, update=_on_active_grasp)
    min_quality: FloatProperty(name="Min Quality", min=0.0, max=1.0, default=0.0, description="Hide grasps below this quality")
    reason_filter: EnumProperty(name="Reason", items=REASON_ITEMS, default="ALL")
    show_grasps: BoolProperty(name="Show Grasps", default=False)
    colour_by_reason: BoolProperty(
        name="Colour by Reason", default=False, description="Colour glyphs by reachability reason instead of quality"
    )

    sim_source: EnumProperty(
        name="Source",
        items=[
            ("SELECTED", "Selected Objects", "Simulate the selected mesh objects"),
            ("FILES", "Mesh Files", "Simulate mesh files from a folder"),
            ("BUILTIN", "Built-in", "Simulate bingrasp's built-in objects"),
        ],
        default="SELECTED",
    )
    sim_files_dir: StringProperty(name="Mesh Folder", subtype="DIR_PATH", description="Folder of OBJ/STL/PLY/GLB/URDF files to simulate")
    sim_unit: EnumProperty(
        name="Unit",
        items=[("m", "m", ""), ("cm", "cm", ""), ("mm", "mm", ""), ("in", "in", "")],
        default="m",
        description="Unit of the mesh files",
    )
    sim_preset: EnumProperty(
        name="Preset",
        items=[("quick", "Quick", "Fewer approach directions, 10+ trials each"), ("full", "Full", "The thorough default of bingrasp.sim")],
        default="quick",
    )
    sim_workers: IntProperty(name="Workers", min=1, max=64, default=2)
    sim_seed: IntProperty(name="Seed", min=0, default=0)
    sim_running: BoolProperty(name="Running", default=False)
    sim_progress: FloatProperty(name="Progress", min=0.0, max=1.0, subtype="FACTOR")
    sim_message: StringProperty(name="Status", default="")


CLASSES = (BINGRASP_PG_library_object, BINGRASP_PG_grasp, BINGRASP_PG_settings)


def register_scene_property():
    bpy.types.Scene.bingrasp = PointerProperty(type=BINGRASP_PG_settings)


def unregister_scene_property():
    del bpy.types.Scene.bingrasp
