"""Operators: thin wrappers that turn properties into options and call plain functions."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import bpy
from bpy.props import BoolProperty, StringProperty

from ..common.library import LibraryError
from . import library_browser, session
from ..common.interpreter import check_interpreter
from .preferences import get_preferences
from ..common.sim_process import SimulationProcess, SimulationRequest


def _settings(context):
    return context.scene.bingrasp


def _library_dir(context) -> str:
    settings = _settings(context)
    if settings.library_dir:
        return settings.library_dir
    prefs = get_preferences(context)
    return prefs.library_dir if prefs else ""


class BINGRASP_OT_check_interpreter(bpy.types.Operator):
    """Check that the simulation Python can import pybullet, trimesh and bingrasp.sim"""

    bl_idname = "bingrasp.check_interpreter"
    bl_label = "Check Simulation Python"
    bl_options = {"REGISTER"}

    python_path: StringProperty(name="Python", description="Interpreter to check (empty: the one in the add-on preferences)", subtype="FILE_PATH", default="")

    def execute(self, context):
        path = self.python_path
        if not path:
            prefs = get_preferences(context)
            path = prefs.python_path if prefs else ""
        report = check_interpreter(bpy.path.abspath(path) if path else path)
        self.report({"INFO"} if report.ok else {"WARNING"}, report.summary())
        return {"FINISHED"}


class BINGRASP_OT_load_library(bpy.types.Operator):
    """Read the grasp library's index and list its objects"""

    bl_idname = "bingrasp.load_library"
    bl_label = "Load Library"
    bl_options = {"REGISTER"}

    def execute(self, context):
        settings = _settings(context)
        try:
            library = library_browser.open_library(_library_dir(context))
            count = library_browser.refresh_objects(settings, library)
        except LibraryError as err:
            settings.objects.clear()
            settings.grasps.clear()
            self.report({"WARNING"}, str(err))
            return {"CANCELLED"}
        if count:
            settings.active_object_index = min(settings.active_object_index, count - 1)
            bpy.ops.bingrasp.load_grasps("EXEC_DEFAULT")
        self.report({"INFO"}, f"Grasp library {library.root}: {count} objects")
        return {"FINISHED"}


class BINGRASP_OT_load_grasps(bpy.types.Operator):
    """List the grasps of the active library object"""

    bl_idname = "bingrasp.load_grasps"
    bl_label = "Load Grasps"
    bl_options = {"INTERNAL"}

    def execute(self, context):
        settings = _settings(context)
        if not 0 <= settings.active_object_index < len(settings.objects):
            settings.grasps.clear()
            return {"CANCELLED"}
        object_id = settings.objects[settings.active_object_index].object_id
        active = context.view_layer.objects.active if context.view_layer else None
        reach = library_browser.reachability_of(active) if active is not None and active.get(library_browser.OBJECT_ID_PROP) == object_id else {}
        try:
            library = library_browser.open_library(_library_dir(context))
            library_browser.fill_grasps(settings, library, object_id, reach)
        except LibraryError as err:
            self.report({"WARNING"}, str(err))
            return {"CANCELLED"}
        return {"FINISHED"}


class BINGRASP_OT_show_grasps(bpy.types.Operator):
    """Draw the grasps of library objects in the scene as gripper glyphs"""

    bl_idname = "bingrasp.show_grasps"
    bl_label = "Show Grasps"
    bl_options = {"REGISTER"}

    show: BoolProperty(name="Show", default=True)

    def execute(self, context):
        settings = _settings(context)
        overlay = session.current().overlay
        if self.show:
            positions, colours = library_browser.scene_glyphs(context.scene, settings, settings.colour_by_reason)
            overlay.show(positions, colours)
            self.report({"INFO"}, f"Showing {len(positions) // 8} grasps")
        else:
            overlay.hide()
        settings.show_grasps = self.show
        for area in getattr(context.screen, "areas", []) or []:
            if area.type == "VIEW_3D":
                area.tag_redraw()
        return {"FINISHED"}


class BINGRASP_OT_add_to_scene(bpy.types.Operator):
    """Bring the active library object into the scene, with its grasps"""

    bl_idname = "bingrasp.add_to_scene"
    bl_label = "Add to Scene"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        settings = _settings(context)
        if not 0 <= settings.active_object_index < len(settings.objects):
            self.report({"WARNING"}, "No library object selected; load a library first")
            return {"CANCELLED"}
        object_id = settings.objects[settings.active_object_index].object_id
        try:
            library = library_browser.open_library(_library_dir(context))
            obj = library_browser.add_object_to_scene(context, library, object_id)
        except (LibraryError, ValueError) as err:
            self.report({"WARNING"}, str(err))
            return {"CANCELLED"}
        if settings.show_grasps:
            bpy.ops.bingrasp.show_grasps("EXEC_DEFAULT", show=True)
        self.report({"INFO"}, f"Added {obj.name} ({object_id})")
        return {"FINISHED"}


class BINGRASP_OT_run_simulation(bpy.types.Operator):
    """Run the grasp simulation in the simulation Python (Esc cancels)"""

    bl_idname = "bingrasp.run_simulation"
    bl_label = "Run Grasp Simulation"
    bl_options = {"REGISTER"}

    timeout_s: bpy.props.FloatProperty(name="Timeout", description="Give up after this many seconds (0: never)", default=0.0, min=0.0)

    def _start(self, context) -> bool:
        settings = _settings(context)
        prefs = get_preferences(context)
        python = bpy.path.abspath(prefs.python_path) if prefs and prefs.python_path else ""
        report = check_interpreter(python)
        if not report.ok:
            self.report({"WARNING"}, report.summary())
            return False
        library_dir = _library_dir(context)
        if not library_dir:
            self.report({"WARNING"}, "Set a grasp library folder to write to (BinGrasp panel or add-on preferences)")
            return False
        self._work_dir = tempfile.TemporaryDirectory(prefix="bingrasp_sim_")
        try:
            meshes = library_browser.simulation_inputs(context, settings, Path(self._work_dir.name))
        except (FileNotFoundError, ValueError) as err:
            self.report({"WARNING"}, str(err))
            return False
        request = SimulationRequest(
            python=python,
            library_dir=bpy.path.abspath(library_dir),
            meshes=meshes,
            unit=settings.sim_unit if settings.sim_source == "FILES" else "m",
            preset=settings.sim_preset,
            workers=settings.sim_workers,
            seed=settings.sim_seed,
        )
        try:
            self._process = SimulationProcess(request)
        except OSError as err:
            self.report({"WARNING"}, f"Cannot start the simulation: {err}")
            return False
        self._started = time.monotonic()
        settings.sim_running, settings.sim_progress, settings.sim_message = True, 0.0, "starting"
        return True

    def _step(self, context) -> bool:
        """Poll the subprocess; True when it has finished (or timed out)."""
        settings = _settings(context)
        status = self._process.poll()
        settings.sim_progress = status.fraction
        settings.sim_message = status.message
        if self.timeout_s and time.monotonic() - self._started > self.timeout_s and not status.finished:
            self._process.cancel()
            status.errors.append(f"timed out after {self.timeout_s:.0f} s")
        return status.finished

    def _finish(self, context, cancelled=False):
        settings = _settings(context)
        status = self._process.status
        settings.sim_running = False
        self._work_dir.cleanup()
        for error in status.errors:
            self.report({"WARNING"}, error)
        if cancelled:
            settings.sim_message = "cancelled"
            self.report({"WARNING"}, "Grasp simulation cancelled")
            return {"CANCELLED"}
        bpy.ops.bingrasp.load_library("EXEC_DEFAULT")
        ok = status.returncode == 0
        settings.sim_message = "done" if ok else "failed"
        self.report({"INFO"} if ok else {"ERROR"}, f"Grasp simulation {'finished' if ok else 'failed'} ({len(status.errors)} problem(s))")
        return {"FINISHED"} if ok or not status.errors else {"CANCELLED"}

    def execute(self, context):
        # blocking path: background mode and scripts (EXEC_DEFAULT)
        if not self._start(context):
            return {"CANCELLED"}
        while not self._step(context):
            time.sleep(0.1)
        return self._finish(context)

    def invoke(self, context, event):
        if not self._start(context):
            return {"CANCELLED"}
        self._timer = context.window_manager.event_timer_add(0.25, window=context.window)
        context.window_manager.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC":
            self._process.cancel()
            context.window_manager.event_timer_remove(self._timer)
            context.workspace.status_text_set(None)
            return self._finish(context, cancelled=True)
        if event.type == "TIMER":
            if self._step(context):
                context.window_manager.event_timer_remove(self._timer)
                context.workspace.status_text_set(None)
                return self._finish(context)
            context.workspace.status_text_set(f"BinGrasp simulation {100 * _settings(context).sim_progress:.0f} %: {_settings(context).sim_message}  (Esc to cancel)")
            for area in context.screen.areas:
                if area.type == "VIEW_3D":
                    area.tag_redraw()
        return {"PASS_THROUGH"}


CLASSES = (
    BINGRASP_OT_check_interpreter,
    BINGRASP_OT_load_library,
    BINGRASP_OT_load_grasps,
    BINGRASP_OT_show_grasps,
    BINGRASP_OT_add_to_scene,
    BINGRASP_OT_run_simulation,
)
