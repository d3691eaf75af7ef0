"""Configuration of a grasp simulation run: one dataclass per TOML section.

Sections (all optional in ``sim.toml``): ``[objects]``, ``[skeleton]``,
``[candidates]``, ``[trials]``, ``[physics]``, ``[gripper]``. Values are applied in
the order preset -> TOML file -> command line; an unknown key or a bad value raises
:class:`ConfigError` naming the section, the key and what is allowed.
Units: metres, kilograms, newtons, seconds, radians (degrees only where a key says ``_deg``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from ..common.config_fields import (  # noqa: F401  (ConfigError: the one ConfigError, re-exported)
    ConfigError,
    Section,
    choice,
    flag,
    integer,
    interval,
    number,
    numbers,
    optional_interval,
)
from ..common.config_layers import file_layer, merge_layers
from .gripper import GripperSpec, gripper_from_config

DISTRIBUTIONS = ("log-uniform", "uniform")
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}


@dataclass(frozen=True)
class ObjectsConfig(Section):
    section = "objects"
    unit: str = choice("m", tuple(UNITS), help="unit of the input meshes")
    max_size_factor: float = number(4.0, gt=0.0, help="refuse objects whose smallest extent exceeds this many strokes")
    min_size_m: float = number(0.004, lo=0.0)
    fill_holes_max_faces: int = integer(64, lo=0, help="only holes bounded by this few edges are filled")
    decompose: str = choice("coacd", ("coacd", "vhacd", "hull"))
    decompose_threshold: float = number(0.08, gt=0.0, hi=1.0, help="CoACD concavity threshold")
    decompose_resolution: int = integer(1000, lo=1, help="CoACD sampling resolution")
    decompose_mcts_iterations: int = integer(80, lo=1, help="CoACD search effort (its default 150 is several times slower)")
    convex_ratio: float = number(0.97, lo=0.0, hi=1.0, help="volume / hull volume above which an object counts as convex")
    max_parts: int = integer(16, lo=1)
    max_hull_vertices: int = integer(24, lo=4, help="per convex part: fewer vertices, faster contacts")


@dataclass(frozen=True)
class SkeletonConfig(Section):
    section = "skeleton"
    target_vertices: int = integer(1500, lo=1, help="the mesh is resampled to about this many vertices before contraction")
    iterations: int = integer(30, lo=1)
    contraction_gain: float = number(2.0, gt=0.0, help="s_L of Au et al. 2008 (they suggest 3; 2 stops closer to the curve)")
    initial_contraction_weight: float = number(0.01, gt=0.0, help="W_L0 over the square root of the mean face area (unit-size mesh)")
    attraction_weight: float = number(1.0, gt=0.0, help="W_H0")
    stop_area_ratio: float = number(0.08, gt=0.0, hi=1.0, help="stop once the area has shrunk below this fraction")
    num_points: int = integer(300, lo=1, help="skeleton points kept for display")
    n_clusters: int = integer(0, lo=0, help="0: from the object size and the finger width")
    cluster_radius_m: float = number(0.0, lo=0.0, help="0: the gripper's finger width")
    max_clusters: int = integer(12, lo=1)


@dataclass(frozen=True)
class CandidatesConfig(Section):
    section = "candidates"
    n_azimuth: int = integer(12, lo=1)
    n_elevation: int = integer(7, lo=1, help="elevations from -90 to +90 degrees, poles counted once")
    n_roll: int = integer(4, lo=1, help="jaw rolls in [0, 180) degrees")
    depth_offsets_m: tuple = numbers((0.0, 0.006, 0.012), lo=0.0, min_len=1, help="back-offs along -approach tried in order")
    clearance_m: float = number(0.005, lo=0.0, help="pre-grasp opening per side beyond the object")
    min_width_m: float = number(0.003, lo=0.0)
    max_candidates: int = integer(400, lo=1, help="per object, a seeded subsample above this")
    stable_poses: int = integer(8, lo=0, help="top-down approaches in up to this many likely resting poses (0: none)")
    stable_cumulative: float = number(0.9, gt=0.0, hi=1.0, help="... or fewer, once their probabilities add up to this")
    stable_rolls: int = integer(6, lo=1, help="jaw rolls in [0, 180) degrees of those approaches")
    max_stable_candidates: int = integer(96, lo=0, help="per object, a seeded subsample above this")
    pad_rays: int = integer(5, lo=1, help="rays per pad side (pad_rays x pad_rays per finger)")


@dataclass(frozen=True)
class TrialsConfig(Section):
    section = "trials"
    min_trials: int = integer(10, lo=1)
    max_trials: int = integer(40, lo=1)
    batch: int = integer(5, lo=1, help="extra trials per round for uncertain candidates")
    confidence: float = number(0.95, gt=0.0, hi=0.999999, help="of the Wilson interval")
    # success-rate levels a candidate is classified against: more trials (``batch`` at a time, up to ``max_trials``)
    # only while its Wilson interval straddles one, so 10/10 (0.72-1) and 0/10 (0-0.28) get none, 5/10 gets more
    thresholds: tuple = numbers((0.5,), lo=0.0, hi=1.0, help="success-rate levels that uncertain candidates get more trials about")
    density_kg_m3: tuple = interval((150.0, 2500.0), lo=0.0, help="goods and packaging, foam to glass")
    mass_kg: tuple = optional_interval((), lo=0.0, help="optional explicit mass interval, overrides the density range")
    force_fraction: tuple = interval((0.03, 1.0), lo=0.0, help="of the gripper's continuous force")
    mass_distribution: str = choice("log-uniform", DISTRIBUTIONS)
    force_distribution: str = choice("log-uniform", DISTRIBUTIONS)
    lateral_friction: tuple = interval((0.15, 0.9), lo=0.0, help="object-pad friction: smooth plastic to rubber on cardboard")
    spinning_friction: tuple = interval((0.0, 0.002), lo=0.0, help="torsional friction (m)")
    pose_error_m: float = number(0.002, lo=0.0, help="gripper position error, uniform in +-, per axis of the grasp frame")
    pose_error_deg: float = number(2.0, lo=0.0, help="gripper orientation error, uniform in +-, per axis")

    def validate(self) -> None:
        if self.min_trials < 10:
            raise ConfigError(f"[trials] min_trials = {self.min_trials}: the method needs at least 10 trials per candidate")
        if self.max_trials < self.min_trials:
            raise ConfigError(f"[trials] max_trials = {self.max_trials}: must be >= min_trials ({self.min_trials})")
        if not all(0 < v < 1 for v in self.thresholds):
            raise ConfigError(f"[trials] thresholds = {list(self.thresholds)}: each must be in (0, 1)")


@dataclass(frozen=True)
class TrialPhysicsConfig(Section):
    """The physics of a grasp trial (``[physics]`` of sim.toml); the bin's settling physics is scene.config's ``[physics]``."""

    section = "physics"
    hz: float = number(60.0, gt=0.0, help="physics rate of lift, shake and hold")
    close_hz: float = number(240.0, gt=0.0, help="physics rate while the jaw closes and the force ramps up (at least hz)")
    solver_iterations: int = integer(50, lo=1)
    solver_residual: float = number(
        1e-4, lo=0.0, help="the solver stops early below this residual (PyBullet's default 1e-7 never does here; 0: every iteration)"
    )
    align_s: float = number(0.03, lo=0.0, help="fingers keep closing at speed after both touch, so the object settles onto the pads")
    settle_s: float = number(0.05, lo=0.0, help="force ramp and hold after that, before gravity")
    rate_transition_s: float = number(0.06, lo=0.0, help="the lift starts at close_hz, halving the rate every this many s down to hz")
    shake_rate_hz: float = number(
        120.0,
        gt=0.0,
        help="physics rate during the shake (at least hz): its vertical half runs at 2 x shake_hz, which 60 Hz samples only 10 times a cycle",
    )
    lift_m: float = number(0.1, lo=0.0)
    lift_s: float = number(0.25, gt=0.0)
    shake_amplitude_m: float = number(0.015, lo=0.0)
    shake_hz: float = number(3.0, lo=0.0)
    shake_cycles: float = number(1.0, lo=0.0)
    hold_s: float = number(0.1, lo=0.0)
    check_every: int = integer(5, lo=1, help="steps between early drop checks")
    hand_max_force_n: float = number(2000.0, gt=0.0)
    sat_contacts: bool = flag(True, help="full polyhedral contact manifolds (separating axis test) instead of GJK/EPA")

    def validate(self) -> None:
        if self.hz < 30:
            raise ConfigError(f"[physics] hz = {self.hz}: below 30 Hz PyBullet grasps are not reliable; use 60 or more")


SECTIONS = {
    "objects": ObjectsConfig,
    "skeleton": SkeletonConfig,
    "candidates": CandidatesConfig,
    "trials": TrialsConfig,
    "physics": TrialPhysicsConfig,
}

PRESETS = {
    # built-in objects only; about half a minute on 2 cores
    "quick": {
        "objects_list": ["cube", "pyramid", "ring", "cylinder", "box", "sphere"],
        "candidates": {
            "n_azimuth": 8,
            "n_elevation": 5,
            "n_roll": 2,
            "max_candidates": 60,
            "depth_offsets_m": (0.0, 0.01),
            "stable_rolls": 4,
            "max_stable_candidates": 24,
        },
        "trials": {"min_trials": 10, "max_trials": 20},
        "skeleton": {"target_vertices": 800, "max_clusters": 6},
    },
    "full": {"objects_list": None},
}


@dataclass(frozen=True)
class SimConfig:
    objects: ObjectsConfig = field(default_factory=ObjectsConfig)
    skeleton: SkeletonConfig = field(default_factory=SkeletonConfig)
    candidates: CandidatesConfig = field(default_factory=CandidatesConfig)
    trials: TrialsConfig = field(default_factory=TrialsConfig)
    physics: TrialPhysicsConfig = field(default_factory=TrialPhysicsConfig)
    gripper: GripperSpec = field(default_factory=GripperSpec)
    preset: str = "full"

    def to_dict(self) -> dict:
        out = {name: _plain(dataclasses.asdict(getattr(self, name))) for name in SECTIONS}
        out["gripper"] = self.gripper.to_dict()
        out["preset"] = self.preset
        return out


def _plain(value):
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def build_config(preset: str = "full", toml_path: str | Path | None = None, overrides: dict | None = None) -> SimConfig:
    """Preset, then the TOML file, then ``overrides`` ({section: {key: value}}), validated."""
    if preset not in PRESETS:
        raise ConfigError(f"preset {preset!r} is unknown; known: {', '.join(PRESETS)}")
    preset_tables = {k: v for k, v in PRESETS[preset].items() if k in SECTIONS}
    layers = [(f"preset {preset}", preset_tables), *file_layer(toml_path), ("command line", overrides or {})]
    merged = merge_layers(SECTIONS, layers, passthrough=("gripper",))
    sections = {name: cls(**merged[name]) for name, cls in SECTIONS.items()}
    try:
        gripper = gripper_from_config(merged["gripper"])
    except (TypeError, ValueError) as err:
        raise ConfigError(str(err)) from None
    cfg = SimConfig(**sections, gripper=gripper, preset=preset)
    t = cfg.trials
    if t.force_fraction[1] > gripper.force_peak_n / gripper.force_continuous_n + 1e-9:
        raise ConfigError(f"[trials] force_fraction = {list(t.force_fraction)}: above the gripper's peak force")
    return cfg


def preset_objects(preset: str) -> list | None:
    """The built-in objects a preset simulates when no mesh is given (None: all)."""
    return PRESETS[preset].get("objects_list")


def config_hash(cfg: SimConfig) -> str:
    """A short stable hash of everything that changes the simulated grasps."""
    import hashlib
    import json

    d = cfg.to_dict()
    d.pop("preset", None)
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]
