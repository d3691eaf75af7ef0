"""Depth images in and out: file formats, hole filling, normalisation (numpy + OpenCV).

Depth is float32 z-depth in metres (OpenCV camera z) with 0 (or NaN/inf) where the
sensor saw nothing. Files: .npy (float metres, or integer millimetres), 16-bit .png
(counts times ``png_scale_m``, millimetres by default), .exr and .tif/.tiff (float
metres, or 16-bit counts); each as (H, W), (H, W, 1) or (1, H, W).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

NORMALISATIONS = ("minmax", "mean", "metric", "median")
MEDIAN_SPAN_M = 0.1  # "median": this many metres nearer than the scene's median depth become -1
DEPTH_SUFFIXES = (".npy", ".png", ".exr", ".tif", ".tiff")


class DepthError(ValueError):
    """A depth file cannot be read; the message names the file and the fix."""


def _cv2():
    os.environ.setdefault("OPENCV_IO_ENABLE_OPENEXR", "1")  # EXR reading is off by default in OpenCV
    import cv2

    return cv2


PLAUSIBLE_M = (0.05, 20.0)  # no depth sensor a bin-picking cell uses reads outside this (metres)


def _as_2d(depth: np.ndarray, path: Path) -> np.ndarray:
    """(H, W) from (H, W), (H, W, 1) or (1, H, W); anything else is refused."""
    d = np.asarray(depth)
    if d.ndim == 3 and d.shape[-1] == 1:
        d = d[..., 0]
    elif d.ndim == 3 and d.shape[0] == 1:
        d = d[0]
    if d.ndim != 2:
        raise DepthError(f"{path}: depth must be (H, W) or (H, W, 1), got shape {d.shape}; give one depth channel")
    return d


def read_depth(path: str | Path, png_scale_m: float = 0.001) -> np.ndarray:
    """float32 (H, W) depth in metres from a depth file; invalid values become 0.

    Layouts (H, W), (H, W, 1) and (1, H, W). Float data is metres; integer data (16-bit PNG/TIFF, and
    an integer .npy too) is counts of ``png_scale_m`` metres (millimetres by default), never metres.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in DEPTH_SUFFIXES:
        raise DepthError(f"{path}: unknown depth format {suffix!r}; use one of {', '.join(DEPTH_SUFFIXES)}")
    if not path.is_file():
        raise DepthError(f"{path}: no such file")
    if path.stat().st_size == 0:
        raise DepthError(f"{path}: the file is empty (0 bytes); write the depth image again (np.save, or a 16-bit PNG in mm)")
    if suffix == ".npy":
        try:
            depth = np.load(path, allow_pickle=False)
        except (ValueError, EOFError, OSError) as err:
            raise DepthError(
                f"{path}: not a plain numpy array ({type(err).__name__}: {err}); save the depth with np.save "
                "as float metres or integer millimetres"
            ) from None
        if depth.dtype == bool or not (np.issubdtype(depth.dtype, np.integer) or np.issubdtype(depth.dtype, np.floating)):
            raise DepthError(f"{path}: array of {depth.dtype}, not depth; save float metres or integer millimetres")
        if np.issubdtype(depth.dtype, np.integer):
            depth = depth.astype(np.float32) * float(png_scale_m)  # an integer .npy holds millimetres (counts), never metres
    else:
        cv2 = _cv2()
        depth = cv2.imread(str(path), cv2.IMREAD_UNCHANGED | cv2.IMREAD_ANYDEPTH)
        if depth is None:
            raise DepthError(f"{path}: OpenCV could not read it (corrupt, or an EXR without OpenEXR support)")
        if depth.ndim == 3 and depth.shape[-1] > 1:
            depth = depth[..., 0] if suffix == ".exr" else None
            if depth is None:
                raise DepthError(f"{path}: a colour image, not a depth map; give a single-channel 16-bit or float image")
        if np.issubdtype(depth.dtype, np.integer):
            if depth.dtype == np.uint8:
                raise DepthError(f"{path}: 8-bit image; depth must be 16-bit counts (mm) or float metres")
            depth = depth.astype(np.float32) * float(png_scale_m)
    depth = _as_2d(depth, path)
    if depth.size and np.issubdtype(depth.dtype, np.floating) and not np.isfinite(depth).any():
        raise DepthError(f"{path}: no depth reading (every pixel is NaN or inf); check that this is the depth stream, not an empty frame")
    return clean_depth(depth)


def stored_as_counts(path: str | Path) -> bool:
    """Does the file hold integer counts (read as ``png_scale_m`` metres each: millimetres by default) rather than float metres?"""
    path = Path(path)
    try:
        if path.suffix.lower() == ".npy":
            return bool(np.issubdtype(np.load(path, mmap_mode="r", allow_pickle=False).dtype, np.integer))
        if path.suffix.lower() in (".png", ".tif", ".tiff"):
            img = _cv2().imread(str(path), _cv2().IMREAD_UNCHANGED | _cv2().IMREAD_ANYDEPTH)
            return img is not None and bool(np.issubdtype(img.dtype, np.integer))
    except (ValueError, OSError, EOFError):
        return False
    return False


def check_plausible(depth: np.ndarray, path: str | Path = "depth", plausible_m: tuple[float, float] = PLAUSIBLE_M) -> np.ndarray:
    """The depth with readings outside ``plausible_m`` set to 0; :class:`DepthError` naming ``path`` and the fix
    when no plausible reading is left (all zero, all NaN, or the wrong unit)."""
    d = np.asarray(depth, dtype=np.float32)
    finite = np.isfinite(d) & (d > 0)
    if not finite.any():
        what = "NaN" if np.isnan(d).all() else "zero, NaN or negative"
        raise DepthError(f"{path}: no depth reading (every pixel is {what}); check that this is the depth stream, not an empty frame")
    lo, hi = plausible_m
    ok = finite & (d >= lo) & (d <= hi)
    if not ok.any():
        med = float(np.median(d[finite]))
        hint = (
            " (millimetres stored as float? give metres, a 16-bit PNG or an integer .npy of mm)"
            if med > hi
            else " (a scale of 0.001 applied twice? give metres)"
        )
        raise DepthError(f"{path}: depth median {med:.4g} m is outside any sensor's range ({lo}-{hi} m){hint}")
    return np.where(ok, d, 0).astype(np.float32)


def clean_depth(depth: np.ndarray) -> np.ndarray:
    """float32 copy with NaN, inf and negative values set to 0 (no reading)."""
    d = np.asarray(depth, dtype=np.float32).copy()
    d[~np.isfinite(d) | (d < 0)] = 0.0
    return d


def working_distance(depth: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Median valid depth (m) of an image (within ``mask`` when given); 0 when nothing is valid."""
    d = np.asarray(depth)
    valid = d > 0
    if mask is not None:
        valid &= np.asarray(mask, bool)
    return float(np.median(d[valid])) if valid.any() else 0.0


def fill_holes(depth: np.ndarray) -> np.ndarray:
    """Depth with its 0-pixels inpainted (OpenCV Navier-Stokes), as GG-CNN does for sensor holes."""
    d = np.asarray(depth, dtype=np.float32)
    holes = d <= 0
    if not holes.any():
        return d.copy()
    if holes.all():
        return np.zeros_like(d)
    cv2 = _cv2()
    scale = float(np.abs(d).max())
    border = cv2.copyMakeBorder(d / scale, 1, 1, 1, 1, cv2.BORDER_DEFAULT)
    mask = cv2.copyMakeBorder(holes.astype(np.uint8), 1, 1, 1, 1, cv2.BORDER_DEFAULT)
    filled = cv2.inpaint(border, mask, 1, cv2.INPAINT_NS)[1:-1, 1:-1] * scale
    return filled.astype(np.float32)


@dataclass(frozen=True)
class Normaliser:
    """How depth becomes network input. ``minmax``: scene min..max to [-1, 1] (the paper's);
    ``mean``: minus the scene mean, clipped to +-1 m (GG-CNN's code); ``metric``: metres minus ``offset_m``;
    ``median``: metres minus the scene's median valid depth (in a carrier, the floor), divided by
    ``MEDIAN_SPAN_M`` and clipped to +-1.5: heights keep their metric scale whatever the camera distance
    and whatever else (ground, walls, an empty background) is in view, unlike ``minmax``."""

    mode: str = "minmax"
    offset_m: float = 0.0

    def __post_init__(self):
        if self.mode not in NORMALISATIONS:
            raise ValueError(f"normalisation must be one of {NORMALISATIONS}, got {self.mode!r}")

    def params(self, depth: np.ndarray) -> tuple[float, float]:
        """(shift, scale) of the scene: input = (depth - shift) * scale, from its valid pixels."""
        valid = depth[depth > 0]
        if self.mode == "metric":
            return self.offset_m, 1.0
        if valid.size == 0:
            return 0.0, 1.0
        if self.mode == "mean":
            return float(valid.mean()), 1.0
        if self.mode == "median":
            return float(np.median(valid)), 1.0 / MEDIAN_SPAN_M
        lo, hi = float(valid.min()), float(valid.max())
        span = max(hi - lo, 1e-6)
        return (lo + hi) / 2, 2.0 / span

    def apply(self, depth_filled: np.ndarray, params: tuple[float, float]) -> np.ndarray:
        """Network input (float32) of hole-filled depth with a scene's ``params``."""
        shift, scale = params
        x = (np.asarray(depth_filled, np.float32) - shift) * scale
        if self.mode == "mean":
            x = np.clip(x, -1.0, 1.0)
        elif self.mode in ("minmax", "median"):
            x = np.clip(x, -1.5, 1.5)
        return x.astype(np.float32)

    def __call__(self, depth: np.ndarray) -> np.ndarray:
        """Hole filling and normalisation of one whole scene."""
        return self.apply(fill_holes(depth), self.params(depth))


def write_depth_png(path: str | Path, depth_m: np.ndarray, png_scale_m: float = 0.001) -> Path:
    """Write depth as a 16-bit PNG of counts (millimetres by default), atomically (the dataset writer's encoding)."""
    from ..common.png import write_png
    from ..scene.dataset_writer import encode_depth_mm

    return write_png(path, encode_depth_mm(depth_m, png_scale_m))
