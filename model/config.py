"""The [train] config section: one dataclass, presets, TOML file and command line (stdlib only).

Precedence: dataclass defaults < ``--preset`` < TOML ``[train]`` table < command-line
flags. A bad key or value raises :class:`ConfigError` naming it and what is allowed.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from ..common.config_fields import ConfigError, Section, choice, flag, integer, number, strings, text
from ..common.config_layers import add_section_arguments, file_layer, given_arguments, merge_layers
from ..scene.sensor_models import SENSOR_NAMES
from .backends import BACKENDS
from .balance import BALANCE_MODES
from .data import DISTRACTOR_MODES, GRADED_BY, POSITIVES, QUALITY_TARGETS, ROOM_LABELS
from .depth_io import NORMALISATIONS
from .maps import LABEL_PIXELS

NETWORK_NAMES = ("ggcnn", "ggcnn2", "ggcnn_context")
PRECISIONS = ("auto", "bf16", "fp32")
SENSOR_CHOICES = ("mix", "none", *SENSOR_NAMES)


@dataclass
class TrainConfig(Section):
    """Everything a training run depends on; written as config.json beside the model."""

    section = "train"
    network: str = choice("ggcnn", NETWORK_NAMES, help="network")
    epochs: int = integer(30, lo=1, help="epochs to train")
    samples_per_epoch: int = integer(400, lo=1, help="augmented crops per epoch (when scene_crops is 0)")
    scene_crops: int = integer(
        0, lo=0, help="augmented crops of every training scene per epoch, so an epoch is a pass over the dataset (0: samples_per_epoch)"
    )
    batch_size: int = integer(8, lo=1, help="crops per optimiser step")
    lr: float = number(1e-3, gt=0.0, help="Adam learning rate")
    weight_decay: float = number(0.0, lo=0.0, help="Adam weight decay")
    lr_schedule: str = choice("cosine", ("cosine", "constant"), help="cosine (to 5 % of lr at the last step) or constant")
    warmup_steps: int = integer(50, lo=0, help="optimiser steps of linear learning-rate warm-up (0: none)")
    ema_decay: float = number(
        0.0,
        lo=0.0,
        hi=0.9999,
        help="decay of an exponential moving average of the weights, updated every optimiser step; the average is what is "
        "validated, chosen and saved (0: the weights as trained; 0.99: about the last 100 steps)",
    )
    time_limit_s: float = number(0.0, lo=0.0, help="stop after the epoch that passes this many seconds (0: no limit)")
    seed: int = integer(0, lo=0, help="run seed: split, weights, augmentation")
    val_fraction: float = number(0.2, lo=0.0, hi=0.999, help="fraction of scenes held out for validation")
    heldout_fraction: float = number(0.2, lo=0.0, hi=0.999, help="fraction of object ids held out (object-wise split)")
    val_samples: int = integer(48, lo=0, help="fixed validation crops for the validation loss")
    # ground truth
    quality_target: str = choice("one", QUALITY_TARGETS, help="quality painted into the map")
    min_quality: float = number(0.0, lo=0.0, hi=1.0, help="drop annotated grasps with a lower quality")
    reachable_only: bool = flag(True, help="only grasps passing --positives teach (false: every annotated grasp)")
    positives: str = choice("reachable", POSITIVES, help="which grasps are positives (see model/data.py)")
    max_approach_deg: float = number(
        45.0, gt=0.0, hi=180.0, help="positives 'top_down' and 'executable': largest approach angle to the optical axis (deg)"
    )
    exec_depth_m: float = number(
        0.025,
        lo=0.0,
        hi=0.2,
        help="positives 'executable': pad centre below the surface seen at the grasp centre (m), as the picking benchmark's --grasp-depth",
    )
    graded_factor: float = number(
        0.5, lo=0.0, hi=1.0, help="positives 'graded': target of a top-down grasp that fails --graded-by, relative to one that passes"
    )
    graded_by: str = choice(
        "executable",
        GRADED_BY,
        help="positives 'graded': the hand label that grades, executable (touches nothing seen) or clear_of_carrier (touches no carrier pixel)",
    )
    room_head: str = choice(
        "none",
        ("none", *ROOM_LABELS),
        help="a fifth head that learns the hand's room from this hand label of every positive (clear_of_carrier: the "
        "top-down hand touches no carrier pixel; executable: it touches nothing seen); predict ranks by quality times room "
        "(none: no room head)",
    )
    distractors: str = choice(
        "negative",
        DISTRACTOR_MODES,
        help="distractors (unknown objects): negative (no positive pixel on one, the network learns quality 0 there), ignore "
        "(grasps touching one kept) or masked (their pixels out of the loss: the network learns nothing there); model/data.py",
    )
    label_pixels: str = choice(
        "rectangle",
        LABEL_PIXELS,
        help="the pixels a positive paints: rectangle (GG-CNN's centre third of its rectangle, whatever lies there) or "
        "grasped_object (only the grasped instance's pixels in it: no positive on the carrier's rim, a neighbour or packaging)",
    )
    objects: tuple[str, ...] = strings((), help="comma-separated object ids to use (default all)")
    scenes: tuple[str, ...] = strings((), help="comma-separated scene ids to use (default all)")
    # input
    normalisation: str = choice("minmax", NORMALISATIONS, help="depth normalisation")
    metric_offset_m: float = number(0.0, lo=0.0, help="metres subtracted in 'metric' normalisation")
    width_scale_px: float = number(150.0, gt=0.0, help="width head = opening / this (pixels)")
    crop_size: int = integer(300, lo=12, help="training crop (network pixels, multiple of 12)")
    input_scale: float = number(
        1.0,
        gt=0.0,
        hi=1.0,
        help="network pixels per image pixel, in (0, 1]: 0.5 shows the network the image at half "
        "resolution, so its receptive field covers twice as much of the scene",
    )
    # augmentation (training only)
    rotation_deg: float = number(180.0, lo=0.0, hi=180.0, help="random rotation within +-this")
    zoom_min: float = number(0.8, gt=0.0, help="smallest random magnification")
    zoom_max: float = number(1.25, gt=0.0, help="largest random magnification")
    noise_std_m: float = number(0.001, lo=0.0, help="depth noise std at 0 m")
    noise_quadratic: float = number(0.0015, lo=0.0, help="extra depth noise std per m^2 of depth")
    holes_max: int = integer(6, lo=0, help="most elliptical dropouts per crop")
    edge_dropout: float = number(0.3, lo=0.0, hi=1.0, help="probability of losing a depth-edge pixel")
    positive_weight: float = number(1.0, lo=0.0, help="loss weight of grasp pixels vs. the rest (1: GG-CNN's plain MSE)")
    focus_grasps: float = number(0.8, lo=0.0, hi=1.0, help="share of training crops centred near a ground-truth grasp")
    focus_negatives: float = number(
        0.0, lo=0.0, hi=1.0, help="share of training crops centred on a carrier, packaging or distractor (the rest: anywhere)"
    )
    sensor: str = choice(
        "mix",
        SENSOR_CHOICES,
        help="sensor model on each crop's exact depth (scene/sensor_models.py): mix (a random sensor per "
        "crop among those whose range holds it), none (only the generic noise, holes and edge dropout), or one sensor",
    )
    sensor_generic_share: float = number(
        0.0,
        lo=0.0,
        hi=1.0,
        help="with sensor mix: share of crops that get only the generic noise (as sensor none) instead of a sensor model, "
        "so the network also sees depth as nearly exact as a simulator's or a high-end sensor's",
    )
    occluders: float = number(
        0.0,
        lo=0.0,
        hi=1.0,
        help="share of crops that get a foreground occluder (model/occluders.py: a robot link, the gripper's fingers, a cable "
        "duct nearer to the camera than the carrier), on which no grasp is learned",
    )
    balance: str = choice(
        "objects",
        BALANCE_MODES,
        help="crops centred on each object instance of a scene alike (objects), then on each grasp type of it alike (objects+types: "
        "approach top-down / oblique / side, model/balance.py), or on any grasp alike (grasps)",
    )
    # compute
    precision: str = choice(
        "auto",
        PRECISIONS,
        help="training arithmetic: auto (bf16 where the CPU or GPU does bf16 natively: AMX, "
        "AVX-512 BF16, CUDA; else fp32 channels-last), bf16 (autocast, channels-last) or fp32",
    )
    device: str = text("auto", help="auto (a CUDA GPU if present), cpu, cuda, cuda:N")
    threads: int = integer(0, lo=0, help="CPU threads (0: all usable cores)")
    eval_backend: str = choice("fused", BACKENDS, help="inference backend for validation accuracy (model/engine.py)")
    top_k: int = integer(5, lo=1, help="predictions per image for top-k accuracy")

    def validate(self) -> None:
        """Checks across fields (each field is checked against its declaration before)."""
        if self.crop_size % 12:
            raise ConfigError(f"[train] crop_size = {self.crop_size}: must be a positive multiple of 12 (GG-CNN's strides)")
        if self.zoom_min > self.zoom_max:
            raise ConfigError(f"[train] zoom_min = {self.zoom_min} > zoom_max = {self.zoom_max}")
        if self.focus_grasps + self.focus_negatives > 1:
            raise ConfigError(
                f"[train] focus_grasps + focus_negatives = {self.focus_grasps} + {self.focus_negatives}: shares of the crops, at most 1 together"
            )

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["objects"], d["scenes"] = list(self.objects), list(self.scenes)
        return d

    @classmethod
    def from_saved(cls, table: dict, source: str) -> TrainConfig:
        """The config a model was trained with, from its model.json ``train`` table (``source`` names the file).
        Keys this version no longer knows are left out, keys it added take their defaults."""
        known = {f.name for f in dataclasses.fields(cls)}
        try:
            return cls(**{k: v for k, v in table.items() if k in known})
        except ConfigError as err:
            raise ConfigError(f"{source}: {err}; retrain the model or correct the value there") from None


PRESETS = {
    "default": {},
    # the README's main command: a few minutes on 2 CPU cores with a 50-100 scene dataset
    # (lr 3e-3 and grasp pixels weighted 5x learn far faster from few samples than the paper's plain MSE, preset "paper");
    # positives "top_down": every grasp a hand coming down the optical axis may take (approach within 45 deg, not blocked
    # from above). The stricter "executable" (the Panda hand, executed as the picking benchmark does, touches nothing in
    # the depth image) leaves ~4 positives per demo scene (315 in 72 scenes of 12 objects, against ~5,800 "top_down"):
    # trained on those the network learned nothing (IoU top-1 0 %, 0 of 10 real images' top-1 grasps on the object),
    # trained on "top_down" it put 10 of 10 on the object (benchmarks/bench_realdepth.py, seed 0); on the same data
    # "clear_of_carrier" put 5 of 10 there and "graded" 7, and neither lifted the network alone in the picking
    # benchmark's classic or scene bins (its carrier hits stayed); the hand's room is
    # the planner's check (picking "+clearance"); "median" keeps heights metric, so the network sees the same object
    # heights under any camera; 144 px crops (the carriers' objects are 20-40 px) train ~4x faster per image than 300 px;
    # no wall-clock limit, so a loaded or slower machine trains the same network; quality target "quality": the
    # library's failed grasps (quality ~0) must not teach 1, and where grasps overlap the better one paints the angle;
    # 30 % of the crops centred on the carrier, packaging or a distractor (10 % anywhere): with the 80 / 0 / 20 split of
    # the default, crops near the targets outnumbered the rest and the network took large unknown surfaces for objects
    # (real depth top-1 on the object 10, 5, 0 of 10 for training seeds 0, 1, 2 on the demo's data, fp32; with 60 / 30 / 10:
    # 10, 9, 10, and 9, 9, 0 with bf16 autocast); half the crops on the generic noise instead of a sensor model (the
    # simulated closed loop: classic bins pile / packed success, means of seeds 0-2, 62.9 / 55.2 -> 72.7 / 78.2 %) and
    # 30 % with a foreground occluder (without them the share put its top-1 on the robot in the real images' foreground:
    # 10, 7, 3 of 10 on the object; with them 10, 10, 10); the room head "clear_of_carrier" (the hand meeting the carrier is
    # the commonest failure of every planner alone): GG-CNN alone ahead of the highest point in 23 of its 24 scene-bin
    # comparisons (seeds 0-2 in bf16 and fp32, AVX-512 BF16 CPU; without it 16 of 24), classic bins success means pile /
    # packed 68.8 / 71.3 -> 73.4 / 76.8 % (bf16), 66.7 / 71.1 -> 70.7 / 79.3 % (fp32); its room ranks only inside a
    # workspace and without a hand check (model/postprocess.py), so real depth (no workspace) stays ranked by quality
    "quick": {
        "epochs": 6,
        "samples_per_epoch": 640,
        "batch_size": 8,
        "val_samples": 32,
        "time_limit_s": 0.0,
        "lr": 3e-3,
        "positive_weight": 5.0,
        "focus_grasps": 0.6,
        "focus_negatives": 0.3,
        "positives": "top_down",
        "normalisation": "median",
        "crop_size": 144,
        "quality_target": "quality",
        "sensor_generic_share": 0.5,
        "occluders": 0.3,
        "room_head": "clear_of_carrier",
    },
    # Morrison et al. 2018: 300x300 crops, batch 8, fp32, longer training
    "paper": {"epochs": 50, "samples_per_epoch": 1000, "batch_size": 8, "precision": "fp32", "lr_schedule": "constant", "warmup_steps": 0},
}

# the quick preset's settings for datasets of hundreds of scenes or more: an epoch is a pass over the dataset (four
# crops of every training scene), so training grows with the data (the demo's paper and large presets); the generic-noise
# share, the occluders and the room head stay off there until they are measured at that scale
PRESETS["scaled"] = {
    **PRESETS["quick"],
    **{"epochs": 10, "scene_crops": 4, "val_samples": 64, "sensor_generic_share": 0.0, "occluders": 0.0, "room_head": "none"},
}


def load_config(preset: str = "default", toml_path: str | Path | None = None, overrides: dict | None = None) -> TrainConfig:
    """A validated :class:`TrainConfig`: the preset, then the ``[train]`` table of an optional TOML file,
    then ``overrides`` ({key: value}; None: not given; strings as typed on a command line)."""
    if preset not in PRESETS:
        raise ConfigError(f"unknown preset {preset!r}; choose one of {', '.join(PRESETS)}")
    given = {k: v for k, v in (overrides or {}).items() if v is not None}
    layers = [(f"preset {preset}", {"train": PRESETS[preset]}), *file_layer(toml_path, only=("train",)), ("command line", {"train": given})]
    return TrainConfig(**merge_layers({"train": TrainConfig}, layers)["train"])


def add_config_arguments(parser) -> None:
    """One ``--flag`` per :class:`TrainConfig` field (default None: not given)."""
    add_section_arguments(parser, TrainConfig, "training options (override preset and --config)")


def overrides_from_args(args) -> dict:
    """The config fields given on the command line."""
    return given_arguments(args, TrainConfig)
