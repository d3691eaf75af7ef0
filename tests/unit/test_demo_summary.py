"""The demo's closing summary reads each stage's outputs."""

import json
import sqlite3

from bingrasp import demo


def test_figures_and_highlights(tmp_path):
    (tmp_path / "library").mkdir()
    (tmp_path / "library" / "index.json").write_text(
        json.dumps({"objects": [{"num_grasps": 10, "mean_quality": 0.5}, {"num_grasps": 30, "mean_quality": 0.7}]})
    )
    (tmp_path / "dataset").mkdir()
    with sqlite3.connect(tmp_path / "dataset" / "index.sqlite") as conn:
        conn.execute("create table scenes (scene_id text)")
        conn.execute("create table grasps (reachable integer)")
        conn.executemany("insert into scenes values (?)", [("a",), ("b",)])
        conn.executemany("insert into grasps values (?)", [(1,), (0,), (1,)])
    (tmp_path / "model" / "evaluation").mkdir(parents=True)
    (tmp_path / "model" / "evaluation" / "summary.json").write_text(
        json.dumps(
            {
                "heldout_objects": ["sphere"],
                "image_wise": {"top1": 0.5, "top5": 1.0, "images": 4},
                "object_wise": {"top1": 0.25, "top5": 0.5, "images": 8},
            }
        )
    )
    (tmp_path / "picking").mkdir()
    (tmp_path / "picking" / "results.md").write_text(
        "# t\n\n| planner | mode |\n|---|---|\n| ggcnn | pile |\n\n## What happened to the attempts\n\n| ggcnn | pile | 3 |\n"
    )
    (tmp_path / "picking" / "attempts.png").write_bytes(b"png")
    lines = demo.figures(tmp_path)
    assert lines[0] == "grasp library: 2 objects, 40 grasps, mean quality 0.60"
    assert lines[1] == "dataset: 2 scenes, 3 grasps checked, 2 reachable"
    assert (
        lines[2]
        == "GG-CNN IoU accuracy: validation scenes: top-1 50 %, top-5 100 % of 4 images; held-out objects sphere: top-1 25 %, top-5 50 % of 8 images"
    )
    assert "  | ggcnn | pile |" in lines
    assert "  | ggcnn | pile | 3 |" not in lines  # the outcome counts stay in results.md
    assert demo.highlights(tmp_path) == [tmp_path / "picking" / "attempts.png", tmp_path / "picking" / "results.md"]
