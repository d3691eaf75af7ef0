"""Scenes written by the real generator (headless/generate.py with bpy) read back by both readers.

model/data.py (training) and dataset/reader.py (exports, reports) must read what the Blender
generator writes, not only what the numpy synthetic maker writes.
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("bpy")
pytest.importorskip("cv2")

from bingrasp.dataset.reader import Dataset  # noqa: E402
from bingrasp.model.data import GraspFilter, list_scenes, load_scene  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    out = tmp_path_factory.mktemp("generated") / "ds"
    proc = subprocess.run(
        [
            sys.executable,
            str(REPO / "headless" / "generate.py"),
            "--out",
            str(out),
            "--scenes",
            "2",
            "--preset",
            "labels",
            "--no-progress",
            "--seed",
            "3",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    return out


def test_model_reader_reads_the_generators_scenes(generated):
    infos = list_scenes(generated)
    assert len(infos) == 2
    for info in infos:
        scene = load_scene(generated / "scenes" / info.scene_id, GraspFilter())
        h, w = scene.depth.shape
        assert scene.depth.dtype == np.float32 and np.isfinite(scene.depth).all() and (scene.depth > 0).mean() > 0.9
        assert scene.K[0, 0] > 0 and scene.instance_mask.shape == (h, w)
        assert scene.rects.shape[1] == 5 and len(scene.rects) == len(scene.targets)
        inside = (scene.rects[:, 0] >= 0) & (scene.rects[:, 0] < w) & (scene.rects[:, 1] >= 0) & (scene.rects[:, 1] < h)
        assert inside.all()  # only in-view grasps become training rectangles


def test_dataset_reader_reads_the_generators_scenes(generated):
    dataset = Dataset(generated)
    scenes = list(dataset.scenes())
    assert len(scenes) == 2 and dataset.errors == []
    for scene in scenes:
        depth, mask = scene.depth(), scene.instance_mask()
        assert depth.shape == mask.shape == (scene.height, scene.width)
        ids = {int(i["instance_id"]) for i in scene.instances()}
        assert set(np.unique(mask).tolist()) - {0} <= ids  # every masked pixel belongs to an annotated instance
        assert scene.instances("object")


def test_the_annotator_decides_the_executable_label_and_training_reads_it(generated):
    """The label is written once by the annotator (scene/labels.py) and equals the check on the stored depth."""
    import json

    from bingrasp.common.dataset_layout import load_depth
    from bingrasp.scene import labels

    checked = 0
    for folder in sorted((generated / "scenes").iterdir()):
        doc = json.loads((folder / "annotation.json").read_text())
        assert doc["labels"]["executable"] == labels.rule()
        depth, K = load_depth(folder, doc), np.asarray(doc["camera"]["K"])
        for g in doc["grasps"]:
            assert isinstance(g["executable"], bool)
            assert g["executable"] == labels.grasp_is_executable(g, depth, K)
            checked += 1
        stored = load_scene(folder, GraspFilter(positives="executable"))
        assert GraspFilter(positives="executable").stored_executable(doc)
        recomputed = load_scene(folder, GraspFilter(positives="executable", exec_depth_m=0.025 + 1e-12))  # another rule: checked again
        assert not GraspFilter(positives="executable", exec_depth_m=0.025 + 1e-12).stored_executable(doc)
        np.testing.assert_array_equal(stored.rects, recomputed.rects)
    assert checked > 0
