"""The viewport overlay that draws grasp glyphs (a gpu draw handler).

The handler only draws lines prepared on the CPU (:func:`library_browser.scene_glyphs`).
GPU batches are built inside the draw callback, so nothing here needs a GPU context in
background mode (where Blender never calls draw handlers).
"""

from __future__ import annotations

import bpy
import numpy as np


class GraspOverlay:
    """One draw handler and the lines it draws. Created by register(), removed by unregister()."""

    def __init__(self):
        self._handle = None
        self.positions = np.zeros((0, 3), dtype=np.float32)
        self.colours = np.zeros((0, 4), dtype=np.float32)

    @property
    def active(self) -> bool:
        return self._handle is not None

    def show(self, positions, colours):
        self.positions = np.asarray(positions, dtype=np.float32)
        self.colours = np.asarray(colours, dtype=np.float32)
        if self._handle is None:
            self._handle = bpy.types.SpaceView3D.draw_handler_add(self._draw, (), "WINDOW", "POST_VIEW")

    def hide(self):
        if self._handle is not None:
            bpy.types.SpaceView3D.draw_handler_remove(self._handle, "WINDOW")
            self._handle = None
        self.positions = self.positions[:0]
        self.colours = self.colours[:0]

    def _draw(self):
        if bpy.app.background or len(self.positions) == 0:
            return
        import gpu
        from gpu_extras.batch import batch_for_shader

        shader = gpu.shader.from_builtin("FLAT_COLOR" if bpy.app.version >= (4, 0, 0) else "3D_FLAT_COLOR")
        batch = batch_for_shader(shader, "LINES", {"pos": self.positions.tolist(), "color": self.colours.tolist()})
        gpu.state.line_width_set(2.0)
        gpu.state.depth_test_set("LESS_EQUAL")
        shader.bind()
        batch.draw(shader)
        gpu.state.depth_test_set("NONE")
        gpu.state.line_width_set(1.0)
