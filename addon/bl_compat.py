"""Differences between the Blender versions bingrasp supports (4.2 LTS to 5.x), in one place."""

from __future__ import annotations

import bpy


def blender_version() -> str:
    return bpy.app.version_string


def engine_id(engine: str) -> str:
    """Blender's identifier of ``CYCLES``, ``EEVEE`` or ``WORKBENCH`` in this version.

    EEVEE is ``BLENDER_EEVEE_NEXT`` in 4.2 to 4.4 and ``BLENDER_EEVEE`` from 5.0 on.
    """
    items = {item.identifier for item in bpy.types.RenderSettings.bl_rna.properties["engine"].enum_items}
    if engine == "CYCLES":
        return "CYCLES"
    if engine == "WORKBENCH":
        return "BLENDER_WORKBENCH"
    if engine == "EEVEE":
        for name in ("BLENDER_EEVEE_NEXT", "BLENDER_EEVEE"):
            if name in items:
                return name
    raise ValueError(f"render engine {engine!r} is not available in Blender {blender_version()} (it has {', '.join(sorted(items))})")


def set_png_output(image_settings) -> None:
    """8-bit RGB PNG output (Blender 5.0 added ``media_type``, which must be IMAGE for PNG)."""
    if hasattr(image_settings, "media_type"):
        image_settings.media_type = "IMAGE"
    image_settings.file_format = "PNG"
    image_settings.color_mode = "RGB"
    image_settings.color_depth = "8"


def set_eevee_samples(scene, samples: int) -> None:
    eevee = scene.eevee
    if hasattr(eevee, "taa_render_samples"):
        eevee.taa_render_samples = samples


def set_denoiser(cycles, denoiser: str, quality: str, prefilter: str) -> None:
    """Cycles denoising settings; ``denoising_quality`` exists from 4.1 on."""
    cycles.denoiser = denoiser
    if hasattr(cycles, "denoising_prefilter"):
        cycles.denoising_prefilter = prefilter
    if hasattr(cycles, "denoising_quality"):
        cycles.denoising_quality = quality
    if hasattr(cycles, "denoising_use_gpu"):
        cycles.denoising_use_gpu = False


def principled_inputs(node) -> dict:
    """Names of the Principled BSDF inputs used here (stable from 4.0 on)."""
    names = {s.name for s in node.inputs}
    return {
        "base": "Base Color",
        "rough": "Roughness",
        "metal": "Metallic",
        "spec": "Specular IOR Level" if "Specular IOR Level" in names else None,
    }


def ensure_nodes(idblock) -> None:
    """Node-based material/world: ``use_nodes`` is needed before 5.0 and deprecated (always on) from 5.0."""
    if bpy.app.version < (5, 0, 0) and not idblock.use_nodes:
        idblock.use_nodes = True
