"""Options of the dataset commands: one dataclass per section, from TOML and the command line.

A TOML file may hold ``[export]``, ``[stats]`` and ``[pictures]`` sections (and
``[synthetic]``, see scene/synthetic.py); command-line flags override it. An unknown
key or a bad value raises :class:`ConfigError` naming the section, the key and the fix.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, fields
from pathlib import Path

from ..common.config_fields import ConfigError  # noqa: F401  (the one ConfigError, re-exported)
from ..common.toml_files import read_toml

FORMATS = ("coco", "bop", "jacquard", "cornell")


@dataclass(frozen=True)
class ExportConfig:
    """Export options. Qualities are 0..1; depth_scale in mm per PNG count (BOP)."""

    format: str = "coco"
    include_packaging: bool = False  # COCO: a 'packaging' category for packaging instances
    min_visible_px: int = 1  # instances with fewer visible pixels are left out (COCO, BOP)
    link_images: bool = False  # hard-link RGB files instead of copying (same file system)
    bop_split: str = "train_pbr"
    bop_images_per_scene: int = 1000
    depth_scale: float = 0.1  # BOP: depth_mm = png * depth_scale
    positive_min_quality: float = 0.5  # Jacquard / Cornell cpos: reachable grasps at or above
    negative_max_quality: float = 0.5  # Cornell cneg: rejected grasps, or quality below this
    decimals: int = 3

    def __post_init__(self):
        if self.format not in FORMATS:
            raise ConfigError(f"export.format = {self.format!r}: choose one of {', '.join(FORMATS)}")
        if self.min_visible_px < 1:
            raise ConfigError(f"export.min_visible_px = {self.min_visible_px}: must be at least 1 (COCO has no empty masks)")
        if not 0 < self.depth_scale <= 10:
            raise ConfigError(f"export.depth_scale = {self.depth_scale}: use a value in (0, 10] mm per count, e.g. 0.1 or 1.0")
        if self.bop_images_per_scene < 1:
            raise ConfigError(f"export.bop_images_per_scene = {self.bop_images_per_scene}: must be at least 1")
        for name in ("positive_min_quality", "negative_max_quality"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"export.{name} = {getattr(self, name)}: must be in [0, 1]")
        if self.negative_max_quality > self.positive_min_quality:
            raise ConfigError("export.negative_max_quality must not exceed positive_min_quality (a grasp would be both)")
        if not 0 <= self.decimals <= 6:
            raise ConfigError(f"export.decimals = {self.decimals}: use 0 to 6")
        if not self.bop_split.replace("_", "").isalnum():
            raise ConfigError(f"export.bop_split = {self.bop_split!r}: letters, digits and '_' only")


@dataclass(frozen=True)
class StatsConfig:
    """Bias report options: dominance thresholds are shares (0..1)."""

    object_dominance: float = 0.5  # warn when one object holds more of the reachable grasps
    overrepresentation: float = 2.0  # ... or more than this times its share of instances
    parallel_face_share: float = 0.8  # warn when more reachable grasps than this close on parallel faces
    parallel_face_deg: float = 10.0  # contact normals within this of opposite count as parallel faces
    sparse_fill: float = 0.1  # warn "bins are sparse" when no scene's objects fill this share of the carrier's inner volume
    rebuild_index: bool = False  # rebuild index.sqlite from the annotations first

    def __post_init__(self):
        for name in ("object_dominance", "parallel_face_share", "sparse_fill"):
            if not 0.0 < getattr(self, name) <= 1.0:
                raise ConfigError(f"stats.{name} = {getattr(self, name)}: must be in (0, 1]")
        if self.overrepresentation <= 1.0:
            raise ConfigError(f"stats.overrepresentation = {self.overrepresentation}: must be above 1")
        if not 0.0 < self.parallel_face_deg < 90.0:
            raise ConfigError(f"stats.parallel_face_deg = {self.parallel_face_deg}: use (0, 90) degrees")


@dataclass(frozen=True)
class PicturesConfig:
    """Overlay options."""

    max_scenes: int = 0  # 0 = every scene gets its overlays
    sheet_scenes: int = 24  # scenes on the contact sheet
    sheet_columns: int = 6
    thumb_width: int = 320
    show_rejected: bool = True
    max_grasps: int = 400  # per scene, best quality first

    def __post_init__(self):
        for name in ("sheet_scenes", "sheet_columns", "thumb_width", "max_grasps"):
            if getattr(self, name) < 1:
                raise ConfigError(f"pictures.{name} = {getattr(self, name)}: must be at least 1")
        if self.max_scenes < 0:
            raise ConfigError(f"pictures.max_scenes = {self.max_scenes}: 0 (all) or a positive count")


def read_section(path: str | Path | None, section: str) -> dict:
    """The ``[section]`` table of a TOML file ({} without a file)."""
    if path is None:
        return {}
    path = Path(path)
    doc = read_toml(path, ConfigError)
    table = doc.get(section, {})
    if not isinstance(table, dict):
        raise ConfigError(f"{path}: [{section}] must be a table")
    return table


def build(cls, toml_values: dict, cli_values: dict, source: str = "config"):
    """``cls`` from TOML values overridden by the non-None command-line values, with checked keys and types."""
    known = {f.name: f for f in fields(cls)}
    merged = {}
    for key, value in {**toml_values, **{k: v for k, v in cli_values.items() if v is not None}}.items():
        if key not in known:
            raise ConfigError(
                f"{source}: unknown option {key!r} for [{cls.__name__.removesuffix('Config').lower()}]; known: {', '.join(known)}"
            )
        want = type(known[key].default)
        if want is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if want is tuple and isinstance(value, list):
            value = tuple(value)
        if not isinstance(value, want) or (want is int and isinstance(value, bool)):
            raise ConfigError(f"{source}: option {key!r} must be {want.__name__}, got {value!r}")
        merged[key] = value
    return cls(**merged)


def to_toml(section: str, cfg) -> str:
    """The config as a TOML section, written next to the outputs."""
    lines = [f"[{section}]"]
    for key, value in dataclasses.asdict(cfg).items():
        if isinstance(value, bool):
            text = "true" if value else "false"
        elif isinstance(value, str):
            text = '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
        elif isinstance(value, (list, tuple)):
            text = "[" + ", ".join(repr(v) for v in value) + "]"
        else:
            text = repr(value)
        lines.append(f"{key} = {text}")
    return "\n".join(lines) + "\n"
