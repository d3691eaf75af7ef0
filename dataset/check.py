"""``check``: validate every annotation against its schema and its files against the camera."""

from __future__ import annotations

from ..common.dataset_layout import DatasetError
from ..common.schemas import SchemaError, validate
from .reader import Dataset


def check_dataset(dataset: Dataset, progress=None) -> list[tuple[str, str]]:
    """(scene_id, problem) for every scene that breaks the schema or whose files do not load."""
    problems = []
    scenes = list(dataset.scenes())
    for scene in progress(scenes) if progress else scenes:
        try:
            validate(scene.annotation, "scene_annotation", str(scene.dir / "annotation.json"))
            masks = scene.instance_mask()
            scene.depth()
            known = {int(i["instance_id"]) for i in scene.instances()} | {0}
            unknown = sorted(set(int(v) for v in set(masks.ravel().tolist())) - known)
            if unknown:
                problems.append((scene.scene_id, f"instance mask holds ids {unknown[:5]} that the annotation does not list"))
        except (SchemaError, DatasetError) as err:
            problems.append((scene.scene_id, str(err)))
    return list(dataset.errors) + problems
