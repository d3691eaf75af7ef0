"""The sections of the scene config that describe the cell: carrier, objects, physics, packaging, lights, camera,
table and distractors (no bpy). :mod:`.config` puts them together with the render and reachability sections,
the presets and the TOML reading and writing.

Every random quantity is an interval ``[low, high]`` or a choice list. Units: metres, kilograms, watts,
kelvin; angles in degrees in the config (``_deg`` keys), radians inside.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..common.config_fields import (
    ConfigError,
    Section,
    choice,
    choices,
    flag,
    int_interval,
    integer,
    interval,
    number,
    strings,
    table_of_int_intervals,
    text,
    vectors,
)
from . import sensors
from .sensor_models import SENSOR_NAMES

LIGHT_TYPES = ("AREA", "POINT", "SPOT", "SUN")
ENGINES = ("CYCLES", "EEVEE", "WORKBENCH", "NONE")


# real small load carriers: blue, grey, black, red, green, yellow (and the orange of some Euro containers), linear RGB
CARRIER_COLORS = (
    (0.05, 0.18, 0.55),
    (0.45, 0.47, 0.5),
    (0.08, 0.08, 0.09),
    (0.55, 0.04, 0.03),
    (0.1, 0.4, 0.15),
    (0.85, 0.6, 0.02),
    (0.75, 0.3, 0.05),
)
DISTRACTOR_INSIDE_SHAPES = ("wedge", "hex_prism", "frustum", "l_bracket")
DISTRACTOR_OUTSIDE_SHAPES = ("carton", "bin", "can", "hex_prism", "wedge")


@dataclass(frozen=True)
class CarrierConfig(Section):
    """The load carrier (small load carrier box) or a user's carrier mesh."""

    section = "carrier"

    source: str = choice("procedural", ("procedural", "mesh"), "procedural box or a mesh file")
    mesh_path: str = text("", "carrier mesh (OBJ/STL/PLY), z up, floor at its lowest point")
    mesh_scale_to_m: float = number(1.0, lo=1e-6, help="scale of the carrier mesh to metres")
    mesh_wall_m: float = number(0.005, lo=0.0, help="wall thickness of the mesh carrier (for the inside rule)")
    mesh_floor_m: float = number(0.005, lo=0.0, help="floor thickness of the mesh carrier")
    footprints_m: tuple = vectors(
        ((0.3, 0.2), (0.4, 0.3), (0.6, 0.4)),
        2,
        lo=0.05,
        hi=3.0,
        help="outer length x width choices (Euro containers / KLT: 300 x 200, 400 x 300, 600 x 400 mm)",
    )
    height_m: tuple = interval((0.12, 0.32), lo=0.03, hi=2.0, help="outer height (KLT: 120 to 320 mm)")
    tray_probability: float = number(
        0.15,
        lo=0.0,
        hi=1.0,
        help="chance the carrier is a low tray instead (objects lying on a board on "
        "the table, as single-object images show them; procedural carriers only)",
    )
    tray_height_m: tuple = interval((0.015, 0.04), lo=0.008, hi=0.2, help="outer height of a tray (objects may rise above its rim)")
    wall_thickness_m: tuple = interval((0.003, 0.005), lo=0.0005, hi=0.05)
    floor_thickness_m: tuple = interval((0.003, 0.006), lo=0.0005, hi=0.05)
    draft_deg: tuple = interval((1.0, 3.0), lo=0.0, hi=10.0, help="wall draft angle")
    rim_width_m: tuple = interval((0.006, 0.012), lo=0.0, hi=0.05, help="outward lip at the top")
    rim_height_m: tuple = interval((0.006, 0.012), lo=0.0, hi=0.05)
    colors: tuple = vectors(CARRIER_COLORS, 3, lo=0.0, hi=1.0, help="linear RGB choices (blue, grey, black, red, green, yellow, orange)")
    value_jitter: tuple = interval((0.85, 1.15), lo=0.0, hi=3.0, help="brightness factor on the chosen colour")
    roughness: tuple = interval((0.3, 0.6), lo=0.0, hi=1.0)
    ground_colors: tuple = vectors(
        ((0.35, 0.35, 0.33), (0.2, 0.2, 0.22), (0.5, 0.45, 0.4)),
        3,
        lo=0.0,
        hi=1.0,
        help="floor under the carrier (the room floor below the table when [table] enabled)",
    )

    def validate(self):
        if self.source == "mesh" and not self.mesh_path:
            raise ConfigError("[carrier] mesh_path: source = 'mesh' needs a mesh file; set mesh_path or use source = 'procedural'")
        if self.tray_probability > 0 and self.tray_height_m[0] < self.floor_thickness_m[1] + 0.005:
            raise ConfigError(
                f"[carrier] tray_height_m: a tray of {self.tray_height_m[0]} m leaves no rim above a floor of up to "
                f"{self.floor_thickness_m[1]} m; raise tray_height_m or lower floor_thickness_m"
            )
        for length, width in self.footprints_m:
            if min(length, width) <= 2 * (self.wall_thickness_m[1] + self.rim_width_m[1]) + 0.02:
                raise ConfigError(f"[carrier] footprints_m: {length} x {width} m leaves no room inside the walls and rim")


@dataclass(frozen=True)
class ObjectsConfig(Section):
    """Which library objects, how many, their materials, and the settling rules."""

    section = "objects"

    object_ids: tuple = strings((), "library objects to use (empty: all)")
    count_per_object: tuple = int_interval((0, 3), lo=0, hi=200, help="instances of each object")
    counts: dict = table_of_int_intervals("per-object overrides: object_id = [low, high]")
    total_count: tuple = int_interval((1, 12), lo=1, hi=500, help="instances in the scene in all")
    fill_fraction: tuple = interval(
        (0.0, 0.0),
        lo=0.0,
        hi=1.0,
        help="target fill: the objects' mesh volume over the carrier's inner volume (floor to rim), drawn per scene; "
        "with a high end > 0 objects are added one at a time (drawn uniformly, each up to its counts / "
        "count_per_object high end) until the target or total_count's high end is reached; [0, 0]: the count rule. "
        "Each annotation's fill block reports the reached fractions (scene/fill.py)",
    )
    drop_height_m: tuple = interval((0.03, 0.25), lo=0.0, hi=2.0, help="release height above the rim ([physics] spawn = 'above_rim' only)")
    orientation: str = choice("random", ("random", "upright"))
    density_kg_m3: tuple = interval((300.0, 1200.0), lo=1.0, hi=30000.0)
    friction: tuple = interval((0.4, 0.8), lo=0.0, hi=2.0)
    restitution: tuple = interval((0.0, 0.2), lo=0.0, hi=1.0)
    collision_shape: str = choice("CONVEX_HULL", ("CONVEX_HULL", "MESH"))
    colors: tuple = vectors(
        ((0.8, 0.1, 0.1), (0.1, 0.5, 0.8), (0.9, 0.75, 0.1), (0.2, 0.7, 0.25), (0.85, 0.85, 0.85), (0.5, 0.3, 0.6)), 3, lo=0.0, hi=1.0
    )
    value_jitter: tuple = interval((0.8, 1.2), lo=0.0, hi=3.0)
    roughness: tuple = interval((0.2, 0.8), lo=0.0, hi=1.0)
    metallic: tuple = interval((0.0, 0.3), lo=0.0, hi=1.0)
    rim_margin_m: float = number(0.01, lo=0.0, help="how far an object may stick out above the rim")
    inside_tolerance_m: float = number(0.002, lo=0.0, help="slack of the inside-the-carrier rule")
    penetration_tolerance_m: float = number(0.003, lo=0.0, help="deepest allowed interpenetration")
    max_attempts: int = integer(12, lo=1, hi=100, help="resamples of a scene that breaks a rule")

    def validate(self):
        if self.total_count[1] < 1:
            raise ConfigError("[objects] total_count: the high end must be at least 1")


@dataclass(frozen=True)
class PhysicsConfig(Section):
    """Blender rigid-body settling: stop on low velocity or at the frame cap."""

    section = "physics"

    fps: int = integer(12, lo=1, hi=1000, help="frames per second of the settling run (the velocity check runs once a frame)")
    substeps: int = integer(
        20,
        lo=1,
        hi=100,
        help="substeps per frame: 240 Hz at 12 fps (120 Hz lets small objects tunnel through 1 cm walls and light pieces jitter)",
    )
    solver_iterations: int = integer(10, lo=1, hi=200)
    frame_cap: int = integer(80, lo=2, hi=5000, help="frames at most (80 at 12 fps: 6.7 s)")
    min_frames: int = integer(6, lo=1, hi=5000, help="frames before the velocity check starts")
    settle_speed_m_s: float = number(0.01, lo=0.0)
    settle_angular_rad_s: float = number(0.2, lo=0.0)
    settle_frames: int = integer(2, lo=1, hi=1000, help="consecutive slow frames that count as settled (2 at 12 fps: 1/6 s)")
    collision_margin_m: float = number(0.0005, lo=0.0, hi=0.05)
    sleep_speed_m_s: float = number(0.03, lo=0.0, help="Bullet puts a body to sleep below this speed (after its own delay)")
    sleep_angular_rad_s: float = number(0.2, lo=0.0)
    min_mass_kg: float = number(
        0.005,
        lo=0.001,
        hi=10.0,
        help="lightest simulated body (light packaging under heavy objects makes Bullet's "
        "contacts creep and sink); the annotation keeps the sampled mass",
    )
    linear_damping: float = number(0.04, lo=0.0, hi=1.0, help="fraction of linear velocity lost per second (Blender's default 0.04)")
    angular_damping: float = number(0.1, lo=0.0, hi=1.0, help="fraction of angular velocity lost per second (Blender's default 0.1)")
    flips_collision_shape: str = choice(
        "BOX",
        ("BOX", "CONVEX_HULL", "MESH"),
        "what a flip collides as (BOX: its bounding box, which holds the S-shaped piece; a third of the hull's cost)",
    )
    crumpled_collision_shape: str = choice("CONVEX_HULL", ("CONVEX_HULL", "MESH"), "what crumpled paper collides as")
    spawn: str = choice(
        "packed",
        ("packed", "above_rim"),
        "release poses: packed just above the growing pile inside the carrier "
        "(falls millimetres) or the sampled ones above the rim ([objects] drop_height_m; slow to settle)",
    )
    spawn_gap_m: tuple = interval((0.002, 0.008), lo=0.0, hi=0.2, help="packed spawn: free drop below each body")
    box_padding: float = number(
        0.03,
        lo=0.0,
        hi=0.5,
        help="BOX bodies collide as their bounding box grown by this fraction (the mesh "
        "touches its own box: without it, resting meshes touch)",
    )
    carrier_proxy_m: float = number(
        0.03, lo=0.0, hi=0.5, help="thickness of the box proxies the procedural carrier collides with (0: its mesh)"
    )


@dataclass(frozen=True)
class PackagingConfig(Section):
    """Packaging material simulated with the objects: loose fill ("flips") and crumpled paper."""

    section = "packaging"

    kinds: tuple = choices(("flips", "crumpled"), ("flips", "crumpled"), "kinds that may appear")
    flips_count: tuple = int_interval((0, 30), lo=0, hi=2000)
    flip_size_m: tuple = interval((0.025, 0.04), lo=0.005, hi=0.2)
    flips_colors: tuple = vectors(((0.92, 0.92, 0.88), (0.85, 0.78, 0.6), (0.35, 0.65, 0.35), (0.9, 0.6, 0.7)), 3, lo=0.0, hi=1.0)
    crumpled_count: tuple = int_interval((0, 3), lo=0, hi=200)
    crumpled_size_m: tuple = interval((0.06, 0.11), lo=0.01, hi=0.5)
    crumpled_colors: tuple = vectors(((0.55, 0.4, 0.25), (0.85, 0.85, 0.8), (0.7, 0.68, 0.62)), 3, lo=0.0, hi=1.0)
    density_kg_m3: tuple = interval((15.0, 60.0), lo=0.1, hi=2000.0)
    roughness: tuple = interval((0.6, 0.95), lo=0.0, hi=1.0)
    blocks_grasps: bool = flag(True, "packaging in the gripper's way rejects a grasp")


@dataclass(frozen=True)
class LightsConfig(Section):
    section = "lights"
    count: tuple = int_interval((1, 3), lo=0, hi=32)
    types: tuple = choices(("AREA", "POINT", "SPOT"), LIGHT_TYPES)
    power_w: tuple = interval((15.0, 80.0), lo=0.0, help="watts (sun: irradiance W/m^2 / 100)")
    temperature_k: tuple = interval((3000.0, 6500.0), lo=1000.0, hi=40000.0)
    height_m: tuple = interval((0.8, 1.8), lo=0.05, hi=50.0, help="above the carrier floor")
    radius_m: tuple = interval((0.0, 0.8), lo=0.0, hi=50.0, help="horizontal distance from the carrier centre")
    size_m: tuple = interval((0.2, 0.8), lo=0.0, hi=10.0, help="area light edge / point and spot radius")
    spot_angle_deg: tuple = interval((50.0, 90.0), lo=1.0, hi=180.0)
    ambient: tuple = interval((0.05, 0.25), lo=0.0, hi=10.0, help="world background strength")


@dataclass(frozen=True)
class CameraConfig(Section):
    """The camera of a real cell: height, tilt off vertical and its azimuth, a look-at point inside the carrier; intrinsics by preset or given."""

    section = "camera"

    intrinsics: str = choice("realsense_l515", (*sensors.PRESET_NAMES, "custom"))
    fx: float = number(600.0, lo=1.0)
    fy: float = number(600.0, lo=1.0)
    cx: float = number(320.0)
    cy: float = number(240.0)
    width: int = integer(640, lo=8, hi=16384)
    height: int = integer(480, lo=8, hi=16384)
    resolution_scale: float = number(1.0, lo=0.05, hi=4.0, help="render at this fraction of the sensor resolution")
    height_m: tuple = interval((0.5, 1.5), lo=0.1, hi=20.0, help="camera above the carrier floor, vertically (before fitting)")
    tilt_deg: tuple = interval((0.0, 30.0), lo=0.0, hi=60.0, help="optical axis away from straight down")
    tilt_azimuth_deg: tuple = interval(
        (0.0, 360.0), lo=-360.0, hi=360.0, help="direction (from world +x) in which the camera sits off the look-at point"
    )
    yaw_deg: tuple = interval((-4.0, 4.0), lo=-180.0, hi=180.0, help="turn about vertical, 0 = image x along the carrier length")
    look_at_fraction: tuple = interval(
        (0.0, 0.8), lo=0.0, hi=1.0, help="look-at point drawn in this fraction of the carrier's inner half size"
    )
    xy_jitter_m: tuple = interval((0.0, 0.02), lo=0.0, hi=5.0, help="extra offset of the look-at point")
    fit_carrier: flag = flag(True, "raise the camera until the carrier's top opening is in view (with fit_probability)")
    fit_probability: float = number(
        0.5, lo=0.0, hi=1.0, help="chance a scene's camera is fitted; else the carrier may be partly out of view"
    )
    fit_margin_px: int = integer(4, lo=0, hi=1000)
    clip_start_m: float = number(0.05, lo=1e-4)
    clip_end_m: float = number(10.0, lo=0.01)
    sensor_depth: tuple = strings(
        (), "sensor models (scene/sensor_models.py) whose reading of the exact depth is written beside it: depth_<sensor>.npy"
    )

    def validate(self):
        unknown = [n for n in self.sensor_depth if n not in SENSOR_NAMES]
        if unknown:
            raise ConfigError(f"[camera] sensor_depth: unknown sensor model(s) {', '.join(unknown)}; known: {', '.join(SENSOR_NAMES)}")
        if len(set(self.sensor_depth)) != len(self.sensor_depth):
            raise ConfigError("[camera] sensor_depth: a sensor is named twice; name each once")
        if self.intrinsics == "custom" and not (0 <= self.cx <= self.width and 0 <= self.cy <= self.height):
            raise ConfigError("[camera] cx, cy: the principal point must lie inside the width x height image")
        if self.clip_end_m <= self.clip_start_m:
            raise ConfigError("[camera] clip_end_m: must be larger than clip_start_m")

    def base_intrinsics(self) -> sensors.Intrinsics:
        if self.intrinsics == "custom":
            return sensors.Intrinsics(self.fx, self.fy, self.cx, self.cy, self.width, self.height)
        return sensors.preset_intrinsics(self.intrinsics)

    def render_intrinsics(self) -> sensors.Intrinsics:
        base = self.base_intrinsics()
        return base if self.resolution_scale == 1.0 else base.scaled(self.resolution_scale)


@dataclass(frozen=True)
class TableConfig(Section):
    """A table top the carrier stands on (its top at z = 0), the room floor below it; off: the floor at z = 0 only."""

    section = "table"

    enabled: bool = flag(True, "a table under the carrier (else the carrier stands on the floor)")
    size_m: tuple = vectors(((1.2, 0.8), (1.6, 0.8), (2.0, 1.0)), 2, lo=0.1, hi=20.0, help="table top length x width choices")
    height_m: tuple = interval((0.7, 0.9), lo=0.05, hi=5.0, help="table top above the room floor")
    thickness_m: float = number(0.04, lo=0.005, hi=0.5, help="table top slab")
    offset_fraction: float = number(0.8, lo=0.0, hi=1.0, help="carrier position: this fraction of the room between carrier and table edge")
    colors: tuple = vectors(
        ((0.6, 0.6, 0.58), (0.42, 0.28, 0.14), (0.15, 0.15, 0.16), (0.8, 0.8, 0.78), (0.25, 0.3, 0.38)),
        3,
        lo=0.0,
        hi=1.0,
        help="table top linear RGB choices",
    )
    roughness: tuple = interval((0.4, 0.9), lo=0.0, hi=1.0)

    def validate(self):
        for length, width in self.size_m:
            if min(length, width) < 0.3:
                raise ConfigError(f"[table] size_m: {length} x {width} m is smaller than the smallest carrier; use at least 0.3 m a side")


@dataclass(frozen=True)
class DistractorsConfig(Section):
    """Unknown objects without grasp labels (class 'distractor'): inside the carrier among the targets and around it."""

    section = "distractors"

    source: str = choice(
        "generated", ("generated", "mesh_folder"), "generated shapes (kept apart from the built-in targets) or meshes of a folder"
    )
    mesh_folder: str = text("", "folder of distractor meshes (OBJ; STL/PLY in Blender), z up; [distractors] source = 'mesh_folder'")
    mesh_scale_to_m: float = number(1.0, lo=1e-6, help="scale of the distractor meshes to metres")
    inside_count: tuple = int_interval((0, 2), lo=0, hi=200, help="distractors dropped into the carrier with the targets")
    outside_count: tuple = int_interval((0, 4), lo=0, hi=200, help="distractors standing around the carrier (on the table)")
    inside_shapes: tuple = choices(
        ("wedge", "hex_prism", "frustum", "l_bracket"), DISTRACTOR_INSIDE_SHAPES, "generated shapes inside the carrier"
    )
    outside_shapes: tuple = choices(
        DISTRACTOR_OUTSIDE_SHAPES, DISTRACTOR_OUTSIDE_SHAPES, "generated things around the carrier (carton boxes, bins, cans, ...)"
    )
    size_m: tuple = interval((0.03, 0.09), lo=0.005, hi=1.0, help="largest extent of an inside distractor")
    outside_size_m: tuple = interval((0.08, 0.3), lo=0.01, hi=3.0, help="largest extent of an outside distractor")
    outside_gap_m: tuple = interval(
        (0.01, 0.25), lo=0.0, hi=5.0, help="free space between an outside distractor and the carrier's outer wall"
    )
    colors: tuple = vectors(
        ((0.55, 0.42, 0.25), (0.7, 0.7, 0.72), (0.1, 0.1, 0.1), (0.85, 0.85, 0.8), (0.2, 0.35, 0.6), (0.6, 0.15, 0.1)),
        3,
        lo=0.0,
        hi=1.0,
        help="linear RGB choices",
    )
    value_jitter: tuple = interval((0.8, 1.2), lo=0.0, hi=3.0)
    roughness: tuple = interval((0.3, 0.9), lo=0.0, hi=1.0)
    density_kg_m3: tuple = interval((200.0, 1200.0), lo=1.0, hi=30000.0)

    def validate(self):
        if self.source == "mesh_folder" and not self.mesh_folder:
            raise ConfigError(
                "[distractors] mesh_folder: source = 'mesh_folder' needs a folder of meshes; set mesh_folder or use source = 'generated'"
            )

    @property
    def enabled(self) -> bool:
        return self.inside_count[1] > 0 or self.outside_count[1] > 0
