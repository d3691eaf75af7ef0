"""What the library operators do, as plain functions over the Blender context (operators never call operators).

Each raises :class:`~bingrasp.common.library.LibraryError` (or ValueError) with a message for
the user; the operators turn that into a WARNING report.
"""

from __future__ import annotations

from ..common.library import LibraryError
from . import library_browser, session
from .preferences import get_preferences


def settings_of(context):
    return context.scene.bingrasp


def library_dir(context) -> str:
    """The Grasp Library panel's folder, else the add-on preferences' (a Blender path; may be empty)."""
    settings = settings_of(context)
    if settings.library_dir:
        return settings.library_dir
    prefs = get_preferences(context)
    return prefs.library_dir if prefs else ""


def load_library(context):
    """List the library's objects and the active object's grasps; returns (the library, why its grasps could not be listed or None)."""
    settings = settings_of(context)
    try:
        library = library_browser.open_library(library_dir(context))
        count = library_browser.refresh_objects(settings, library)
    except Exception:
        settings.objects.clear()
        settings.grasps.clear()
        raise
    if count:
        settings.active_object_index = min(settings.active_object_index, count - 1)
        try:
            load_grasps(context)
        except LibraryError as err:  # the objects are listed; one object's file is unreadable
            return library, str(err)
    return library, None


def load_grasps(context) -> int:
    """List the grasps of the active library object (with the reachability stored on the active scene object); returns how many."""
    settings = settings_of(context)
    if not 0 <= settings.active_object_index < len(settings.objects):
        settings.grasps.clear()
        return 0
    object_id = settings.objects[settings.active_object_index].object_id
    active = context.view_layer.objects.active if context.view_layer else None
    on_active = active is not None and active.get(library_browser.OBJECT_ID_PROP) == object_id
    reach = library_browser.reachability_of(active) if on_active else {}
    library = library_browser.open_library(library_dir(context))
    return library_browser.fill_grasps(settings, library, object_id, reach)


def show_grasps(context, show: bool = True) -> int:
    """Draw (or hide) the glyphs of every library object's grasps in the scene; returns how many are drawn."""
    settings = settings_of(context)
    overlay = session.current().overlay
    count = 0
    if show:
        positions, colours = library_browser.scene_glyphs(context.scene, settings, settings.colour_by_reason)
        overlay.show(positions, colours)
        count = len(positions) // 8
    else:
        overlay.hide()
    settings.show_grasps = show
    for area in getattr(context.screen, "areas", None) or []:
        if area.type == "VIEW_3D":
            area.tag_redraw()
    return count
