"""The SQLite scene index: schema, idempotent add_scene, rebuild from annotations."""

import copy
import json
import math

import numpy as np
import pytest

from bingrasp.common import dataset_index
from bingrasp.scene.synthetic import SyntheticConfig, make_dataset


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("idx") / "ds", SyntheticConfig(scenes=3, width=96, height=72, seed=3))


def _annotation(dataset, k=0):
    return json.loads((dataset / "scenes" / f"scene_{k:06d}" / "annotation.json").read_text())


def _counts(conn, scene_id):
    return {t: conn.execute(f"SELECT count(*) FROM {t} WHERE scene_id = ?", (scene_id,)).fetchone()[0] for t in dataset_index.TABLES}


def test_add_scene_is_idempotent_and_replaces(dataset, tmp_path):
    ann = _annotation(dataset)
    conn = dataset_index.open_index(tmp_path / "index.sqlite")
    dataset_index.add_scene(conn, ann)
    first = _counts(conn, ann["scene_id"])
    dataset_index.add_scene(conn, ann)
    assert _counts(conn, ann["scene_id"]) == first
    assert first["grasps"] == len(ann["grasps"]) and first["instances"] == len(ann["instances"])
    assert first["lights"] == len(ann["lights"]) and first["carriers"] == 1 and first["cameras"] == 1
    fewer = copy.deepcopy(ann)
    fewer["grasps"] = fewer["grasps"][:2]
    dataset_index.add_scene(conn, fewer)
    assert _counts(conn, ann["scene_id"])["grasps"] == 2
    conn.close()


def test_rows_hold_the_annotation_values(dataset, tmp_path):
    ann = _annotation(dataset)
    conn = dataset_index.open_index(tmp_path / "index.sqlite")
    dataset_index.add_scene(conn, ann)
    n_reach = conn.execute("SELECT n_reachable FROM scenes").fetchone()[0]
    assert n_reach == sum(g["reachable"] for g in ann["grasps"])
    reasons = [r[0] for r in conn.execute("SELECT reason FROM grasps ORDER BY grasp_index")]
    assert reasons == [g["reason"] for g in ann["grasps"]]
    light = conn.execute("SELECT power_w, color_r, color_g, color_b FROM lights WHERE light_index = 0").fetchone()
    assert light[0] == pytest.approx(ann["lights"][0]["power_w"]) and list(light[1:]) == pytest.approx(ann["lights"][0]["color"])
    kind = conn.execute("SELECT kind, size_x_m FROM carriers").fetchone()
    assert kind[0] == ann["carrier"]["kind"] and kind[1] == pytest.approx(ann["carrier"]["inner_size_m"][0])
    owners = sorted(r[0] for r in conn.execute("SELECT owner FROM materials"))
    assert owners == ["carrier", "packaging"]
    conn.close()


def test_unreachable_grasp_without_reason_is_unknown(dataset, tmp_path):
    ann = copy.deepcopy(_annotation(dataset))
    ann["grasps"][0].update(reachable=False, reason=None)
    conn = dataset_index.open_index(tmp_path / "index.sqlite")
    dataset_index.add_scene(conn, ann)
    assert conn.execute("SELECT reason FROM grasps WHERE grasp_index = 0").fetchone()[0] == "unknown"
    conn.close()


def test_camera_angles_known_answers():
    down = np.diag([1.0, -1.0, -1.0, 1.0])
    down[:3, 3] = (0, 0, 1.0)
    a = dataset_index.camera_angles(down.tolist())
    assert a["tilt_rad"] == pytest.approx(0.0, abs=1e-12) and a["distance_m"] == pytest.approx(1.0)
    from bingrasp.scene.synthetic_compose import look_at

    eye = np.array([0.5 * math.cos(1.0), 0.5 * math.sin(1.0), 0.5 * math.sqrt(3)])  # 30 deg off vertical at azimuth 1 rad
    a = dataset_index.camera_angles(look_at(eye, [0, 0, 0], 1.0).tolist())
    assert math.degrees(a["tilt_rad"]) == pytest.approx(30.0)
    assert a["azimuth_rad"] == pytest.approx(1.0) and a["distance_m"] == pytest.approx(1.0)


def test_rebuild_index_skips_bad_annotation(dataset, tmp_path):
    import shutil

    copy_dir = tmp_path / "ds"
    shutil.copytree(dataset, copy_dir)
    (copy_dir / "scenes" / "scene_000001" / "annotation.json").write_text("{not json")
    summary = dataset_index.rebuild_index(copy_dir)
    assert summary["scenes"] == 2
    assert len(summary["skipped"]) == 1 and "scene_000001" in summary["skipped"][0][0]
    conn = dataset_index.open_index(copy_dir / "index.sqlite")
    ids = [r[0] for r in conn.execute("SELECT scene_id FROM scenes ORDER BY scene_id")]
    conn.close()
    assert ids == ["scene_000000", "scene_000002"]
    assert not list(copy_dir.glob(".index.sqlite.*"))


def test_other_schema_version_is_refused(tmp_path):
    conn = dataset_index.open_index(tmp_path / "i.sqlite")
    conn.execute("PRAGMA user_version = 99")
    conn.commit()
    conn.close()
    with pytest.raises(dataset_index.DatasetIndexError, match="rebuild"):
        dataset_index.open_index(tmp_path / "i.sqlite")


def test_not_sqlite_is_refused(tmp_path):
    (tmp_path / "i.sqlite").write_text("hello, not a database" * 100)
    with pytest.raises(dataset_index.DatasetIndexError, match="not an SQLite"):
        dataset_index.open_index(tmp_path / "i.sqlite")


def test_fill_columns_hold_the_fill_block_or_null(dataset, tmp_path):
    ann = _annotation(dataset)
    conn = dataset_index.open_index(tmp_path / "index.sqlite")
    dataset_index.add_scene(conn, ann)
    row = conn.execute(
        "SELECT fill_volume_fraction, fill_height_fraction, fill_packaging_volume_fraction, fill_target_volume_fraction FROM scenes"
    ).fetchone()
    f = ann["fill"]
    assert list(row[:3]) == pytest.approx([f["volume_fraction"], f["height_fraction"], f["packaging_volume_fraction"]])
    assert row[3] is None  # the synthetic maker draws no target
    older = copy.deepcopy(ann)
    del older["fill"]
    older["scene_id"] = "scene_older"
    dataset_index.add_scene(conn, older)
    row = conn.execute("SELECT fill_volume_fraction, fill_height_fraction FROM scenes WHERE scene_id = 'scene_older'").fetchone()
    assert tuple(row) == (None, None)
    conn.close()


def test_an_index_of_another_version_is_rebuilt_by_the_store(dataset, tmp_path):
    import shutil

    from bingrasp.scene.dataset_writer import DatasetStore

    copy_dir = tmp_path / "ds"
    shutil.copytree(dataset, copy_dir)
    conn = dataset_index.open_index(copy_dir / "index.sqlite")
    conn.execute("PRAGMA user_version = 1")
    conn.commit()
    conn.close()
    with pytest.raises(dataset_index.IndexVersionError):
        dataset_index.open_index(copy_dir / "index.sqlite")
    assert DatasetStore(copy_dir).sync_index() == 0  # rebuilt: every scene is in it again
    conn = dataset_index.open_index(copy_dir / "index.sqlite")
    assert conn.execute("PRAGMA user_version").fetchone()[0] == dataset_index.SCHEMA_VERSION
    assert conn.execute("SELECT count(*) FROM scenes WHERE fill_volume_fraction IS NOT NULL").fetchone()[0] == 3
    conn.close()
