"""Shared by the Composition panel's tests (test_ui_config, test_ui_compose, test_ui_render): config
overrides, the panel filled from a config, a snapshot of its properties, the composed bin's objects."""

import bpy

from bingrasp.addon import compose
from bingrasp.addon.config_properties import _read, config_to_properties
from bingrasp.scene.config import SECTIONS, load_config

UPRIGHT = ["objects.orientation='upright'", "camera.tilt_deg=0.0", "camera.yaw_deg=0.0", "carrier.draft_deg=0.0"]
NO_PACKAGING = [
    "packaging.flips_count=[0, 0]",
    "packaging.crumpled_count=[0, 0]",
    "objects.count_per_object=[3, 3]",
    "objects.total_count=[3, 3]",
]

NON_DEFAULT = [
    "carrier.source='mesh'",
    "carrier.mesh_path='/data/carriers/klt.obj'",
    "carrier.mesh_scale_to_m=0.001",
    "carrier.footprints_m=[[0.5, 0.35], [0.3, 0.2]]",
    "carrier.height_m=[0.15, 0.15]",
    "carrier.colors=[[0.2, 0.3, 0.4]]",
    "objects.object_ids=['cube', 'bar']",
    "objects.counts={cube=[1, 4], bar=[0, 2]}",
    "objects.drop_height_m=[0.0125, 0.3]",
    "objects.collision_shape='MESH'",
    "objects.max_attempts=9",
    "physics.substeps=20",
    "physics.settle_speed_m_s=0.0042",
    "packaging.kinds=['crumpled']",
    "packaging.blocks_grasps=false",
    "lights.types=['POINT', 'SUN']",
    "lights.power_w=[5.5, 123.25]",
    "camera.intrinsics='custom'",
    "camera.fx=612.5",
    "camera.cx=318.25",
    "camera.resolution_scale=0.5",
    "render.preset='quick'",
    "render.samples=5",
    "render.view_transform='AgX'",
    "reachability.palm_size_m=[[0.0, 0.0, 0.0]]",
    "reachability.cone_half_angle_deg=30.5",
]


def panel_with(library=None, overrides=()):
    """The scene's Composition panel holding the config of ``overrides`` (and ``library`` as its folder)."""
    panel = bpy.context.scene.bingrasp_compose
    config_to_properties(load_config(None, list(overrides)), panel.config)
    if library is not None:
        panel.library_dir = str(library)
    return panel


def snapshot(props) -> dict:
    """Every property value of the config groups, as Blender stores it."""
    return {(s, spec.name): _read(getattr(props, s), spec) for s in SECTIONS for spec in getattr(props, s).specs}


def bin_collection():
    """The collection Compose Bin builds into."""
    return bpy.data.collections[compose.COLLECTION_NAME]


def by_category(category):
    return sorted((o for o in bin_collection().objects if o.get(compose.CATEGORY_PROP) == category), key=lambda o: o.name)
