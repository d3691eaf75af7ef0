"""The scene config: one dataclass per section, read from TOML and ``--set`` overrides (no bpy).

The sections of the cell (carrier to distractors) are in :mod:`.config_sections`; render and
reachability, the presets and the TOML reading and writing are here.

Every random quantity is an interval ``[low, high]`` or a choice list, so the rules
of a scene are explicit. Units: metres, kilograms, watts, kelvin; angles in degrees
in the config (``_deg`` keys), radians inside. :func:`load_config` reads a file,
applies overrides and presets and validates; :func:`config_to_toml` writes the
resolved config next to the output.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from ..common.config_fields import (
    ConfigError,
    Section,
    build_section,
    choice,
    dumps_toml,
    flag,
    integer,
    number,
    section_to_dict,
    vectors,
)
from ..common.config_layers import file_layer, merge_layers, set_tables
from .config_sections import (  # noqa: F401  (the sections are part of this module's API)
    CARRIER_COLORS,
    DISTRACTOR_INSIDE_SHAPES,
    DISTRACTOR_OUTSIDE_SHAPES,
    ENGINES,
    LIGHT_TYPES,
    CameraConfig,
    CarrierConfig,
    DistractorsConfig,
    LightsConfig,
    ObjectsConfig,
    PackagingConfig,
    PhysicsConfig,
    TableConfig,
)

RENDER_PRESETS = {
    "quick": {"engine": "CYCLES", "samples": 8, "denoise": True, "denoise_quality": "FAST", "denoise_prefilter": "FAST", "max_bounces": 4},
    "final": {
        "engine": "CYCLES",
        "samples": 32,
        "denoise": True,
        "denoise_quality": "HIGH",
        "denoise_prefilter": "ACCURATE",
        "max_bounces": 8,
    },
    "eevee": {"engine": "EEVEE", "eevee_samples": 16},
    "preview": {"engine": "WORKBENCH"},
    "labels": {"engine": "NONE"},
}


# scene presets: whole-section values applied under the TOML file and --set (which win key by key)
SCENE_PRESETS = {
    # shallow, wide Euro containers (outside 600 x 400 and 400 x 300 mm, 100-160 mm high) as in the picking benchmark
    # (560 x 360 x 120 mm inside): the Panda's 204 mm palm meets the walls of the default 120-280 mm deep carriers,
    # which leaves few grasps a top-down hand can execute to learn from
    # (the camera of a real cell over them: 0.55-1.2 m, tilted up to 30 deg, the picking benchmark's 0.9 m inside)
    "shallow": {"carrier": {"footprints_m": [[0.4, 0.3], [0.6, 0.4]], "height_m": [0.10, 0.16]}, "camera": {"height_m": [0.55, 1.2]}},
    # the earlier bird's-eye scenes: camera nearly straight down over the whole carrier, no table, no distractors
    "topdown": {
        "carrier": {"tray_probability": 0.0},
        "camera": {"height_m": [0.75, 1.1], "tilt_deg": [0.0, 6.0], "look_at_fraction": [0.0, 0.0], "fit_probability": 1.0},
        "table": {"enabled": False},
        "distractors": {"inside_count": [0, 0], "outside_count": [0, 0]},
    },
    # a slanted view of a few objects on a tray on a table with clutter around (what a real single-object image shows)
    "tabletop": {
        "carrier": {"tray_probability": 1.0, "footprints_m": [[0.6, 0.4], [0.8, 0.6]]},
        "camera": {"height_m": [0.5, 0.9], "tilt_deg": [15.0, 35.0], "fit_probability": 0.0},
        "objects": {"total_count": [1, 4]},
        "packaging": {"flips_count": [0, 4], "crumpled_count": [0, 1]},
        "distractors": {"outside_count": [2, 6]},
    },
}


@dataclass(frozen=True)
class RenderConfig(Section):
    """RGB rendering. Depth and masks never come from the renderer (exact ray casts)."""

    section = "render"

    preset: str = choice("", ("", *RENDER_PRESETS), "quick, final, eevee, preview or labels (no RGB); explicit keys win")
    engine: str = choice("CYCLES", ENGINES)
    device: str = choice("CPU", ("CPU", "GPU"))
    samples: int = integer(32, lo=1, hi=65536)
    denoise: bool = flag(True)
    denoiser: str = choice("OPENIMAGEDENOISE", ("OPENIMAGEDENOISE", "OPTIX"))
    denoise_quality: str = choice("HIGH", ("HIGH", "BALANCED", "FAST"))
    denoise_prefilter: str = choice("ACCURATE", ("ACCURATE", "FAST", "NONE"))
    max_bounces: int = integer(8, lo=0, hi=1024)
    eevee_samples: int = integer(16, lo=1, hi=65536)
    threads: int = integer(0, lo=0, hi=1024, help="0: all cores")
    view_transform: str = choice("Standard", ("Standard", "AgX", "Filmic"))
    depth_png_scale_m: float = number(0.001, lo=1e-6, help="metres per count of depth_mm.png")
    png_compression: int = integer(3, lo=0, hi=9, help="zlib level of the 16-bit PNGs")


@dataclass(frozen=True)
class ReachabilityConfig(Section):
    """Gripper geometry (Franka Panda hand by default, grasp frame of the library schema) and checks."""

    section = "reachability"

    cone_half_angle_deg: float = number(45.0, lo=0.0, hi=180.0, help="approach must lie within this angle of straight down")
    pregrasp_distance_m: float = number(0.1, lo=0.0, hi=2.0, help="start of the straight approach, back along the approach axis")
    stroke_m: float = number(0.08, lo=0.001, help="largest opening")
    min_width_m: float = number(0.0, lo=0.0)
    opening_margin_m: float = number(0.01, lo=0.0, help="fingers open to width + margin (capped at the stroke)")
    finger_width_m: float = number(0.02, lo=0.001, help="finger size along grasp x (the jaw size)")
    finger_thickness_m: float = number(0.012, lo=0.0005, help="finger size along the closing axis y")
    finger_length_m: float = number(0.05, lo=0.001, help="from the hand's face to the fingertip, along z")
    pad_length_m: float = number(0.018, lo=0.001, help="pad length along z; the grasp origin is at the pad centre")
    palm_size_m: tuple = vectors(((0.06, 0.2, 0.08),), 3, lo=0.0, help="hand body x, y, z behind the fingers ([[0,0,0]]: no hand check)")
    rays_per_side: int = integer(3, lo=2, hi=16, help="ray grid per finger cross-section side")
    use_library_gripper: bool = flag(True, "take stroke and finger size from the library object when it lists them")


SECTIONS = {
    "carrier": CarrierConfig,
    "objects": ObjectsConfig,
    "physics": PhysicsConfig,
    "packaging": PackagingConfig,
    "lights": LightsConfig,
    "camera": CameraConfig,
    "table": TableConfig,
    "distractors": DistractorsConfig,
    "render": RenderConfig,
    "reachability": ReachabilityConfig,
}


@dataclass(frozen=True)
class SceneConfig:
    carrier: CarrierConfig = dataclasses.field(default_factory=CarrierConfig)
    objects: ObjectsConfig = dataclasses.field(default_factory=ObjectsConfig)
    physics: PhysicsConfig = dataclasses.field(default_factory=PhysicsConfig)
    packaging: PackagingConfig = dataclasses.field(default_factory=PackagingConfig)
    lights: LightsConfig = dataclasses.field(default_factory=LightsConfig)
    camera: CameraConfig = dataclasses.field(default_factory=CameraConfig)
    table: TableConfig = dataclasses.field(default_factory=TableConfig)
    distractors: DistractorsConfig = dataclasses.field(default_factory=DistractorsConfig)
    render: RenderConfig = dataclasses.field(default_factory=RenderConfig)
    reachability: ReachabilityConfig = dataclasses.field(default_factory=ReachabilityConfig)

    def to_dict(self) -> dict:
        return {name: section_to_dict(getattr(self, name)) for name in SECTIONS}


def config_from_dict(tables: dict, source: str = "<config>") -> SceneConfig:
    """A validated :class:`SceneConfig` from ``{section: {key: value}}``; the render preset fills unset keys."""
    tables = {k: dict(v) if isinstance(v, dict) else v for k, v in (tables or {}).items()}
    for name, table in tables.items():
        if name not in SECTIONS:
            raise ConfigError(f"{source}: unknown section [{name}]; known: {', '.join('[' + s + ']' for s in SECTIONS)}")
        if not isinstance(table, dict):
            raise ConfigError(f"{source}: '{name}' must be a section [{name}], not a value")
    render = tables.get("render", {})
    preset = render.get("preset", "")
    if preset:
        if preset not in RENDER_PRESETS:
            raise ConfigError(f"[render] preset: {preset!r} is not one of {', '.join(RENDER_PRESETS)}")
        tables["render"] = {**RENDER_PRESETS[preset], **render}
    try:
        sections = {name: build_section(cls, tables.get(name), name) for name, cls in SECTIONS.items()}
    except ConfigError as err:
        raise ConfigError(f"{source}: {err}") from None
    return SceneConfig(**sections)


def scene_preset_names(scene_preset) -> tuple[str, ...]:
    """Scene preset names in the order they are applied: ``None`` or ``""`` (none), one name, or a sequence of names."""
    names = (scene_preset,) if isinstance(scene_preset, str) else tuple(scene_preset or ())
    names = tuple(name for name in names if name)
    for name in names:
        if name not in SCENE_PRESETS:
            raise ConfigError(f"scene preset {name!r}: choose one of {', '.join(SCENE_PRESETS)}")
    if len(set(names)) < len(names):
        raise ConfigError(f"scene presets {', '.join(names)}: a preset is named twice; name each once")
    return names


def load_config(path: str | Path | None = None, overrides=(), preset: str | None = None, scene_preset=None) -> SceneConfig:
    """Read a TOML config (``None``: defaults) over scene presets, apply ``section.key=value`` overrides and a render preset.

    ``scene_preset`` is one name or a sequence of names, applied in order (a later one wins key by key:
    ``("shallow", "topdown")`` gives bird's-eye views of shallow Euro containers)."""
    layers = [(f"scene preset {name}", SCENE_PRESETS[name]) for name in scene_preset_names(scene_preset)]
    layers += [*file_layer(path or None), ("--set", set_tables(overrides))]
    tables = merge_layers(SECTIONS, layers)  # each key checked in the layer it comes from, so errors name it
    source = str(Path(path).expanduser()) if path else "<defaults>"
    if preset:
        tables.setdefault("render", {})["preset"] = preset
    return config_from_dict(tables, source)


def config_to_toml(config: SceneConfig, header: str = "bingrasp scene config (resolved: every key, presets applied)") -> str:
    return dumps_toml(config.to_dict(), header)
