"""The scene config as Blender properties, generated from the config dataclasses (bpy).

One PropertyGroup per section (``BINGRASP_PG_cfg_carrier``, ...), built from the
field metadata by config_prop_spec.py, so a field added to scene_config.py appears in
the Composition panel by itself. List-valued fields (colours, footprints, object ids,
per-object counts) are collections of small item groups. ``scene.bingrasp_compose``
holds the config (``.config``) and the run settings of the Composition panel.

:func:`config_to_properties` writes a :class:`SceneConfig` into the properties;
:func:`config_from_properties` reads them back through ``config_from_dict``, the
validation a TOML file goes through, so a bad value gives the same clear error.
"""

from __future__ import annotations

import bpy
from bpy.props import (
    BoolProperty,
    CollectionProperty,
    EnumProperty,
    FloatProperty,
    FloatVectorProperty,
    IntProperty,
    IntVectorProperty,
    PointerProperty,
    StringProperty,
)

from ..scene.config import RENDER_PRESETS, SECTIONS, SceneConfig, config_from_dict
from ..scene.config_prop_spec import EMPTY_CHOICE, PropSpec, from_property, section_specs, to_property

PREFIX = "BINGRASP_PG_cfg_"
SOURCE = "BinGrasp composition settings"


def _on_render_preset(self, context):
    """Choosing a render preset sets the keys it stands for (they can be changed afterwards)."""
    preset = "" if self.preset == EMPTY_CHOICE else self.preset
    for key, value in RENDER_PRESETS.get(preset, {}).items():
        setattr(self, key, value)


UPDATES = {("render", "preset"): _on_render_preset}

_SCALAR = {
    "FLOAT": FloatProperty,
    "INT": IntProperty,
    "BOOL": BoolProperty,
    "STRING": StringProperty,
    "ENUM": EnumProperty,
    "ENUM_FLAG": EnumProperty,
    "FLOAT_VECTOR": FloatVectorProperty,
    "INT_VECTOR": IntVectorProperty,
}


def _item_class(spec: PropSpec):
    """The PropertyGroup of one entry of a list-valued field."""
    if spec.item == "VECTOR":
        size, low = spec.item_args["size"], max(spec.item_args.get("min", 0.0), 0.0)
        annotations = {"value": FloatVectorProperty(**spec.item_args, default=(float(low),) * size)}
    elif spec.item == "STRING":
        annotations = {"value": StringProperty(**spec.item_args)}
    else:
        annotations = {
            "key": StringProperty(name="Name", description="library object id"),
            "value": IntVectorProperty(name="Count", size=2, description="[low, high] instances", **spec.item_args),
        }
    return type(
        f"{PREFIX}{spec.section}_{spec.name}",
        (bpy.types.PropertyGroup,),
        {"__annotations__": annotations, "__doc__": spec.args["description"]},
    )


def _section_classes(section: str, cls):
    specs = section_specs(cls, section)
    items, annotations = [], {}
    for spec in specs:
        if spec.prop == "COLLECTION":
            item = _item_class(spec)
            items.append(item)
            annotations[spec.name] = CollectionProperty(type=item, name=spec.args["name"], description=spec.args["description"])
        else:
            update = UPDATES.get((section, spec.name))
            annotations[spec.name] = _SCALAR[spec.prop](**spec.args, **({"update": update} if update else {}))
    group = type(
        f"{PREFIX}{section}",
        (bpy.types.PropertyGroup,),
        {
            "__annotations__": annotations,
            "__doc__": (cls.__doc__ or section).strip().splitlines()[0],
            "specs": tuple(specs),
            "section": section,
        },
    )
    return items, group


def _build_classes():
    items, groups = [], {}
    for section, cls in SECTIONS.items():
        section_items, group = _section_classes(section, cls)
        items += section_items
        groups[section] = group
    annotations = {name: PointerProperty(type=group) for name, group in groups.items()}
    annotations["initialised"] = BoolProperty(name="Initialised", default=False, description="List-valued settings hold their defaults")
    config = type(
        "BINGRASP_PG_cfg",
        (bpy.types.PropertyGroup,),
        {"__annotations__": annotations, "__doc__": "The scene config, one group per section"},
    )
    return tuple(items), groups, config


ITEM_CLASSES, SECTION_CLASSES, BINGRASP_PG_cfg = _build_classes()

PREVIEW_PRESETS = [(name, name.capitalize(), f"render preset '{name}'") for name in RENDER_PRESETS if name != "labels"]


class BINGRASP_PG_compose(bpy.types.PropertyGroup):
    """The Composition panel: the scene config and how to compose, preview and render."""

    config: PointerProperty(type=BINGRASP_PG_cfg)
    library_dir: StringProperty(
        name="Library",
        subtype="DIR_PATH",
        description="Grasp library to compose from (empty: the Grasp Library panel's folder, then the add-on preferences)",
    )
    use_builtin_library: BoolProperty(
        name="Built-in Shapes", default=False, description="Use bingrasp's built-in primitive shapes (analytic grasps, NOT simulated)"
    )
    seed: IntProperty(name="Seed", min=0, default=0, description="Run seed: scene i of a run always gets the same numbers")
    scene_index: IntProperty(name="Scene", min=0, default=0, description="Which scene of the run Compose Bin builds")
    preview_preset: EnumProperty(name="Preset", items=PREVIEW_PRESETS, default="preview", description="Render preset of the preview")
    preview_percentage: IntProperty(name="Size", min=1, max=100, default=100, subtype="PERCENTAGE", description="Preview resolution")
    preview_path: StringProperty(
        name="Preview File", subtype="FILE_PATH", description="PNG the preview is written to (empty: a temporary file)"
    )
    out_dir: StringProperty(name="Output", subtype="DIR_PATH", description="Dataset folder (created; a rerun continues it)")
    scene_count: IntProperty(name="Scenes", min=1, default=10, description="Number of scenes to render")
    start: IntProperty(name="First Scene", min=0, default=0, description="Index of the first scene")
    force: BoolProperty(name="Redo Complete", default=False, description="Render scenes again that are already complete")
    running: BoolProperty(name="Running", default=False)
    progress: FloatProperty(name="Progress", min=0.0, max=1.0, subtype="FACTOR")
    message: StringProperty(name="Status", default="")


CLASSES = (*ITEM_CLASSES, *SECTION_CLASSES.values(), BINGRASP_PG_cfg, BINGRASP_PG_compose)


def register_scene_property():
    bpy.types.Scene.bingrasp_compose = PointerProperty(type=BINGRASP_PG_compose)


def unregister_scene_property():
    del bpy.types.Scene.bingrasp_compose


# ------------------------------------------------------------------ conversions
def _assign(group, spec: PropSpec, value) -> None:
    if spec.prop != "COLLECTION":
        setattr(group, spec.name, value)
        return
    coll = getattr(group, spec.name)
    coll.clear()
    for entry in value:
        item = coll.add()
        if spec.item == "INT_TABLE":
            item.key, item.value = entry
        else:
            item.value = entry


def _read(group, spec: PropSpec):
    raw = getattr(group, spec.name)
    if spec.prop == "COLLECTION":
        if spec.item == "INT_TABLE":
            return [(item.key, tuple(item.value)) for item in raw]
        if spec.item == "VECTOR":
            return [tuple(item.value) for item in raw]
        return [item.value for item in raw]
    if spec.prop in ("FLOAT_VECTOR", "INT_VECTOR"):
        return tuple(raw)
    return raw


def config_to_properties(config: SceneConfig, props) -> None:
    """Write every value of ``config`` into ``props`` (a BINGRASP_PG_cfg), lists included."""
    for section in SECTIONS:
        group, values = getattr(props, section), getattr(config, section)
        for spec in group.specs:  # field order: render.preset comes before the keys it sets
            _assign(group, spec, to_property(spec, getattr(values, spec.name)))
    props.initialised = True


def ensure_defaults(props) -> bool:
    """Fill the list-valued settings with their defaults once (collections have no defaults in Blender); True if it did."""
    if props.initialised:
        return False
    default = SceneConfig()
    for section in SECTIONS:
        group = getattr(props, section)
        for spec in group.specs:
            if spec.prop == "COLLECTION" and len(getattr(group, spec.name)) == 0:
                _assign(group, spec, to_property(spec, getattr(getattr(default, section), spec.name)))
    props.initialised = True
    return True


def properties_to_tables(props, resolve_path=None) -> dict:
    """``{section: {key: plain value}}`` from the properties; ``resolve_path`` maps file-path strings (e.g. bpy.path.abspath)."""
    tables = {}
    for section in SECTIONS:
        group = getattr(props, section)
        table = {}
        for spec in group.specs:
            value = from_property(spec, _read(group, spec))
            if resolve_path is not None and spec.args.get("subtype") == "FILE_PATH" and value:
                value = resolve_path(value)
            table[spec.name] = value
        tables[section] = table
    return tables


def config_from_properties(props, resolve_path=None) -> SceneConfig:
    """The validated :class:`SceneConfig` of the properties (a ConfigError names the section, key and fix)."""
    from ..common.config_fields import ConfigError

    try:
        tables = properties_to_tables(props, resolve_path)
    except ConfigError as err:
        raise ConfigError(f"{SOURCE}: {err}") from None
    return config_from_dict(tables, SOURCE)


def spec_of(props, section: str, name: str) -> PropSpec:
    """The spec of field ``name`` of ``[section]`` (ValueError for an unknown one)."""
    group = getattr(props, section, None)
    spec = next((s for s in getattr(group, "specs", ()) if s.name == name), None)
    if spec is None:
        raise ValueError(f"no config field {section}.{name}")
    return spec


def add_item(props, section: str, name: str, key: str = ""):
    """Append an entry to a list-valued field: a copy of the last one, else the field's first default, else empty."""
    spec = spec_of(props, section, name)
    coll = getattr(getattr(props, section), name)
    last = coll[-1] if len(coll) else None
    defaults = to_property(spec, spec.default)
    item = coll.add()
    if spec.item == "INT_TABLE":
        item.key = key
        item.value = tuple(last.value) if last is not None else tuple(getattr(getattr(props, section), "count_per_object", (0, 1)))
    elif spec.item == "VECTOR":
        if last is not None:
            item.value = tuple(last.value)
        elif defaults:
            item.value = defaults[0]
    else:
        item.value = key
    return item


def remove_item(props, section: str, name: str, index: int) -> bool:
    spec_of(props, section, name)
    coll = getattr(getattr(props, section), name)
    if not 0 <= index < len(coll):
        return False
    coll.remove(index)
    return True
