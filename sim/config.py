"""Configuration of a grasp simulation run: one dataclass per TOML section.

Sections (all optional in ``sim.toml``): ``[objects]``, ``[skeleton]``,
``[candidates]``, ``[trials]``, ``[physics]``, ``[gripper]``. Values are applied in
the order preset -> TOML file -> command line; an unknown key or a bad value raises
:class:`ConfigError` naming the section, the key and what is allowed.
Units: metres, kilograms, newtons, seconds, radians (degrees only where a key says ``_deg``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from pathlib import Path

from ..common.config_fields import ConfigError  # noqa: F401  (the one ConfigError, re-exported)
from ..common.toml_files import read_toml
from .gripper import GripperSpec, gripper_from_config

DISTRIBUTIONS = ("log-uniform", "uniform")
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}


@dataclass(frozen=True)
class ObjectsConfig:
    unit: str = "m"  # unit of the input meshes (m, cm, mm, in, ft)
    max_size_factor: float = 4.0  # refuse objects whose smallest extent exceeds this many strokes
    min_size_m: float = 0.004
    fill_holes_max_faces: int = 64  # only holes bounded by few edges are filled
    decompose: str = "coacd"  # coacd | vhacd | hull
    decompose_threshold: float = 0.08  # CoACD concavity threshold
    decompose_resolution: int = 1000  # CoACD sampling resolution
    decompose_mcts_iterations: int = 80  # CoACD search effort (its default 150 is several times slower)
    convex_ratio: float = 0.97  # volume / hull volume above which an object counts as convex
    max_parts: int = 16
    max_hull_vertices: int = 24  # per convex part: fewer vertices, faster contacts


@dataclass(frozen=True)
class SkeletonConfig:
    target_vertices: int = 1500  # the mesh is resampled to about this many vertices before contraction
    iterations: int = 30
    contraction_gain: float = 2.0  # s_L of Au et al. 2008 (they suggest 3; 2 stops closer to the curve)
    initial_contraction_weight: float = 0.01  # W_L0 over the square root of the mean face area (unit-size mesh)
    attraction_weight: float = 1.0  # W_H0
    stop_area_ratio: float = 0.08  # stop once the area has shrunk below this fraction
    num_points: int = 300  # skeleton points kept for display
    n_clusters: int = 0  # 0: from the object size and the finger width
    cluster_radius_m: float = 0.0  # 0: the gripper's finger width
    max_clusters: int = 12


@dataclass(frozen=True)
class CandidatesConfig:
    n_azimuth: int = 12
    n_elevation: int = 7  # elevations from -90 to +90 degrees, poles counted once
    n_roll: int = 4  # jaw rolls in [0, 180) degrees
    depth_offsets_m: tuple = (0.0, 0.006, 0.012)  # back-offs along -approach tried in order
    clearance_m: float = 0.005  # pre-grasp opening per side beyond the object
    min_width_m: float = 0.003
    max_candidates: int = 400  # per object, a seeded subsample above this
    stable_poses: int = 8  # top-down approaches in up to this many likely resting poses (0: none)
    stable_cumulative: float = 0.9  # ... or fewer, once their probabilities add up to this
    stable_rolls: int = 6  # jaw rolls in [0, 180) degrees of those approaches
    max_stable_candidates: int = 96  # per object, a seeded subsample above this
    pad_rays: int = 5  # rays per pad side (pad_rays x pad_rays per finger)


@dataclass(frozen=True)
class TrialsConfig:
    min_trials: int = 10
    max_trials: int = 40
    batch: int = 5  # extra trials per round for uncertain candidates
    confidence: float = 0.95  # of the Wilson interval
    # success-rate levels a candidate is classified against: more trials (``batch`` at a time, up to ``max_trials``)
    # only while its Wilson interval straddles one, so 10/10 (0.72-1) and 0/10 (0-0.28) get none, 5/10 gets more
    thresholds: tuple = (0.5,)
    density_kg_m3: tuple = (150.0, 2500.0)  # goods and packaging, foam to glass
    mass_kg: tuple = ()  # optional explicit mass interval, overrides the density range
    force_fraction: tuple = (0.03, 1.0)  # of the gripper's continuous force
    mass_distribution: str = "log-uniform"  # or "uniform"
    force_distribution: str = "log-uniform"  # or "uniform"
    lateral_friction: tuple = (0.15, 0.9)  # object-pad friction: smooth plastic to rubber on cardboard
    spinning_friction: tuple = (0.0, 0.002)  # torsional friction (m)
    pose_error_m: float = 0.002  # gripper position error, uniform in +-, per axis of the grasp frame
    pose_error_deg: float = 2.0  # gripper orientation error, uniform in +-, per axis


@dataclass(frozen=True)
class PhysicsConfig:
    hz: float = 60.0  # physics rate of lift, shake and hold
    close_hz: float = 240.0  # physics rate while the jaw closes and the force ramps up (at least hz)
    solver_iterations: int = 50
    solver_residual: float = 1e-4  # the solver stops early below this residual (PyBullet's default 1e-7 never does here)
    align_s: float = 0.03  # fingers keep closing at speed after both touch, so the object settles onto the pads
    settle_s: float = 0.05  # force ramp and hold after that, before gravity
    rate_transition_s: float = 0.06  # the lift starts at close_hz, halving the rate every this many s down to hz
    shake_rate_hz: float = 120.0  # physics rate during the shake (at least hz): its vertical half runs at 2 x shake_hz, which 60 Hz samples only 10 times a cycle
    lift_m: float = 0.1
    lift_s: float = 0.25
    shake_amplitude_m: float = 0.015
    shake_hz: float = 3.0
    shake_cycles: float = 1.0
    hold_s: float = 0.1
    check_every: int = 5  # steps between early drop checks
    hand_max_force_n: float = 2000.0
    sat_contacts: bool = True  # full polyhedral contact manifolds (separating axis test) instead of GJK/EPA


SECTIONS = {
    "objects": ObjectsConfig,
    "skeleton": SkeletonConfig,
    "candidates": CandidatesConfig,
    "trials": TrialsConfig,
    "physics": PhysicsConfig,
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
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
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


def _coerce(section: str, f: dataclasses.Field, value):
    where = f"[{section}] {f.name}"
    default = f.default if f.default is not dataclasses.MISSING else None
    try:
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise TypeError
            return value
        if isinstance(default, int):
            if isinstance(value, bool) or not float(value).is_integer():
                raise TypeError
            return int(value)
        if isinstance(default, float):
            if isinstance(value, bool):
                raise TypeError
            v = float(value)
            if not math.isfinite(v):
                raise TypeError
            return v
        if isinstance(default, str):
            if not isinstance(value, str):
                raise TypeError
            return value
        if isinstance(default, tuple):
            if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
                raise TypeError
            return tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(f"{where} = {value!r}: expected {type(default).__name__} like {default!r}") from None
    return value


def _check_interval(where: str, values: tuple, low: float = 0.0, allow_empty: bool = False):
    if allow_empty and len(values) == 0:
        return
    if len(values) != 2 or not (low <= values[0] <= values[1]):
        raise ConfigError(f"{where} = {list(values)!r}: expected an interval [low, high] with {low} <= low <= high")


def _validate(cfg: SimConfig) -> None:
    o, s, c, t, p = cfg.objects, cfg.skeleton, cfg.candidates, cfg.trials, cfg.physics
    if o.unit not in UNITS:
        raise ConfigError(f"[objects] unit = {o.unit!r}: expected one of {', '.join(UNITS)}")
    for name in ("mass_distribution", "force_distribution"):
        if getattr(t, name) not in DISTRIBUTIONS:
            raise ConfigError(f"[trials] {name} = {getattr(t, name)!r}: expected one of {', '.join(DISTRIBUTIONS)}")
    if o.decompose not in ("coacd", "vhacd", "hull"):
        raise ConfigError(f"[objects] decompose = {o.decompose!r}: expected coacd, vhacd or hull")
    positive = {
        "[skeleton] target_vertices": s.target_vertices,
        "[skeleton] iterations": s.iterations,
        "[skeleton] num_points": s.num_points,
        "[skeleton] max_clusters": s.max_clusters,
        "[candidates] n_azimuth": c.n_azimuth,
        "[candidates] n_elevation": c.n_elevation,
        "[candidates] n_roll": c.n_roll,
        "[candidates] max_candidates": c.max_candidates,
        "[candidates] pad_rays": c.pad_rays,
        "[candidates] stable_rolls": c.stable_rolls,
        "[trials] min_trials": t.min_trials,
        "[trials] batch": t.batch,
        "[physics] hz": p.hz,
        "[physics] shake_rate_hz": p.shake_rate_hz,
        "[physics] solver_iterations": p.solver_iterations,
        "[physics] check_every": p.check_every,
        "[objects] max_parts": o.max_parts,
    }
    for where, value in positive.items():
        if value <= 0:
            raise ConfigError(f"{where} = {value}: must be positive")
    if t.min_trials < 10:
        raise ConfigError(f"[trials] min_trials = {t.min_trials}: the method needs at least 10 trials per candidate")
    if t.max_trials < t.min_trials:
        raise ConfigError(f"[trials] max_trials = {t.max_trials}: must be >= min_trials ({t.min_trials})")
    if not 0 < t.confidence < 1:
        raise ConfigError(f"[trials] confidence = {t.confidence}: must be in (0, 1)")
    if not all(0 < v < 1 for v in t.thresholds):
        raise ConfigError(f"[trials] thresholds = {list(t.thresholds)}: each must be in (0, 1)")
    for name in ("density_kg_m3", "force_fraction", "lateral_friction", "spinning_friction"):
        _check_interval(f"[trials] {name}", getattr(t, name))
    _check_interval("[trials] mass_kg", t.mass_kg, allow_empty=True)
    if t.force_fraction[1] > cfg.gripper.force_peak_n / cfg.gripper.force_continuous_n + 1e-9:
        raise ConfigError(f"[trials] force_fraction = {list(t.force_fraction)}: above the gripper's peak force")
    if p.solver_residual < 0:
        raise ConfigError(f"[physics] solver_residual = {p.solver_residual}: must be 0 (run every iteration) or more")
    if p.hz < 30:
        raise ConfigError(f"[physics] hz = {p.hz}: below 30 Hz PyBullet grasps are not reliable; use 60 or more")
    if c.stable_poses < 0 or c.max_stable_candidates < 0:
        raise ConfigError("[candidates] stable_poses and max_stable_candidates must be 0 (none) or more")
    if not 0 < c.stable_cumulative <= 1:
        raise ConfigError(f"[candidates] stable_cumulative = {c.stable_cumulative}: must be in (0, 1]")
    if not c.depth_offsets_m:
        raise ConfigError("[candidates] depth_offsets_m must list at least one offset (0.0)")


def _apply(cfg: SimConfig, section: str, values: dict, origin: str) -> SimConfig:
    if section == "gripper":
        try:
            return dataclasses.replace(cfg, gripper=gripper_from_config(values))
        except (TypeError, ValueError) as err:
            raise ConfigError(f"{origin}: {err}") from None
    if section not in SECTIONS:
        raise ConfigError(f"{origin}: unknown section [{section}]; known: {', '.join([*SECTIONS, 'gripper'])}")
    current = getattr(cfg, section)
    known = {f.name: f for f in fields(current)}
    changes = {}
    for key, value in values.items():
        if key not in known:
            raise ConfigError(f"{origin}: unknown key {key!r} in [{section}]; known: {', '.join(sorted(known))}")
        changes[key] = _coerce(section, known[key], value)
    return dataclasses.replace(cfg, **{section: dataclasses.replace(current, **changes)})


def build_config(preset: str = "full", toml_path: str | Path | None = None, overrides: dict | None = None) -> SimConfig:
    """Preset, then the TOML file, then ``overrides`` ({section: {key: value}}), validated."""
    if preset not in PRESETS:
        raise ConfigError(f"preset {preset!r} is unknown; known: {', '.join(PRESETS)}")
    cfg = SimConfig(preset=preset)
    for section, values in PRESETS[preset].items():
        if section in SECTIONS:
            cfg = _apply(cfg, section, values, f"preset {preset}")
    if toml_path is not None:
        path = Path(toml_path)
        data = read_toml(path, ConfigError)
        for section, values in data.items():
            if not isinstance(values, dict):
                raise ConfigError(f"{path}: top-level key {section!r} must be a [section] table")
            cfg = _apply(cfg, section, values, str(path))
    for section, values in (overrides or {}).items():
        cfg = _apply(cfg, section, values, "command line")
    _validate(cfg)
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
