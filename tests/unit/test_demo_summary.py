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


def test_presets_set_the_scale_and_flags_win(tmp_path):
    import argparse

    def args(**given):
        base = dict(preset="quick", procedural=None, scenes=None, picking_rounds=None, workers=2, seed=0)
        return demo.resolve_preset(argparse.Namespace(**{**base, **given}))

    paper = args(preset="paper")
    assert (paper.procedural + len(demo.QUICK_BUILTINS), paper.scenes, paper.train_preset) == (9, 525, "scaled")
    assert args(preset="paper", scenes=40).scenes == 40 and args().scenes == 72 and args().train_preset == "quick"
    ns = args(preset="paper", render_preset="preview", real_depth=None)
    stages = {s.name: s.argv for s in demo.build_stages(tmp_path, ns)}
    train = stages["train"]
    assert train[train.index("--preset") + 1] == "scaled"
    assert stages["render scenes"][stages["render scenes"].index("--scenes") + 1] == "525"
    assert "procedural:3@0" in stages["simulate"]
    assert stages["picking"][stages["picking"].index("--workers") + 1] == "2"  # the rounds shared by the demo's workers
    from bingrasp.model.config import PRESETS

    assert all(p.train_preset in PRESETS for p in demo.PRESETS.values())


def test_a_stage_failed_in_part_lets_the_next_go_on(tmp_path, monkeypatch, capsys):
    stages = [
        demo.Stage("render scenes", ["render"], usable=lambda: True),  # e.g. 524 of 525 scenes written
        demo.Stage("train", ["train"], needs=("render scenes",)),
        demo.Stage("broken", ["broken"], usable=lambda: False),
        demo.Stage("after broken", ["after"], needs=("broken",)),
    ]
    ran = []
    monkeypatch.setattr(demo, "build_stages", lambda out, args: stages)
    monkeypatch.setattr(demo, "run_stage", lambda st: (ran.append(st.name) or st.name == "train", 1.0))
    assert demo.main(["--out", str(tmp_path / "o"), "--real-depth", str(tmp_path)]) == 1  # not all ok: said by the exit status
    assert ran == ["render scenes", "train", "broken"]
    out = capsys.readouterr().out
    assert "render scenes: failed in part" in out and "PARTIAL" in out
    assert "skipped (needs broken)" in out and "FAILED" in out


def test_a_run_without_real_depth_images_says_so_and_succeeds(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(demo, "build_stages", lambda out, args: [demo.Stage("train", ["train"])])
    monkeypatch.setattr(demo, "run_stage", lambda st: (True, 1.0))
    monkeypatch.setattr(demo, "DEFAULT_REAL_DEPTH", tmp_path / "absent")  # a checkout without ../shared/realdepth
    assert demo.main(["--out", str(tmp_path / "o")]) == 0  # the optional stage without its input fails nothing
    assert "not run (no real depth images: pass --real-depth DIR)" in capsys.readouterr().out
    monkeypatch.setattr(demo, "run_stage", lambda st: (False, 1.0))
    assert demo.main(["--out", str(tmp_path / "o2")]) == 1


def test_real_depth_runs_as_it_comes_and_with_the_hand_check(tmp_path):
    import argparse

    ns = demo.resolve_preset(
        argparse.Namespace(
            preset="quick",
            procedural=None,
            scenes=None,
            picking_rounds=None,
            workers=2,
            seed=0,
            render_preset="preview",
            real_depth=tmp_path,
        )
    )
    stages = {s.name: s for s in demo.build_stages(tmp_path, ns)}
    plain, hand = stages["real depth"].argv, stages[demo.HAND_STAGE].argv
    assert "--hand-check" in hand and "--hand-check" not in plain
    assert plain[plain.index("--json") + 1] != hand[hand.index("--json") + 1]  # neither overwrites the other
    assert stages[demo.HAND_STAGE].needs == ("train",)
    counts = {"object": 9, "border": 1, "edge": 0, "background": 0}
    for folder, top1 in ((tmp_path / "realdepth", counts), (tmp_path / "realdepth" / "hand_check", {**counts, "object": 10, "border": 0})):
        folder.mkdir(parents=True, exist_ok=True)
        doc = {"images_dir": "real", "images": 10, "top_k": 5, "top1": top1, "topk": {"object": 20 + top1["object"]}}
        (folder / "summary.json").write_text(json.dumps(doc))
    assert demo.figures(tmp_path) == [
        "real depth (real): top-1 grasp on the object in 9 of 10 images (border 1, depth edge 0, other background 0); top-5 on the object 29 of 50",
        "real depth (real, hand check): top-1 grasp on the object in 10 of 10 images (border 0, depth edge 0, other background 0); "
        "top-5 on the object 30 of 50",
    ]
