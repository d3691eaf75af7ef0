"""The [train] config section: one dataclass, presets, TOML file and command line (stdlib only).

Precedence: dataclass defaults < ``--preset`` < TOML ``[train]`` table < command-line
flags. A bad key or value raises :class:`ConfigError` naming it and what is allowed.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path

from ..common.config_fields import ConfigError  # noqa: F401  (the one ConfigError, re-exported)
from ..scene.sensor_models import SENSOR_NAMES
from .backends import BACKENDS
from .balance import BALANCE_MODES
from .data import POSITIVES, QUALITY_TARGETS
from .depth_io import NORMALISATIONS

NETWORK_NAMES = ("ggcnn", "ggcnn2", "ggcnn_context")
PRECISIONS = ("auto", "bf16", "fp32")
SENSOR_CHOICES = ("mix", "none", *SENSOR_NAMES)


@dataclass
class TrainConfig:
    """Everything a training run depends on; written as config.json beside the model."""

    network: str = field(default="ggcnn", metadata={"help": f"network: {', '.join(NETWORK_NAMES)}"})
    epochs: int = field(default=30, metadata={"help": "epochs to train"})
    samples_per_epoch: int = field(default=400, metadata={"help": "augmented crops per epoch"})
    batch_size: int = field(default=8, metadata={"help": "crops per optimiser step"})
    lr: float = field(default=1e-3, metadata={"help": "Adam learning rate"})
    weight_decay: float = field(default=0.0, metadata={"help": "Adam weight decay"})
    lr_schedule: str = field(default="cosine", metadata={"help": "cosine (to 5 % of lr at the last step) or constant"})
    warmup_steps: int = field(default=50, metadata={"help": "optimiser steps of linear learning-rate warm-up (0: none)"})
    time_limit_s: float = field(default=0.0, metadata={"help": "stop after the epoch that passes this many seconds (0: no limit)"})
    seed: int = field(default=0, metadata={"help": "run seed: split, weights, augmentation"})
    val_fraction: float = field(default=0.2, metadata={"help": "fraction of scenes held out for validation"})
    heldout_fraction: float = field(default=0.2, metadata={"help": "fraction of object ids held out (object-wise split)"})
    val_samples: int = field(default=48, metadata={"help": "fixed validation crops for the validation loss"})
    # ground truth
    quality_target: str = field(default="one", metadata={"help": f"quality painted into the map: {', '.join(QUALITY_TARGETS)}"})
    min_quality: float = field(default=0.0, metadata={"help": "drop annotated grasps with a lower quality"})
    reachable_only: bool = field(default=True, metadata={"help": "only grasps passing --positives teach (false: every annotated grasp)"})
    positives: str = field(
        default="reachable", metadata={"help": f"which grasps are positives: {', '.join(POSITIVES)} (see model/data.py)"}
    )
    max_approach_deg: float = field(
        default=45.0, metadata={"help": "positives 'top_down' and 'executable': largest approach angle to the optical axis (deg)"}
    )
    exec_depth_m: float = field(
        default=0.025,
        metadata={
            "help": "positives 'executable': pad centre below the surface seen at the grasp centre (m), as the picking benchmark's --grasp-depth"
        },
    )
    graded_factor: float = field(
        default=0.5,
        metadata={"help": "positives 'graded': target of a top-down grasp the hand cannot execute, relative to an executable one"},
    )
    objects: tuple[str, ...] = field(default=(), metadata={"help": "comma-separated object ids to use (default all)"})
    scenes: tuple[str, ...] = field(default=(), metadata={"help": "comma-separated scene ids to use (default all)"})
    # input
    normalisation: str = field(default="minmax", metadata={"help": f"depth normalisation: {', '.join(NORMALISATIONS)}"})
    metric_offset_m: float = field(default=0.0, metadata={"help": "metres subtracted in 'metric' normalisation"})
    width_scale_px: float = field(default=150.0, metadata={"help": "width head = opening / this (pixels)"})
    crop_size: int = field(default=300, metadata={"help": "training crop (network pixels, multiple of 12)"})
    input_scale: float = field(
        default=1.0,
        metadata={
            "help": "network pixels per image pixel, in (0, 1]: 0.5 shows the network the image at half "
            "resolution, so its receptive field covers twice as much of the scene"
        },
    )
    # augmentation (training only)
    rotation_deg: float = field(default=180.0, metadata={"help": "random rotation within +-this"})
    zoom_min: float = field(default=0.8, metadata={"help": "smallest random magnification"})
    zoom_max: float = field(default=1.25, metadata={"help": "largest random magnification"})
    noise_std_m: float = field(default=0.001, metadata={"help": "depth noise std at 0 m"})
    noise_quadratic: float = field(default=0.0015, metadata={"help": "extra depth noise std per m^2 of depth"})
    holes_max: int = field(default=6, metadata={"help": "most elliptical dropouts per crop"})
    edge_dropout: float = field(default=0.3, metadata={"help": "probability of losing a depth-edge pixel"})
    positive_weight: float = field(default=1.0, metadata={"help": "loss weight of grasp pixels vs. the rest (1: GG-CNN's plain MSE)"})
    sensor: str = field(
        default="mix",
        metadata={
            "help": "sensor model on each crop's exact depth (scene/sensor_models.py): mix (a random sensor per "
            "crop among those whose range holds it), none (only the generic noise, holes and "
            f"edge dropout), or one of {', '.join(SENSOR_NAMES)}"
        },
    )
    balance: str = field(
        default="objects",
        metadata={"help": "crops centred on each object instance of a scene alike (objects) or on any grasp alike (grasps)"},
    )
    # compute
    precision: str = field(
        default="auto",
        metadata={
            "help": "training arithmetic: auto (bf16 where the CPU or GPU does bf16 natively: AMX, "
            "AVX-512 BF16, CUDA; else fp32 channels-last), bf16 (autocast, channels-last) or fp32"
        },
    )
    device: str = field(default="auto", metadata={"help": "auto (a CUDA GPU if present), cpu, cuda, cuda:N"})
    threads: int = field(default=0, metadata={"help": "CPU threads (0: all usable cores)"})
    eval_backend: str = field(default="fused", metadata={"help": "inference backend for validation accuracy (model/engine.py)"})
    top_k: int = field(default=5, metadata={"help": "predictions per image for top-k accuracy"})

    def __post_init__(self):
        self.objects = _as_tuple(self.objects)
        self.scenes = _as_tuple(self.scenes)
        self.validate()

    def validate(self) -> None:
        """Raise :class:`ConfigError` for the first bad value."""
        choices = {
            "network": NETWORK_NAMES,
            "quality_target": QUALITY_TARGETS,
            "normalisation": NORMALISATIONS,
            "positives": POSITIVES,
            "precision": PRECISIONS,
            "sensor": SENSOR_CHOICES,
            "balance": BALANCE_MODES,
            "lr_schedule": ("cosine", "constant"),
            "eval_backend": BACKENDS,
        }
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise ConfigError(f"train.{name} = {getattr(self, name)!r}: choose one of {', '.join(allowed)}")
        positive = (
            "epochs",
            "samples_per_epoch",
            "batch_size",
            "lr",
            "width_scale_px",
            "top_k",
            "zoom_min",
            "zoom_max",
            "max_approach_deg",
        )
        for name in positive:
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ConfigError(f"train.{name} = {v!r}: must be > 0")
        if not 0 <= self.exec_depth_m <= 0.2:
            raise ConfigError(f"train.exec_depth_m = {self.exec_depth_m!r}: must be in [0, 0.2] m")
        if not 0 <= self.graded_factor <= 1:
            raise ConfigError(f"train.graded_factor = {self.graded_factor!r}: must be in [0, 1]")
        for name in (
            "weight_decay",
            "warmup_steps",
            "time_limit_s",
            "metric_offset_m",
            "noise_std_m",
            "noise_quadratic",
            "holes_max",
            "threads",
            "val_samples",
            "rotation_deg",
            "positive_weight",
        ):
            if getattr(self, name) < 0:
                raise ConfigError(f"train.{name} = {getattr(self, name)!r}: must be >= 0")
        for name in ("val_fraction", "heldout_fraction"):
            if not 0 <= getattr(self, name) < 1:
                raise ConfigError(f"train.{name} = {getattr(self, name)!r}: must be in [0, 1)")
        for name in ("min_quality", "edge_dropout"):
            if not 0 <= getattr(self, name) <= 1:
                raise ConfigError(f"train.{name} = {getattr(self, name)!r}: must be in [0, 1]")
        if not 0 < self.input_scale <= 1:
            raise ConfigError(f"train.input_scale = {self.input_scale!r}: must be in (0, 1]")
        if self.crop_size < 12 or self.crop_size % 12:
            raise ConfigError(f"train.crop_size = {self.crop_size}: must be a positive multiple of 12 (GG-CNN's strides)")
        if self.zoom_min > self.zoom_max:
            raise ConfigError(f"train.zoom_min = {self.zoom_min} > zoom_max = {self.zoom_max}")
        if self.rotation_deg > 180:
            raise ConfigError(f"train.rotation_deg = {self.rotation_deg}: at most 180")

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["objects"], d["scenes"] = list(self.objects), list(self.scenes)
        return d


PRESETS = {
    "default": {},
    # the README's main command: a few minutes on 2 CPU cores with a 50-100 scene dataset
    # (lr 3e-3 and grasp pixels weighted 5x learn far faster from few samples than the paper's plain MSE, preset "paper");
    # positives "top_down": every grasp a hand coming down the optical axis may take (approach within 45 deg, not blocked
    # from above). The stricter "executable" (the Panda hand, executed as the picking benchmark does, touches nothing in
    # the depth image) leaves ~4 positives per demo scene (315 in 72 scenes of 12 objects, against ~5,800 "top_down"):
    # trained on those the network learned nothing (IoU top-1 0 %, 0 of 10 real images' top-1 grasps on the object),
    # trained on "top_down" it put 10 of 10 on the object (benchmarks/bench_realdepth.py, seed 0); the hand's room is
    # the planner's check (picking "+clearance"); "median" keeps heights metric, so the network sees the same object
    # heights under any camera; 144 px crops (the carriers' objects are 20-40 px) train ~4x faster per image than 300 px;
    # no wall-clock limit, so a loaded or slower machine trains the same network; quality target "quality": the
    # library's failed grasps (quality ~0) must not teach 1, and where grasps overlap the better one paints the angle
    "quick": {
        "epochs": 6,
        "samples_per_epoch": 640,
        "batch_size": 8,
        "val_samples": 32,
        "time_limit_s": 0.0,
        "lr": 3e-3,
        "positive_weight": 5.0,
        "positives": "top_down",
        "normalisation": "median",
        "crop_size": 144,
        "quality_target": "quality",
    },
    # Morrison et al. 2018: 300x300 crops, batch 8, fp32, longer training
    "paper": {"epochs": 50, "samples_per_epoch": 1000, "batch_size": 8, "precision": "fp32", "lr_schedule": "constant", "warmup_steps": 0},
}


def _as_tuple(v) -> tuple[str, ...]:
    if isinstance(v, str):
        return tuple(s.strip() for s in v.split(",") if s.strip())
    return tuple(str(s) for s in v)


def _coerce(name: str, value, source: str):
    """``value`` converted to the type of field ``name`` (TOML and strings accepted)."""
    f = {f.name: f for f in fields(TrainConfig)}[name]
    default = f.default
    try:
        if isinstance(default, bool):
            if isinstance(value, str):
                if value.lower() not in ("true", "false", "1", "0", "yes", "no"):
                    raise ValueError(value)
                return value.lower() in ("true", "1", "yes")
            if not isinstance(value, bool):
                raise ValueError(value)
            return value
        if isinstance(default, tuple):
            return _as_tuple(value)
        if isinstance(default, int):
            if isinstance(value, float) and not value.is_integer():
                raise ValueError(value)
            return int(value)
        if isinstance(default, float):
            return float(value)
        return str(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{source}: train.{name} = {value!r} is not a valid {type(default).__name__}") from None


def load_config(preset: str = "default", toml_path: str | Path | None = None, overrides: dict | None = None) -> TrainConfig:
    """A validated :class:`TrainConfig` from a preset, an optional TOML file and overrides."""
    if preset not in PRESETS:
        raise ConfigError(f"unknown preset {preset!r}; choose one of {', '.join(PRESETS)}")
    known = {f.name for f in fields(TrainConfig)}
    values = dict(PRESETS[preset])
    if toml_path is not None:
        path = Path(toml_path)
        try:
            doc = tomllib.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(f"{path}: config file not found") from None
        except tomllib.TOMLDecodeError as err:
            raise ConfigError(f"{path}: not valid TOML ({err})") from None
        table = doc.get("train", {})
        if not isinstance(table, dict):
            raise ConfigError(f"{path}: [train] must be a table")
        for key, value in table.items():
            if key not in known:
                raise ConfigError(f"{path}: unknown key train.{key}; valid keys: {', '.join(sorted(known))}")
            values[key] = _coerce(key, value, str(path))
    for key, value in (overrides or {}).items():
        if key not in known:
            raise ConfigError(f"unknown train option {key!r}; valid: {', '.join(sorted(known))}")
        if value is not None:
            values[key] = _coerce(key, value, "command line")
    try:
        return TrainConfig(**values)
    except ConfigError:
        raise
    except (TypeError, ValueError) as err:
        raise ConfigError(f"train config: {err}") from None


def add_config_arguments(parser: argparse.ArgumentParser) -> None:
    """One ``--flag`` per :class:`TrainConfig` field (default None: not given)."""
    group = parser.add_argument_group("training options (override preset and --config)")
    for f in fields(TrainConfig):
        flag = "--" + f.name.replace("_", "-")
        help_text = f"{f.metadata.get('help', '')} (default {f.default!r})".replace("%", "%%")  # argparse formats help with %
        if isinstance(f.default, bool):
            group.add_argument(flag, dest=f.name, action=argparse.BooleanOptionalAction, default=None, help=help_text)
        else:
            group.add_argument(flag, dest=f.name, default=None, metavar=f.name.upper(), help=help_text)


def overrides_from_args(args: argparse.Namespace) -> dict:
    """The config fields given on the command line."""
    return {f.name: getattr(args, f.name) for f in fields(TrainConfig) if getattr(args, f.name, None) is not None}
