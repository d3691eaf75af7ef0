"""The Grasp Simulation feature: checking the simulation Python, running the simulation, and its panel.

Blender's Python has no pybullet, so the simulation runs as a subprocess in the interpreter set in
the preferences (:mod:`bingrasp.common.sim_process`); the operator polls it through :class:`.ModalJob`.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import bpy
from bpy.props import StringProperty

from ..common.interpreter import check_interpreter
from ..common.library import LibraryError
from ..common.sim_process import SimulationProcess, SimulationRequest
from . import library_actions, library_browser
from .modal_job import ModalJob
from .preferences import get_preferences


def _python_path(context, override: str = "") -> str:
    path = override
    if not path:
        prefs = get_preferences(context)
        path = prefs.python_path if prefs else ""
    return bpy.path.abspath(path) if path else ""


class BINGRASP_OT_check_interpreter(bpy.types.Operator):
    """Check that the simulation Python can import pybullet, trimesh and bingrasp.sim"""

    bl_idname = "bingrasp.check_interpreter"
    bl_label = "Check Simulation Python"
    bl_options = {"REGISTER"}

    python_path: StringProperty(
        name="Python", description="Interpreter to check (empty: the one in the add-on preferences)", subtype="FILE_PATH", default=""
    )

    def execute(self, context):
        report = check_interpreter(_python_path(context, self.python_path))
        self.report({"INFO"} if report.ok else {"WARNING"}, report.summary())
        return {"FINISHED"}


class BINGRASP_OT_run_simulation(ModalJob, bpy.types.Operator):
    """Run the grasp simulation in the simulation Python (Esc cancels)"""

    bl_idname = "bingrasp.run_simulation"
    bl_label = "Run Grasp Simulation"
    bl_options = {"REGISTER"}
    blocking_poll_s = 0.1

    timeout_s: bpy.props.FloatProperty(name="Timeout", description="Give up after this many seconds (0: never)", default=0.0, min=0.0)

    def job_start(self, context) -> bool:
        settings = library_actions.settings_of(context)
        python = _python_path(context)
        report = check_interpreter(python)
        if not report.ok:
            self.report({"WARNING"}, report.summary())
            return False
        library_dir = library_actions.library_dir(context)
        if not library_dir:
            self.report({"WARNING"}, "Set a grasp library folder to write to (BinGrasp panel or add-on preferences)")
            return False
        self._work_dir = tempfile.TemporaryDirectory(prefix="bingrasp_sim_")
        try:
            meshes = library_browser.simulation_inputs(context, settings, Path(self._work_dir.name))
            request = SimulationRequest(
                python=python,
                library_dir=bpy.path.abspath(library_dir),
                meshes=meshes,
                unit=settings.sim_unit if settings.sim_source == "FILES" else "m",
                preset=settings.sim_preset,
                workers=settings.sim_workers,
                seed=settings.sim_seed,
            )
            self._process = SimulationProcess(request)
        except (FileNotFoundError, ValueError, OSError) as err:
            self._work_dir.cleanup()
            self.report({"WARNING"}, f"Cannot start the simulation: {err}")
            return False
        self._started = time.monotonic()
        settings.sim_running, settings.sim_progress, settings.sim_message = True, 0.0, "starting"
        return True

    def job_step(self, context) -> bool:
        settings = library_actions.settings_of(context)
        status = self._process.poll()
        settings.sim_progress = status.fraction
        settings.sim_message = status.message
        if self.timeout_s and time.monotonic() - self._started > self.timeout_s and not status.finished:
            self._process.cancel()
            status.errors.append(f"timed out after {self.timeout_s:.0f} s")
        return status.finished

    def job_cancel(self, context):
        self._process.cancel()

    def job_fraction(self, context) -> float:
        return library_actions.settings_of(context).sim_progress

    def job_status(self, context) -> str:
        settings = library_actions.settings_of(context)
        return f"BinGrasp simulation {100 * settings.sim_progress:.0f} %: {settings.sim_message}"

    def job_finish(self, context, cancelled: bool):
        settings = library_actions.settings_of(context)
        status = self._process.status
        settings.sim_running = False
        self._work_dir.cleanup()
        for error in status.errors:
            self.report({"WARNING"}, error)
        if cancelled:
            settings.sim_message = "cancelled"
            self.report({"WARNING"}, "Grasp simulation cancelled")
            return {"CANCELLED"}
        try:
            _library, grasp_problem = library_actions.load_library(context)
            if grasp_problem:
                self.report({"WARNING"}, grasp_problem)
        except LibraryError as err:
            self.report({"WARNING"}, str(err))
        ok = status.returncode == 0
        settings.sim_message = "done" if ok else "failed"
        self.report({"INFO"} if ok else {"ERROR"}, f"Grasp simulation {'finished' if ok else 'failed'} ({len(status.errors)} problem(s))")
        return {"FINISHED"} if ok or not status.errors else {"CANCELLED"}


class BINGRASP_PT_simulation(bpy.types.Panel):
    bl_label = "Grasp Simulation"
    bl_idname = "BINGRASP_PT_simulation"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "BinGrasp"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        settings = context.scene.bingrasp
        prefs = get_preferences(context)
        if prefs is not None:
            row = layout.row(align=True)
            row.prop(prefs, "python_path", text="Python")
            row.operator("bingrasp.check_interpreter", text="", icon="CHECKMARK")
        layout.prop(settings, "sim_source")
        if settings.sim_source == "FILES":
            layout.prop(settings, "sim_files_dir")
            layout.prop(settings, "sim_unit")
        col = layout.column(align=True)
        col.prop(settings, "sim_preset")
        col.prop(settings, "sim_workers")
        col.prop(settings, "sim_seed")
        if settings.sim_running:
            layout.prop(settings, "sim_progress", text=settings.sim_message or "Running", slider=True)
        else:
            layout.operator("bingrasp.run_simulation", icon="PLAY")
            if settings.sim_message:
                layout.label(text=f"Last run: {settings.sim_message}")


CLASSES = (BINGRASP_OT_check_interpreter, BINGRASP_OT_run_simulation, BINGRASP_PT_simulation)
