"""RGB rendering with Cycles (CPU or GPU), EEVEE or Workbench (thin bpy layer)."""

from __future__ import annotations

from pathlib import Path

import bpy

from ..common import png
from ..common.c_stdout import c_stderr_captured, c_stdout_captured, pass_on
from ..scene.config import RenderConfig
from . import bl_compat

GPU_BACKENDS = ("OPTIX", "CUDA", "HIP", "ONEAPI", "METAL")
BLENDER_RENDER_NOISE = ("Saved:", "Time:", "Fra:")  # what a still render prints on stdout when all is well
# what Workbench and EEVEE print on stderr through Mesa's EGL when a context config does not match, and then render anyway
SOFTWARE_GL_NOISE = ("EGL Error (0x3009): EGL_BAD_MATCH",)


def enable_gpu() -> str | None:
    """Turn on every GPU Cycles finds; returns the backend or None when there is none."""
    try:
        prefs = bpy.context.preferences.addons["cycles"].preferences
    except KeyError:
        return None
    for backend in GPU_BACKENDS:
        try:
            prefs.compute_device_type = backend
        except TypeError:
            continue
        prefs.get_devices()
        devices = [d for d in prefs.devices if d.type == backend]
        if devices:
            for d in prefs.devices:
                d.use = d.type == backend
            return backend
    return None


def configure(scene, cfg: RenderConfig, seed: int) -> dict:
    """Set the engine and its quality settings; returns what was used (for the annotation)."""
    used = {"engine": cfg.engine, "rgb": cfg.engine != "NONE"}
    render = scene.render
    render.film_transparent = False
    scene.view_settings.view_transform = cfg.view_transform
    if cfg.threads:
        render.threads_mode, render.threads = "FIXED", cfg.threads
    bl_compat.set_png_output(render.image_settings)
    if cfg.engine == "NONE":
        return used
    render.engine = bl_compat.engine_id(cfg.engine)
    if cfg.engine == "CYCLES":
        cycles = scene.cycles
        device = "CPU"
        if cfg.device == "GPU":
            backend = enable_gpu()
            if backend:
                device = "GPU"
                used["gpu_backend"] = backend
        cycles.device = device
        cycles.samples = cfg.samples
        cycles.seed = int(seed) % (2**31)
        cycles.use_denoising = cfg.denoise
        if cfg.denoise:
            bl_compat.set_denoiser(
                cycles,
                cfg.denoiser if device == "GPU" or cfg.denoiser != "OPTIX" else "OPENIMAGEDENOISE",
                cfg.denoise_quality,
                cfg.denoise_prefilter,
            )
        cycles.max_bounces = cfg.max_bounces
        used.update(
            device=device,
            samples=cfg.samples,
            denoise=cfg.denoise,
            denoise_quality=cfg.denoise_quality,
            denoise_prefilter=cfg.denoise_prefilter,
            max_bounces=cfg.max_bounces,
        )
    elif cfg.engine == "EEVEE":
        bl_compat.set_eevee_samples(scene, cfg.eevee_samples)
        used.update(samples=cfg.eevee_samples)
    else:
        shading = scene.display.shading
        shading.light = "STUDIO"
        shading.color_type = "MATERIAL"
    return used


def render_rgb(scene, path: Path) -> Path:
    """Render the scene camera's view to an 8-bit RGB PNG at ``path``."""
    scene.render.filepath = str(path)
    # Blender's "Saved: ..." and "Time: ..." lines (stdout) and software OpenGL's EGL messages (stderr) would break the progress bar
    with c_stdout_captured() as printed, c_stderr_captured() as complained:
        bpy.ops.render.render(write_still=True, scene=scene.name)
    pass_on(printed.text, noise=BLENDER_RENDER_NOISE)  # anything else (errors, warnings) goes to stderr
    pass_on(complained.text, noise=SOFTWARE_GL_NOISE)
    path = Path(path)
    if not path.is_file():
        raise RuntimeError(f"Blender did not write {path}; check the render settings")
    path.write_bytes(png.without_text(path.read_bytes()))  # the same seed gives the same file, byte for byte
    return path
