"""One entry point for the four exports: ``export(dataset, out, cfg)``."""

from __future__ import annotations

from pathlib import Path

from ..common.dataset_layout import SCENES_DIR, DatasetError
from .config import ExportConfig
from .reader import Dataset


def check_out(dataset: Dataset, out: str | Path) -> Path:
    """The resolved export folder; refuses a file, the dataset folder itself or a place inside its scenes."""
    out = Path(out).expanduser().resolve()
    if out.exists() and not out.is_dir():
        raise DatasetError(f"OUT {out}: is a file, not a folder; pass a new or existing export folder (e.g. {out.with_suffix('')}_export)")
    scenes = dataset.root / SCENES_DIR
    if out == dataset.root or out == scenes or scenes in out.parents:
        raise DatasetError(
            f"OUT {out}: is the dataset folder {dataset.root} (or inside its scenes); an export beside the scenes "
            f"mixes with them; pass another folder, e.g. {dataset.root.parent / (dataset.root.name + '_export')}"
        )
    return out


def check_inputs(dataset: Dataset, cfg: ExportConfig) -> None:
    """Refuse, before anything is written, an export the dataset cannot feed (COCO needs RGB)."""
    if cfg.format != "coco":
        return
    for scene in dataset.scenes(limit=1):
        if not scene.annotation.get("files", {}).get("rgb"):
            raise DatasetError(
                f"{dataset.root}: scene {scene.scene_id} has no RGB image (a labels-only dataset, e.g. --preset labels), "
                "and COCO is a format of RGB images; render RGB (rerun headless/generate.py with --preset quick or final "
                "into a new folder), or export a depth format: --format jacquard (depth, masks and grasps)"
            )


def export(dataset: Dataset, out: str | Path, cfg: ExportConfig, progress=None, strict: bool = False) -> dict:
    """Run the export ``cfg.format`` of ``dataset`` into ``out``; returns its summary.

    ``summary["skipped_objects"]`` names library objects that could not be read and were
    left out; ``strict`` refuses them before anything is written.
    """
    out = check_out(dataset, out)
    check_inputs(dataset, cfg)
    try:
        dataset.library_objects  # noqa: B018  (read the library first, so skipped objects are known before writing)
    except DatasetError:
        pass  # a missing library: the formats that need one say so themselves
    if strict and dataset.skipped_objects:
        raise DatasetError(
            f"{len(dataset.skipped_objects)} library object(s) cannot be read and --strict is set: "
            + "; ".join(message for _, message in dataset.skipped_objects)
        )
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
    summary["skipped_objects"] = [oid for oid, _ in dataset.skipped_objects]
    return summary
