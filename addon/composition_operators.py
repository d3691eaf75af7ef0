"""Operators of the Composition panel: properties -> SceneConfig -> the function headless/generate.py uses.

Bad input (a config value, a library folder, an output folder) gives a WARNING report
and CANCELLED, never an exception. Render Dataset is modal when invoked from the UI
(a timer makes one scene per tick, Esc cancels between scenes) and blocking when run
with EXEC_DEFAULT (scripts, tests).
"""

from __future__ import annotations

from pathlib import Path

import bpy
from bpy.props import BoolProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from ..common.atomic import write_text_atomic
from ..common.config_fields import ConfigError
from ..common.library import LibraryError
from ..scene.config import SceneConfig, config_to_toml, load_config
from ..scene.dataset_writer import DatasetStoreError
from . import compose, library_actions
from .config_properties import add_item, config_from_properties, config_to_properties, ensure_defaults, remove_item
from .generator import SceneRejected
from .modal_job import ModalJob
from .preferences import get_preferences

USER_ERRORS = (ConfigError, LibraryError, compose.ComposeError, SceneRejected, DatasetStoreError, OSError)


def _panel(context):
    return context.scene.bingrasp_compose


def _abspath(path: str) -> str:
    return bpy.path.abspath(path) if path else path


def scene_config(context) -> SceneConfig:
    """The validated config of the Composition panel (list settings get their defaults on first use)."""
    props = _panel(context).config
    ensure_defaults(props)
    return config_from_properties(props, resolve_path=_abspath)


def library_root(context, builtin_dir: Path | None = None) -> Path:
    """The Composition panel's library, else the Grasp Library panel's, else the preferences' (or the built-in shapes)."""
    panel, prefs = _panel(context), get_preferences(context)
    candidates = [panel.library_dir, context.scene.bingrasp.library_dir, prefs.library_dir if prefs else ""]
    return compose.resolve_library(candidates, panel.use_builtin_library, builtin_dir)


class BINGRASP_OT_compose_bin(bpy.types.Operator):
    """Build a bin scene from the composition settings into the collection "BinGrasp Bin" (replacing the last one)"""

    bl_idname = "bingrasp.compose_bin"
    bl_label = "Compose Bin"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        panel = _panel(context)
        try:
            result = compose.compose_bin(
                scene_config(context),
                library_root(context),
                panel.seed,
                panel.scene_index,
                context.scene,
                warn=lambda text: self.report({"WARNING"}, text),
            )
        except USER_ERRORS as err:
            self.report({"WARNING"}, str(err))
            return {"CANCELLED"}
        state = "settled" if result.settled else "NOT settled"
        self.report(
            {"INFO"},
            f"Composed scene {panel.scene_index} of seed {panel.seed} in '{result.collection}': {result.objects} objects, "
            f"{result.packaging} packaging pieces ({result.attempts} attempt(s), {state} after {result.frames} frames)",
        )
        return {"FINISHED"}


class BINGRASP_OT_check_reachability(bpy.types.Operator):
    """Check every grasp of the composed objects at their current poses and colour the glyphs by reason"""

    bl_idname = "bingrasp.check_reachability"
    bl_label = "Check Reachability"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        collection = bpy.data.collections.get(compose.COLLECTION_NAME)
        if collection is None:
            self.report({"WARNING"}, f"No composed bin (collection '{compose.COLLECTION_NAME}'); press Compose Bin first")
            return {"CANCELLED"}
        try:
            result = compose.check_reachability(collection, scene_config(context), context.scene)
        except USER_ERRORS as err:
            self.report({"WARNING"}, str(err))
            return {"CANCELLED"}
        for text in result.warnings:
            self.report({"WARNING"}, text)
        settings = context.scene.bingrasp
        settings.colour_by_reason = True
        library_actions.show_grasps(context, True)
        if len(settings.objects):  # the grasp list shows the reasons of the active object
            try:
                library_actions.load_grasps(context)
            except LibraryError as err:
                self.report({"WARNING"}, str(err))
        rejected = ", ".join(f"{n} {reason.replace('_', ' ')}" for reason, n in result.reasons.most_common() if reason != "reachable")
        self.report(
            {"INFO"},
            f"{result.reachable} of {result.grasps} grasps reachable on {result.objects} objects" + (f"; {rejected}" if rejected else ""),
        )
        return {"FINISHED"}


class BINGRASP_OT_render_preview(bpy.types.Operator):
    """Render the composed scene once with the preview preset into the image "BinGrasp Preview\""""

    bl_idname = "bingrasp.render_preview"
    bl_label = "Render Preview"
    bl_options = {"REGISTER"}

    def execute(self, context):
        panel = _panel(context)
        try:
            config = compose.with_render_preset(scene_config(context), panel.preview_preset)
            image = compose.render_preview(
                context.scene,
                config.render,
                compose.preview_seed(panel.seed, panel.scene_index),
                _abspath(panel.preview_path) or None,
                panel.preview_percentage,
            )
        except USER_ERRORS as err:
            self.report({"WARNING"}, str(err))
            return {"CANCELLED"}
        for area in getattr(context.screen, "areas", None) or []:
            if area.type == "IMAGE_EDITOR":
                area.spaces.active.image = image
        self.report({"INFO"}, f"Preview ({panel.preview_preset}) rendered to {image.filepath} (image '{image.name}')")
        return {"FINISHED"}


class BINGRASP_OT_render_dataset(ModalJob, bpy.types.Operator):
    """Render N scenes into the output folder exactly as headless/generate.py does (Esc cancels between scenes)"""

    bl_idname = "bingrasp.render_dataset"
    bl_label = "Render Dataset"
    bl_options = {"REGISTER"}
    timer_interval_s = 0.1

    def job_start(self, context) -> bool:
        panel = _panel(context)
        if panel.running:
            self.report({"WARNING"}, "A dataset is already being rendered; wait for it or press Esc")
            return False
        if not panel.out_dir:
            self.report({"WARNING"}, "Choose an output folder for the dataset (Composition panel > Output)")
            return False
        out = Path(_abspath(panel.out_dir))
        try:
            config = scene_config(context)
            library = library_root(context, builtin_dir=out / "library")
            self._job = compose.DatasetJob(
                config,
                library,
                out,
                panel.seed,
                panel.start,
                panel.scene_count,
                panel.force,
                warn=lambda text: self.report({"WARNING"}, text),
            )
        except USER_ERRORS as err:
            self.report({"WARNING"}, str(err))
            return False
        panel.running, panel.progress, panel.message = True, 0.0, f"0/{panel.scene_count}"
        return True

    def job_step(self, context) -> bool:
        """Make one scene; True when the run is done."""
        panel, job = _panel(context), self._job
        outcome = job.step()
        if outcome.status == "failed":
            self.report({"WARNING"}, outcome.message)
        panel.progress = job.fraction
        panel.message = f"{job.position}/{len(job.indices)}: scene {outcome.index} {outcome.status}"
        return job.done

    def job_cancel(self, context):
        """Scenes are whole between steps, so nothing half-written is left; the work scene is removed."""
        self._job.close()
        _panel(context).running = False

    def job_fraction(self, context) -> float:
        return self._job.fraction

    def job_status(self, context) -> str:
        panel = _panel(context)
        return f"BinGrasp dataset {100 * panel.progress:.0f} %: {panel.message}"

    def job_finish(self, context, cancelled: bool):
        panel, job = _panel(context), self._job
        summary = job.summary()
        job.close()
        panel.running = False
        panel.message = ("cancelled: " if cancelled else "") + summary
        if cancelled:
            self.report({"WARNING"}, f"Render Dataset cancelled after {job.position} of {len(job.indices)} scenes: {summary}")
            return {"CANCELLED"}
        self.report({"INFO"} if not job.counts["failed"] else {"WARNING"}, summary)
        return {"FINISHED"}


class BINGRASP_OT_save_config(bpy.types.Operator, ExportHelper):
    """Write the composition settings as a TOML config that headless/generate.py --config reads"""

    bl_idname = "bingrasp.save_config"
    bl_label = "Save Config"
    bl_options = {"REGISTER"}

    filename_ext = ".toml"
    filter_glob: StringProperty(default="*.toml", options={"HIDDEN"})

    def execute(self, context):
        panel = _panel(context)
        try:
            config = scene_config(context)
        except ConfigError as err:
            self.report({"WARNING"}, str(err))
            return {"CANCELLED"}
        path = Path(_abspath(self.filepath))
        library = "" if panel.use_builtin_library else next((p for p in (panel.library_dir, context.scene.bingrasp.library_dir) if p), "")
        library_arg = f" --library {_abspath(library)}" if library else ""
        header = (
            f"bingrasp scene config, saved from the Blender Composition panel\n"
            f"farm: blender -b -P headless/generate.py -- --config {path}{library_arg} --seed {panel.seed} "
            f"--scenes {panel.scene_count} --out DATASET_FOLDER"
        )
        try:
            write_text_atomic(path, config_to_toml(config, header))
        except OSError as err:
            self.report({"WARNING"}, f"Cannot write {path}: {err}")
            return {"CANCELLED"}
        self.report({"INFO"}, f"Saved the scene config to {path}")
        return {"FINISHED"}


class BINGRASP_OT_load_config(bpy.types.Operator, ImportHelper):
    """Read a TOML scene config into the composition settings"""

    bl_idname = "bingrasp.load_config"
    bl_label = "Load Config"
    bl_options = {"REGISTER", "UNDO"}

    filename_ext = ".toml"
    filter_glob: StringProperty(default="*.toml", options={"HIDDEN"})

    def execute(self, context):
        try:
            config = load_config(_abspath(self.filepath))
        except ConfigError as err:
            self.report({"WARNING"}, str(err))
            return {"CANCELLED"}
        config_to_properties(config, _panel(context).config)
        self.report({"INFO"}, f"Loaded the scene config {self.filepath}")
        return {"FINISHED"}


class BINGRASP_OT_reset_config(bpy.types.Operator):
    """Set the composition settings to the defaults of the scene config"""

    bl_idname = "bingrasp.reset_config"
    bl_label = "Reset Composition Settings"
    bl_options = {"REGISTER", "UNDO"}

    only_lists: BoolProperty(name="Only Unset Lists", default=False, description="Only fill list settings that were never set")

    def execute(self, context):
        props = _panel(context).config
        if self.only_lists:
            ensure_defaults(props)
        else:
            config_to_properties(SceneConfig(), props)
        return {"FINISHED"}


class BINGRASP_OT_config_item_add(bpy.types.Operator):
    """Add an entry to this list setting"""

    bl_idname = "bingrasp.config_item_add"
    bl_label = "Add Entry"
    bl_options = {"REGISTER", "UNDO", "INTERNAL"}

    section: StringProperty()
    field: StringProperty()

    def execute(self, context):
        settings = context.scene.bingrasp
        active = (
            settings.objects[settings.active_object_index].object_id if 0 <= settings.active_object_index < len(settings.objects) else ""
        )
        try:
            add_item(_panel(context).config, self.section, self.field, key=active)
        except ValueError as err:
            self.report({"WARNING"}, str(err))
            return {"CANCELLED"}
        return {"FINISHED"}


class BINGRASP_OT_config_item_remove(bpy.types.Operator):
    """Remove this entry"""

    bl_idname = "bingrasp.config_item_remove"
    bl_label = "Remove Entry"
    bl_options = {"REGISTER", "UNDO", "INTERNAL"}

    section: StringProperty()
    field: StringProperty()
    index: IntProperty(min=0)

    def execute(self, context):
        try:
            removed = remove_item(_panel(context).config, self.section, self.field, self.index)
        except ValueError as err:
            self.report({"WARNING"}, str(err))
            return {"CANCELLED"}
        return {"FINISHED"} if removed else {"CANCELLED"}


CLASSES = (
    BINGRASP_OT_compose_bin,
    BINGRASP_OT_check_reachability,
    BINGRASP_OT_render_preview,
    BINGRASP_OT_render_dataset,
    BINGRASP_OT_save_config,
    BINGRASP_OT_load_config,
    BINGRASP_OT_reset_config,
    BINGRASP_OT_config_item_add,
    BINGRASP_OT_config_item_remove,
)
