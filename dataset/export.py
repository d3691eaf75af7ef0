"""One entry point for the four exports: ``export(dataset, out, cfg)``."""

from __future__ import annotations

from pathlib import Path

from .config import ExportConfig
from .reader import Dataset


def export(dataset: Dataset, out: str | Path, cfg: ExportConfig, progress=None) -> dict:
    """Run the export ``cfg.format`` of ``dataset`` into ``out``; returns its summary."""
    if cfg.format == "coco":
        from .export_coco import export_coco as run
    elif cfg.format == "bop":
        from .export_bop import export_bop as run
    elif cfg.format == "jacquard":
        from .export_grasps import export_jacquard as run
    else:
        from .export_grasps import export_cornell as run
    summary = run(dataset, out, cfg, progress)
    summary["errors"] = list(dataset.errors) + summary.get("errors", [])
    return summary
