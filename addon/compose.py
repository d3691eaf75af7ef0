"""Composition in the user's file: what the Composition panel's operators call (bpy).

* :func:`compose_bin` builds scene *i* of a run into the collection "BinGrasp Bin"
  with :func:`generator.build_scene`, the farm's own composition and physics, and
  tags what it made so the scene can be read back after the artist changed it.
* :func:`check_reachability` (readback.py, re-exported here) reads the collection back
  from Blender (poses, meshes and camera as they are now, objects the artist moved or
  added included) and runs :func:`observation.reachability_records`, the farm's own verdict.
* :func:`render_preview` renders the scene camera once with a render preset.
* :class:`DatasetJob` renders scenes of a run with ``prepare_run`` and
  ``generate_scene`` in a scene of its own, so the user's scene is left alone.

Reading a composed collection back (its tags, camera, meshes) is readback.py; its public
names are re-exported here.
"""

from __future__ import annotations

import dataclasses
import tempfile
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import bpy

from ..common import seeding
from ..common.library import GraspLibrary, LibraryError
from ..scene.builtin_library import ensure_builtin_library
from ..scene.config import RENDER_PRESETS, RenderConfig, SceneConfig
from . import bl_build, bl_render
from .generator import SceneRejected, build_scene, generate_scene, prepare_context, prepare_run
from .library_browser import LIBRARY_PROP, OBJECT_ID_PROP
from .readback import (  # noqa: F401  (re-exported: the composition's tags, error, reading back and check)
    CATEGORY_PROP,
    FLOOR_Z_PROP,
    INSTANCE_PROP,
    SCALE_TOLERANCE,
    ComposedScene,
    ComposeError,
    ReachabilityResult,
    camera_spec,
    check_reachability,
    intrinsics_from_camera,
    read_composed,
)

COLLECTION_NAME = "BinGrasp Bin"
WORK_SCENE_NAME = "BinGrasp Dataset"
PREVIEW_IMAGE_NAME = "BinGrasp Preview"


# ------------------------------------------------------------------ library
def builtin_library_dir() -> Path:
    """Where the built-in primitive library lives for the UI (the extension's user folder, else the temp folder)."""
    try:
        return Path(bpy.utils.extension_path_user(__package__.rpartition(".")[0], path="builtin_library", create=True))
    except (ValueError, AttributeError, RuntimeError, OSError):
        return Path(tempfile.gettempdir()) / "bingrasp_builtin_library"


def resolve_library(candidates, use_builtin: bool, builtin_dir: Path | None = None) -> Path:
    """The grasp library folder: the first non-empty candidate (Blender paths), or the built-in shapes."""
    if use_builtin:
        return ensure_builtin_library(builtin_dir or builtin_library_dir())
    for folder in candidates:
        if folder:
            root = Path(bpy.path.abspath(folder)).expanduser()
            GraspLibrary(root)  # a clear LibraryError for a missing or broken folder
            return root.resolve()
    raise LibraryError(
        "no grasp library folder set: choose one in the Composition panel, the Grasp Library panel or the add-on "
        "preferences, or tick Built-in Shapes"
    )


def with_render_preset(config: SceneConfig, preset: str) -> SceneConfig:
    """``config`` with the render section's preset keys set from ``preset`` (the other keys kept)."""
    if preset not in RENDER_PRESETS:
        raise ComposeError(f"render preset {preset!r} is not one of {', '.join(RENDER_PRESETS)}")
    render = dataclasses.replace(config.render, **RENDER_PRESETS[preset], preset=preset)
    return dataclasses.replace(config, render=render)


# ------------------------------------------------------------------ compose
@dataclass(frozen=True)
class ComposeResult:
    collection: str
    objects: int
    packaging: int
    attempts: int
    settled: bool
    frames: int


def compose_bin(config: SceneConfig, library_root, seed: int, index: int, scene=None, warn=print) -> ComposeResult:
    """Build scene ``index`` of run ``seed`` into the collection "BinGrasp Bin" of ``scene`` (replacing an earlier one)."""
    scene = scene or bpy.context.scene
    if scene.rigidbody_world is not None:
        raise ComposeError(
            f"scene {scene.name!r} has a rigid body world of its own; Compose Bin settles the bin in one it removes "
            "afterwards. Compose in a new scene, or remove the rigid body world (Scene properties > Rigid Body World)"
        )
    if scene.world is not None and not scene.world.get(bl_build.TAG):
        scene.world.use_fake_user = True  # the bin brings its own world; keep the user's for later
    ctx = prepare_context(config, library_root, seed, reset_mode="collection", collection=COLLECTION_NAME, warn=warn)
    with bpy.context.temp_override(scene=scene, view_layer=scene.view_layers[0]):
        built = build_scene(ctx, index)
        _tag(built, ctx, scene, seed, index)
    plan = built.plan
    return ComposeResult(
        COLLECTION_NAME,
        sum(i.category == "object" for i in plan.instances),
        sum(i.category == "packaging" for i in plan.instances),
        built.attempts,
        bool(plan.settle.settled),
        int(plan.settle.frames),
    )


def _tag(built, ctx, scene, seed, index) -> None:
    plan = built.plan
    coll = bpy.data.collections[COLLECTION_NAME]
    coll["bingrasp_seed"], coll["bingrasp_scene_index"], coll["bingrasp_library"] = int(seed), int(index), str(ctx.library_root)
    built.objects[0][INSTANCE_PROP], built.objects[0][CATEGORY_PROP] = 0, "ground"
    for inst in plan.all_instances():
        obj = built.objects[inst.instance_id]
        obj[INSTANCE_PROP], obj[CATEGORY_PROP] = int(inst.instance_id), inst.category
        if inst.category == "object":
            obj[OBJECT_ID_PROP], obj[LIBRARY_PROP] = inst.object_id, str(ctx.library_root)
        elif inst.category == "carrier":
            obj[FLOOR_Z_PROP] = float(plan.carrier.floor_z)
    if scene.camera is not None:
        scene.camera[CATEGORY_PROP] = "camera"


# ------------------------------------------------------------------ rendering
def render_preview(scene, render: RenderConfig, seed: int, path: Path | None = None, percentage: int = 100):
    """Render the scene camera's view once to ``path`` (default: Blender's temp folder) into the image "BinGrasp Preview"."""
    if scene.camera is None:
        raise ComposeError(f"scene {scene.name!r} has no camera; compose a bin first")
    if render.engine == "NONE":
        raise ComposeError(
            "the render settings make no picture (engine NONE, preset 'labels'); choose the preview, quick, final or eevee preset"
        )
    path = (
        Path(path) if path else Path(bpy.app.tempdir or tempfile.gettempdir()) / f"bingrasp_preview_{bpy.path.clean_name(scene.name)}.png"
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    old = scene.render.resolution_percentage
    try:
        scene.render.resolution_percentage = int(percentage)
        bl_render.configure(scene, render, seed)
        bl_render.render_rgb(scene, path)
    finally:
        scene.render.resolution_percentage = old
    image = bpy.data.images.get(PREVIEW_IMAGE_NAME)
    if image is None:
        image = bpy.data.images.load(str(path), check_existing=False)
        image.name = PREVIEW_IMAGE_NAME
    else:
        image.filepath = str(path)
        image.reload()
    return image


def preview_seed(run_seed: int, index: int) -> int:
    """The render seed scene ``index`` gets in a dataset (so the preview's noise matches)."""
    return seeding.derive_int_seed(run_seed, "scene", index)


# ------------------------------------------------------------------ datasets
@dataclass(frozen=True)
class StepOutcome:
    index: int
    status: str  # "written", "skipped" or "failed"
    message: str = ""


class DatasetJob:
    """Scenes ``start .. start + count - 1`` of a run written to ``out_dir``, one per :meth:`step`, exactly as
    headless/generate.py writes them (``prepare_run`` + ``generate_scene``), built in a scene of their own."""

    def __init__(self, config: SceneConfig, library_root, out_dir, seed: int, start: int, count: int, force: bool = False, warn=print):
        self.scene = bpy.data.scenes.new(WORK_SCENE_NAME)
        self.collection = f"{self.scene.name} objects"
        self.indices = list(range(int(start), int(start) + int(count)))
        self.position, self.force = 0, force
        self.counts = Counter()
        try:
            with self._override():
                self.ctx = prepare_run(
                    config,
                    library_root,
                    out_dir,
                    seed,
                    scene_count=int(start) + int(count),
                    reset_mode="collection",
                    warn=warn,
                    collection=self.collection,
                )
            self.ctx.store.sync_index()
        except BaseException:
            self.close()
            raise

    def _override(self):
        return bpy.context.temp_override(scene=self.scene, view_layer=self.scene.view_layers[0])

    @property
    def done(self) -> bool:
        return self.position >= len(self.indices)

    @property
    def fraction(self) -> float:
        return self.position / max(len(self.indices), 1)

    def step(self) -> StepOutcome:
        """Make the next scene (a failed scene is reported and the run goes on)."""
        index = self.indices[self.position]
        self.position += 1
        try:
            with self._override():
                result = generate_scene(self.ctx, index, force=self.force)
        except SceneRejected as err:
            outcome = StepOutcome(index, "failed", str(err))
        except Exception as err:  # a broken scene must not stop the batch
            outcome = StepOutcome(index, "failed", f"scene {index}: {type(err).__name__}: {err}")
        else:
            outcome = StepOutcome(
                index,
                "skipped" if result.skipped else "written",
                "complete, skipped" if result.skipped else f"{result.n_reachable}/{result.n_grasps} grasps reachable",
            )
        self.counts[outcome.status] += 1
        return outcome

    def close(self) -> None:
        """Remove the work scene and everything built in it."""
        coll = bpy.data.collections.get(self.collection)
        if coll is not None:
            bl_build.clear_scene(coll)
            bpy.data.collections.remove(coll)
        if self.scene is not None and self.scene.name in bpy.data.scenes:
            for obj in list(self.scene.collection.all_objects):
                if obj.get(bl_build.TAG):
                    bpy.data.objects.remove(obj, do_unlink=True)
            world = self.scene.world
            bpy.data.scenes.remove(self.scene)
            if world is not None and world.get(bl_build.TAG) and world.users == 0:
                bpy.data.worlds.remove(world)
        self.scene = None

    def summary(self) -> str:
        c = self.counts
        return f"{c['written']} scene(s) written, {c['skipped']} already complete, {c['failed']} failed -> {self.ctx.store.root}"
