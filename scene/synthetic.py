"""The synthetic dataset maker (numpy only, no Blender): boxes and cylinders in a tray or on a plane.

For tests, demos and development of the readers and the network while the Blender
generator is not at hand. Every scene goes through the generator's own writer
(:class:`bingrasp.scene.dataset_writer.DatasetStore`: dataset.json, config.toml, the
SQLite index, scene folders renamed into place complete), its annotation through
:func:`bingrasp.scene.annotation.build_annotation` and ``grasp_records`` (rectangles by
common/rects.py), its ``executable`` labels through :func:`bingrasp.scene.labels.label_executable`.
Depth, masks and normals are exact ray casts (scene/synthetic_raycast.py); the grasp
library (scene/synthetic_library.py, hand-written) is written into ``DATASET/library``.
The scene content is drawn in scene/synthetic_compose.py.

    python -m bingrasp.dataset synthetic OUT --scenes 12      # boxes in a tray, tilted camera
    python -m bingrasp.model synth OUT --scenes 12            # boxes and cylinders on a plane, from above

The same config and seed give the same dataset, scene by scene (each scene has its own
stream), whatever was written before.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..common import frames
from ..common.config_fields import Section, choice, dumps_toml, flag, int_interval, integer, interval, number, section_to_dict
from ..common.dataset_layout import scene_id
from ..common.library import GraspLibrary, grasp_arrays
from ..common.png import write_png
from ..common.schemas import FORMAT_VERSION, SCENE_ANNOTATION, validate
from ..common.seeding import derive_int_seed, derive_rng
from ..common.version import __version__
from . import annotation as ann
from .dataset_writer import DatasetStore
from .fill import fill_block
from .labels import label_executable
from .plan import CameraSpec, InstanceSpec
from .reachability import Verdict
from .sensors import Intrinsics
from .synthetic_compose import PACKAGING_HALF_M, PACKAGING_MATERIAL, compose_scene, reachability, shade
from .synthetic_library import FINGER_WIDTH_M, OBJECT_SETS, BoxSpec, mesh, write_library
from .synthetic_raycast import cast

LIBRARY_DIR = "library"
GENERATOR = "bingrasp.scene.synthetic"
DEPTH_SCALE_M = 0.001


@dataclass(frozen=True)
class SyntheticConfig(Section):
    """What the synthetic maker draws from ([synthetic] of a dataset command's --config); intervals are [low, high]."""

    section = "synthetic"
    scenes: int = integer(8, lo=1, help="number of scenes")
    seed: int = integer(0, lo=0, help="run seed")
    width: int = integer(320, lo=16, help="image width (px)")
    height: int = integer(240, lo=16, help="image height (px)")
    hfov_deg: float = number(55.0, lo=10.0, hi=120.0, help="horizontal field of view (deg)")
    focal_px: float = number(0.0, lo=0.0, help="> 0: the focal length in pixels, instead of hfov_deg")
    carrier: str = choice("tray", ("tray", "plane"), help="tray (two sizes, walls, on a table) or plane (a floor, no carrier)")
    object_set: str = choice("boxes", tuple(OBJECT_SETS), help="object shapes")
    objects: tuple = int_interval((3, 8), lo=0, help="objects per scene")
    packaging: tuple = int_interval((0, 4), lo=0, help="packaging pieces per scene")
    stacking: bool = flag(True, help="objects may rest on others (else a crowded object is left out)")
    camera_distance_m: tuple = interval((0.55, 0.75), gt=0.05, help="camera distance (m; more than 5 cm)")
    camera_tilt_deg: tuple = interval((0.0, 20.0), lo=0.0, help="camera tilt from straight down (deg)")
    start: int = integer(
        0, lo=0, help="index of the first scene (scenes start .. start + scenes - 1), e.g. extra scenes to merge into a dataset"
    )

    def focal(self, width: int | None = None) -> float:
        """The focal length in pixels."""
        w = self.width if width is None else width
        return self.focal_px if self.focal_px > 0 else w / 2 / math.tan(math.radians(self.hfov_deg) / 2)


TOP_DOWN_PLANE = {
    "carrier": "plane",
    "object_set": "mixed",
    "objects": (4, 7),
    "packaging": (0, 0),
    "stacking": False,
    "width": 640,
    "height": 480,
    "focal_px": 615.0,
    "camera_distance_m": (0.75, 0.75),
    "camera_tilt_deg": (0.0, 4.5),
    "scenes": 12,
}
"""The model side's preset: boxes and cylinders apart on a plane, a camera nearly straight above."""


def top_down_plane(**overrides) -> SyntheticConfig:
    """:data:`TOP_DOWN_PLANE` with ``overrides``."""
    return replace(SyntheticConfig(**TOP_DOWN_PLANE), **overrides)


def config_toml(cfg: SyntheticConfig, scene=None) -> str:
    """The ``[synthetic]`` section (``start`` only when > 0) written as the run's config.toml; a steering scene config
    (scene/synthetic_scene.py) follows as ``[scene.<section>]`` tables."""
    table = section_to_dict(cfg)
    if not cfg.start:
        del table["start"]
    sections = {"synthetic": table}
    if scene is not None:
        sections.update({f"scene.{name}": values for name, values in scene.to_dict().items()})
    return dumps_toml(sections, header="bingrasp synthetic dataset config (scene/synthetic.py)")


@dataclass(frozen=True)
class _Run:
    cfg: SyntheticConfig
    specs: dict  # object id -> BoxSpec / CylinderSpec
    objects: dict  # object id -> library document
    class_names: list
    library_info: dict
    scene: object = None  # None or the SceneConfig steering the draws (scene/synthetic_scene.py)


def _material(name, color, roughness=0.5) -> dict:
    return {"name": name, "base_color": [float(c) for c in color], "roughness": float(roughness)}


def _instance_specs(run: _Run, sc: dict) -> list:
    """The scene's bodies as the generator's InstanceSpec (drop pose = resting pose: nothing is simulated)."""
    class_of = {n: k for k, n in enumerate(run.class_names)}
    out = []
    for inst in sc["instances"]:
        spec, cat = inst["spec"], inst["category"]
        if cat == "carrier":
            c = sc["carrier"]
            ix, iy, iz = c["inner_size_m"]
            v, f = mesh(BoxSpec("carrier", (ix + 2 * c["wall_m"], iy + 2 * c["wall_m"], iz + c["wall_m"])))  # its outer box
            v = v + [0.0, 0.0, (iz - c["wall_m"]) / 2]  # from the floor's underside to the rim
            material, kind, mass = _material("pp_plastic", c["material"]["base_color"], c["material"]["roughness"]), "carrier", 1.0
        elif cat == "object":
            v, f = mesh(spec)
            material, kind, mass = _material("synthetic_plastic", spec.color), spec.object_id, 0.2
        else:
            v, f = mesh(BoxSpec("packaging", tuple(2 * h for h in PACKAGING_HALF_M)))
            material, kind, mass = dict(PACKAGING_MATERIAL), "paper_flakes", 0.002
        cls = class_of[inst["object_id"] if cat == "object" else cat]
        out.append(
            InstanceSpec(
                inst["instance_id"],
                cat,
                kind,
                inst["object_id"],
                cls,
                v,
                f,
                np.asarray(inst["T_world_obj"], float),
                mass_kg=mass,
                material=material,
                dynamic=cat != "carrier",
            )
        )
    return out


def _camera(run: _Run, sc: dict) -> CameraSpec:
    cfg = run.cfg
    f = cfg.focal()
    T = sc["T_world_cam"]
    return CameraSpec(
        Intrinsics(f, f, cfg.width / 2, cfg.height / 2, cfg.width, cfg.height),
        T,
        "synthetic_pinhole",
        0.05,
        5.0,
        tilt_rad=float(sc["tilt_rad"]),
        tilt_azimuth_rad=float(sc["azimuth_rad"]),
        height_m=float(T[2, 3]),
        look_at=(0.0, 0.0, 0.0),
    )


def scene_annotation(run: _Run, index: int, sc: dict, depth, ids, instances, camera) -> dict:
    """The schema-valid annotation of a drawn and ray-cast scene (the generator's builder and records)."""
    cfg = run.cfg
    K, T_cam_world = camera.K, frames.invert(camera.T_world_cam)
    unoccluded = {}
    for inst in instances:
        if inst.category == "carrier":
            unoccluded[inst.instance_id] = int((ids == inst.instance_id).sum())
        else:
            alone = cast(camera.T_world_cam, K, cfg.width, cfg.height, [s for s in sc["shapes"] if s.instance_id == inst.instance_id])[1]
            unoccluded[inst.instance_id] = int((alone == inst.instance_id).sum())
    stats = ann.instance_stats(ids, [i.instance_id for i in instances], unoccluded)
    grasps = []
    for inst, drawn in zip(instances, sc["instances"]):
        if inst.category != "object":
            continue
        g = grasp_arrays(run.objects[inst.object_id])
        T_world_grasp = np.einsum("ij,njk->nik", inst.T_world_obj, g.T_obj_grasp)
        verdicts = [reachability(T, w, sc, drawn, K, T_cam_world, (cfg.width, cfg.height)) for T, w in zip(T_world_grasp, g.width_m)]
        verdict = Verdict(np.array([v[0] for v in verdicts], bool), [v[1] for v in verdicts], [v[2] for v in verdicts])
        grasps += ann.grasp_records(T_cam_world, inst, g, T_world_grasp, verdict, K, FINGER_WIDTH_M)
    carrier_ids = [inst.instance_id for inst in instances if inst.category == "carrier"]
    labels = {"executable": label_executable(grasps, depth, K, np.isin(ids, carrier_ids))}
    render = {
        "engine": "numpy_raycast",
        "samples": 1,
        "rgb": True,
        "depth_png_scale_m": DEPTH_SCALE_M,
        "depth_source": "numpy_raycast",
        "mask_source": "numpy_raycast",
    }
    return ann.build_annotation(
        scene_index=index,
        scene_id=scene_id(index),
        run_seed=cfg.seed,
        scene_seed=derive_int_seed(cfg.seed, "scene", index),
        versions=_versions(),
        library=run.library_info,
        camera=camera,
        class_names=run.class_names,
        carrier=sc["carrier"],
        packaging=sc["packaging"],
        lights=sc["lights"],
        render=render,
        instances=instances,
        stats=stats,
        grasps=grasps,
        extra={"labels": labels, **_fill(sc, instances)},
    )


def _fill(sc: dict, instances) -> dict:
    """The fill block of a tray scene (its box inner volume, floor at z = 0); none on a plane (no carrier)."""
    if sc.get("inner") is None:
        return {}
    ix, iy, iz = sc["inner"]
    return {"fill": fill_block(instances, ix * iy * iz, 0.0, iz)}


def _versions() -> dict:
    return {"bingrasp": __version__, "generator": GENERATOR, "annotation": FORMAT_VERSION[SCENE_ANNOTATION]}


def write_scene(store: DatasetStore, run: _Run, index: int) -> Path:
    """Draw, ray cast and write scene ``index`` through the store (renamed into place complete)."""
    cfg = run.cfg
    rng = derive_rng(cfg.seed, "scene", index)
    sc = compose_scene(rng, cfg, run.specs, run.scene)
    instances = _instance_specs(run, sc)
    camera = _camera(run, sc)
    depth, ids, normals = cast(camera.T_world_cam, camera.K, cfg.width, cfg.height, sc["shapes"], **sc["ground"])
    doc = scene_annotation(run, index, sc, depth, ids, instances, camera)
    validate(doc, SCENE_ANNOTATION, source=f"synthetic scene {index}")
    class_of = np.zeros(max((i.instance_id for i in instances), default=0) + 1, np.uint16)
    colors = {}
    for inst in instances:
        class_of[inst.instance_id] = inst.class_id
        colors[inst.instance_id] = inst.material["base_color"]
    rgb = shade(depth, ids, normals, colors, sc["lights"], rng)
    tmp = store.begin_scene(index)
    try:
        write_png(tmp / ann.FILES["rgb"], rgb)
        store.write_arrays(tmp, depth, ids.astype(np.uint16), class_of[ids], DEPTH_SCALE_M)
        return store.commit_scene(tmp, index, doc)
    except BaseException:
        store.abandon_scene(tmp)
        raise


def _open(store: DatasetStore, cfg: SyntheticConfig, scene=None) -> tuple[_Run, str]:
    specs = {s.object_id: s for s in OBJECT_SETS[cfg.object_set]}
    lib_dir = store.root / LIBRARY_DIR
    if not (lib_dir / "index.json").is_file():
        write_library(lib_dir, derive_rng(cfg.seed, "library"), tuple(specs.values()), seed=cfg.seed)
    library = GraspLibrary(lib_dir)
    objects = {e.object_id: library.load_object(e.object_id) for e in library.entries()}
    if set(objects) != set(specs):
        raise ValueError(f"{lib_dir}: holds the objects {sorted(objects)}, not synthetic.object_set = {cfg.object_set!r}; use a new folder")
    class_names = ["background", *sorted(objects), "packaging", "carrier"]
    digest = hashlib.sha256((lib_dir / "index.json").read_bytes()).hexdigest()
    library_info = {"path": LIBRARY_DIR, "objects": {oid: objects[oid]["mesh"]["sha256"] for oid in sorted(objects)}}
    return _Run(cfg, specs, objects, class_names, library_info, scene), digest


def make_dataset(out: str | Path, cfg: SyntheticConfig = SyntheticConfig(), progress=None, scene=None) -> Path:
    """Write scenes ``cfg.start`` .. ``cfg.start + cfg.scenes - 1`` of a synthetic dataset under ``out``; reruns skip finished scenes.

    ``progress``: None or a callable wrapping an iterable (e.g. ``tqdm``). ``scene``: None or a
    :class:`~bingrasp.scene.config.SceneConfig` whose keys listed in scene/synthetic_scene.py
    replace the synthetic draws. A folder holding a dataset of another seed or config is refused
    (:class:`~bingrasp.scene.dataset_writer.DatasetStoreError`).
    """
    store = DatasetStore(out)
    store.root.mkdir(parents=True, exist_ok=True)
    run, digest = _open(store, cfg, scene)
    meta = {
        "format": "bingrasp.dataset",
        "version": "1.0",
        "seed": int(cfg.seed),
        "scene_count": int(cfg.start + cfg.scenes),
        "library": {"path": LIBRARY_DIR},
        "library_sha256": digest,
        "generator": GENERATOR,
        "versions": _versions(),
        "classes": run.class_names,
    }
    store.open_run(meta, config_toml(cfg, scene))
    store.sync_index()
    indices = range(cfg.start, cfg.start + cfg.scenes)
    for i in progress(indices) if progress else indices:
        if not store.is_complete(i):
            write_scene(store, run, i)
    return store.root


__all__ = ["GENERATOR", "LIBRARY_DIR", "SyntheticConfig", "TOP_DOWN_PLANE", "config_toml", "make_dataset", "top_down_plane", "write_scene"]
