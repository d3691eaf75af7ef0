"""Options of the dataset commands: one dataclass per section, from TOML and the command line.

A TOML file may hold ``[export]``, ``[stats]`` and ``[pictures]`` sections (and
``[synthetic]``, see scene/synthetic.py); command-line flags override it. An unknown
key or a bad value raises :class:`ConfigError` naming the section, the key and the fix.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..common.config_fields import (  # noqa: F401  (ConfigError: the one ConfigError, re-exported)
    ConfigError,
    Section,
    choice,
    dumps_toml,
    flag,
    integer,
    number,
    section_to_dict,
    text,
)
from ..common.config_layers import file_layer, merge_layers

FORMATS = ("coco", "bop", "jacquard", "cornell")


@dataclass(frozen=True)
class ExportConfig(Section):
    """Export options. Qualities are 0..1; depth_scale in mm per PNG count (BOP)."""

    section = "export"
    format: str = choice("coco", FORMATS, help="export format")
    include_packaging: bool = flag(False, help="COCO: a 'packaging' category for packaging instances")
    min_visible_px: int = integer(1, lo=1, help="COCO, BOP: leave out instances with fewer visible pixels (COCO has no empty masks)")
    link_images: bool = flag(False, help="hard-link RGB files instead of copying (same file system)")
    bop_split: str = text("train_pbr", help="BOP split folder name")
    bop_images_per_scene: int = integer(1000, lo=1, help="BOP: bingrasp scenes per BOP scene")
    depth_scale: float = number(0.1, gt=0.0, hi=10.0, help="BOP: millimetres per depth PNG count, e.g. 0.1 or 1.0")
    positive_min_quality: float = number(0.5, lo=0.0, hi=1.0, help="Jacquard / Cornell cpos: reachable grasps at or above this quality")
    negative_max_quality: float = number(0.5, lo=0.0, hi=1.0, help="Cornell cneg: rejected grasps, or quality below this")
    decimals: int = integer(3, lo=0, hi=6, help="decimals in grasp text files")

    def validate(self) -> None:
        if self.negative_max_quality > self.positive_min_quality:
            raise ConfigError("[export] negative_max_quality must not exceed positive_min_quality (a grasp would be both)")
        if not self.bop_split.replace("_", "").isalnum():
            raise ConfigError(f"[export] bop_split = {self.bop_split!r}: letters, digits and '_' only")


@dataclass(frozen=True)
class StatsConfig(Section):
    """Bias report options: dominance thresholds are shares (0..1)."""

    section = "stats"
    object_dominance: float = number(0.5, gt=0.0, hi=1.0, help="warn when one object holds more of the reachable grasps")
    overrepresentation: float = number(2.0, gt=1.0, help="warn when an object's grasp share exceeds this times its instance share")
    parallel_face_share: float = number(0.8, gt=0.0, hi=1.0, help="warn when more reachable grasps than this close on parallel faces")
    parallel_face_deg: float = number(10.0, gt=0.0, hi=89.9, help="contact normals within this of opposite count as parallel faces (deg)")
    sparse_fill: float = number(
        0.1, gt=0.0, hi=1.0, help="warn 'bins are sparse' when no scene's objects fill this share of the carrier's inner volume"
    )
    rebuild_index: bool = flag(False, help="rebuild index.sqlite from the annotations first")


@dataclass(frozen=True)
class PicturesConfig(Section):
    """Overlay options."""

    section = "pictures"
    max_scenes: int = integer(0, lo=0, help="overlays for at most this many scenes (0: every scene)")
    sheet_scenes: int = integer(24, lo=1, help="scenes on the contact sheet")
    sheet_columns: int = integer(6, lo=1, help="contact sheet columns")
    thumb_width: int = integer(320, lo=1, help="contact sheet thumbnail width in pixels")
    show_rejected: bool = flag(True, help="draw rejected grasps (faint, with their reason)")
    max_grasps: int = integer(400, lo=1, help="grasps drawn per scene, best quality first")


def build(cls, section: str, toml_path, cli_values: dict):
    """``cls`` from the ``[section]`` table of the TOML file at ``toml_path`` (None: none), overridden by the
    non-None ``cli_values``; every key and value checked, errors naming the file or the command line."""
    given = {k: v for k, v in cli_values.items() if v is not None}
    layers = [*file_layer(toml_path, only=(section,)), ("command line", {section: given})]
    return cls(**merge_layers({section: cls}, layers)[section])


def to_toml(section: str, cfg) -> str:
    """The config as a TOML section, written next to the outputs."""
    return dumps_toml({section: section_to_dict(cfg)})
