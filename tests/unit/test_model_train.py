"""Training, evaluation, prediction and export from the command line on a generated dataset (model/)."""

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from bingrasp.model.cli import main  # noqa: E402
from bingrasp.model.config import ConfigError, load_config  # noqa: E402
from bingrasp.scene.synthetic import make_dataset, top_down_plane  # noqa: E402

TINY = [
    "--crop-size",
    "96",
    "--samples-per-epoch",
    "64",
    "--positive-weight",
    "5",
    "--batch-size",
    "8",
    "--val-samples",
    "16",
    "--lr",
    "3e-3",
    "--heldout-fraction",
    "0.2",
    "--val-fraction",
    "0.25",
    "--no-progress",
    "--threads",
    "2",
]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    cfg = top_down_plane(scenes=8, width=192, height=144, focal_px=240.0, camera_distance_m=(0.5, 0.5), objects=(3, 5), seed=2)
    return make_dataset(tmp_path_factory.mktemp("train") / "ds", cfg)


@pytest.fixture(scope="module")
def trained(dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("model") / "m"
    assert main(["train", str(dataset), "--out", str(out), "--epochs", "5", *TINY]) == 0
    return out


def test_training_lowers_the_loss_and_writes_its_outputs(trained, dataset):
    for name in ("model.pt", "model.json", "config.json", "split.json", "history.json", "curves.png", "checkpoints/last.pt"):
        assert (trained / name).is_file(), name
    history = json.loads((trained / "history.json").read_text())
    assert len(history) == 5
    assert history[-1]["val_loss"] < history[0]["val_loss"]
    assert history[-1]["train_loss"] < history[0]["train_loss"]
    # against the untrained network on the same fixed validation crops
    from bingrasp.model.checkpoint import load_model
    from bingrasp.model.train import Trainer

    saved = json.loads((trained / "config.json").read_text())["train"]
    cfg = load_config("default", None, saved)
    t = Trainer(dataset, trained, cfg, progress=False)
    from bingrasp.common.seeding import derive_rng
    from bingrasp.model.train import _batch

    samples = t._samples(derive_rng(cfg.seed, "val"), 16, t.split["val_scenes"], t.eval_cache, augment=False)
    batches = [_batch(samples[i : i + 8]) for i in range(0, 16, 8)]
    untrained = t._val_losses(batches)["val_loss"]
    t.model.load_state_dict(load_model(trained)[0].state_dict())
    assert t._val_losses(batches)["val_loss"] < 0.9 * untrained
    meta = json.loads((trained / "model.json").read_text())
    assert meta["network"] == "ggcnn" and meta["normalisation"]["mode"] == "minmax" and 0.05 < meta["postprocess"]["jaw_ratio"] < 2
    split = json.loads((trained / "split.json").read_text())
    assert split["heldout_objects"] and set(split["heldout_objects"]).isdisjoint(split["train_objects"])


def test_rerun_skips_and_resume_continues(trained, dataset, capsys):
    assert main(["train", str(dataset), "--out", str(trained), "--epochs", "5", *TINY]) == 0
    assert "already trained" in capsys.readouterr().out
    assert len(json.loads((trained / "history.json").read_text())) == 5
    # a changed experiment setting is refused
    assert main(["train", str(dataset), "--out", str(trained), "--epochs", "5", *TINY[:-2], "--threads", "2", "--rotation-deg", "10"]) == 2
    assert "rotation_deg" in capsys.readouterr().err


def test_resume_after_more_epochs(dataset, tmp_path):
    out = tmp_path / "r"
    assert main(["train", str(dataset), "--out", str(out), "--epochs", "1", *TINY]) == 0
    first = torch.load(out / "checkpoints" / "last.pt", weights_only=True)["epoch"]
    assert main(["train", str(dataset), "--out", str(out), "--epochs", "2", "--resume", *TINY]) == 0
    history = json.loads((out / "history.json").read_text())
    assert first == 0 and [h["epoch"] for h in history] == [0, 1]


def test_evaluate_writes_table_and_overlays(trained, dataset, capsys):
    out = trained / "eval"
    assert (
        main(["evaluate", str(trained), str(dataset), "--split", "all", "--out", str(out), "--no-progress", "--compare-backend", "bf16"])
        == 0
    )
    text = capsys.readouterr().out
    assert "image-wise" in text and "object-wise" in text and "difference" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["image_wise"]["images"] == 8
    rows = (out / "per_image.csv").read_text().splitlines()
    assert rows[0].startswith("kind,key,scene_id") and len(rows) > 8
    assert len(list((out / "overlays").glob("*.png"))) == 8
    top1 = summary["image_wise"]["top1"]
    assert 0.0 <= top1 <= 1.0


def test_predict_on_png_and_npy_with_intrinsics(trained, dataset, tmp_path, capsys):
    scene = dataset / "scenes" / "scene_000000"
    out = tmp_path / "pred"
    args = [
        "predict",
        str(scene / "depth_mm.png"),
        str(scene / "depth.npy"),
        "--model",
        str(trained),
        "--out",
        str(out),
        "--intrinsics",
        str(scene / "annotation.json"),
        "--top-k",
        "3",
        "--no-progress",
    ]
    assert main(args) == 0
    for stem in ("depth_mm", "depth"):
        doc = json.loads((out / f"{stem}.grasps.json").read_text())
        assert (out / f"{stem}.overlay.png").is_file()
        assert len(doc["grasps"]) <= 3
        for g in doc["grasps"]:
            assert -np.pi / 2 < g["angle_rad"] <= np.pi / 2 and g["width_px"] > 0
            if "T_cam_grasp" in g:
                T = np.array(g["T_cam_grasp"])
                assert np.allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-9) and np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
                assert 0.3 < g["surface_depth_m"] < 0.6
    assert main(["predict", str(tmp_path / "missing.png"), "--model", str(trained), "--out", str(out), "--no-progress"]) == 1


def test_export_formats(trained):
    pytest.importorskip("onnx")
    assert main(["export", str(trained), "--format", "both"]) == 0
    ts = torch.jit.load(str(trained / "model.torchscript.pt"))
    import onnxruntime as ort

    from bingrasp.model.checkpoint import load_model

    model, _ = load_model(trained)
    x = torch.rand(1, 1, 300, 300)
    with torch.no_grad():
        ref = torch.cat(model(x), 1).numpy()
        got_ts = torch.cat(ts(x), 1).numpy()
    got_onnx = np.concatenate(ort.InferenceSession(str(trained / "model.onnx")).run(None, {"depth": x.numpy()}), 1)
    assert np.abs(got_ts - ref).max() < 1e-4 and np.abs(got_onnx - ref).max() < 1e-4


def test_config_errors_name_the_key(tmp_path):
    with pytest.raises(ConfigError, match="crop_size"):
        load_config("default", None, {"crop_size": 100})
    bad = tmp_path / "c.toml"
    bad.write_text("[train]\nepochz = 3\n")
    with pytest.raises(ConfigError, match="epochz"):
        load_config("default", bad)
    good = tmp_path / "g.toml"
    good.write_text("[train]\nepochs = 3\nnetwork = 'ggcnn2'\nobjects = ['a', 'b']\n")
    cfg = load_config("quick", good, {"epochs": "4"})
    assert (
        cfg.epochs == 4
        and cfg.network == "ggcnn2"
        and cfg.objects == ("a", "b")
        and cfg.samples_per_epoch == 640
        and cfg.positives == "top_down"
    )
    with pytest.raises(ConfigError, match="network"):
        load_config("default", None, {"network": "resnet"})


def test_learning_rate_warms_up_then_follows_the_schedule():
    from bingrasp.model.train import lr_factor

    warm = [lr_factor(s, 480, 50, "cosine") for s in range(50)]
    assert warm[0] == pytest.approx(1 / 50) and warm[-1] == pytest.approx(1.0) and all(np.diff(warm) > 0)
    cos = [lr_factor(s, 480, 50, "cosine") for s in range(50, 480)]
    assert cos[0] == pytest.approx(1.0) and all(np.diff(cos) <= 0) and lr_factor(480, 480, 50, "cosine") == pytest.approx(0.05)
    assert lr_factor(265, 480, 50, "cosine") == pytest.approx(0.525)  # half way down: (1 + 0.05) / 2
    assert lr_factor(10, 480, 0, "constant") == 1.0 and lr_factor(10, 480, 20, "constant") == pytest.approx(11 / 20)


def test_a_dead_network_is_named(dataset, tmp_path):
    from bingrasp.model.train import DEAD_SPREAD, Trainer, _batch

    trainer = Trainer(dataset, tmp_path / "m", load_config("quick", overrides={"crop_size": 48, "val_samples": 4}), progress=False)
    val = [_batch(trainer._samples(np.random.default_rng(0), 4, trainer.split["val_scenes"], trainer.eval_cache, augment=False))]
    assert trainer._quality_spread(val) > DEAD_SPREAD  # a fresh network answers differently per pixel
    with torch.no_grad():
        for name, p in trainer.model.named_parameters():
            if name.endswith("weight"):
                p.zero_()  # every unit silent: the heads give their biases everywhere
    assert trainer._quality_spread(val) < DEAD_SPREAD


def test_scene_crops_make_an_epoch_a_pass_over_the_dataset(dataset, tmp_path, capsys):
    from bingrasp.model.epochs import SELECTION_RULE, epoch_order
    from bingrasp.model.train import Trainer

    cfg = load_config("scaled", overrides={"crop_size": 48, "val_samples": 4, "scene_crops": 3, "batch_size": 2, "epochs": 1, "threads": 2})
    trainer = Trainer(dataset, tmp_path / "m", cfg, progress=False)
    train_ids = trainer.split["train_scenes"]
    assert trainer.steps_per_epoch == 3 * len(train_ids) // 2
    order = epoch_order(train_ids, 3, trainer.train_cache.capacity, np.random.default_rng(0))
    assert sorted(order) == sorted(train_ids * 3) and order != sorted(order)  # every scene three times, shuffled
    seen = []
    trainer.train_cache.get = lambda sid, get=trainer.train_cache.get: seen.append(sid) or get(sid)
    trainer._samples(np.random.default_rng(1), 4, train_ids, trainer.train_cache, True, order=iter(order))
    assert seen == order[:4]  # taken in turn, not drawn
    del trainer.train_cache.get  # the class's own again
    order = epoch_order(train_ids, 3, 3, np.random.default_rng(2))  # more scenes than the cache holds: windows of 3 scenes
    assert sorted(order) == sorted(train_ids * 3)
    windows = [order[i : i + 9] for i in range(0, len(order), 9)]
    assert all(len(set(w)) == len(w) // 3 for w in windows) and len({frozenset(w) for w in windows}) == len(windows)
    assert any(w != sorted(w) for w in windows)  # shuffled inside a window
    trainer.run()
    meta = json.loads((tmp_path / "m" / "model.json").read_text())
    assert meta["selection"]["rule"] == SELECTION_RULE
    assert meta["selection"]["images"] == meta["metrics"]["val_images"] + meta["metrics"]["heldout_images"] > 0
    assert "the best epoch is chosen on" in capsys.readouterr().out  # 8 scenes: too few images, said


def test_a_run_written_before_a_new_option_resumes(dataset, tmp_path):
    out = tmp_path / "old"
    assert main(["train", str(dataset), "--out", str(out), "--epochs", "1", *TINY]) == 0
    doc = json.loads((out / "config.json").read_text())
    del doc["train"]["scene_crops"]  # as a model folder of an earlier version holds it
    (out / "config.json").write_text(json.dumps(doc))
    assert main(["train", str(dataset), "--out", str(out), "--epochs", "2", "--resume", *TINY]) == 0
    assert [h["epoch"] for h in json.loads((out / "history.json").read_text())] == [0, 1]


def test_the_weights_moving_average_is_what_is_validated_and_saved(dataset, tmp_path):
    out = tmp_path / "ema"
    assert main(["train", str(dataset), "--out", str(out), "--epochs", "1", "--ema-decay", "0.9", *TINY]) == 0
    state = torch.load(out / "checkpoints" / "last.pt", weights_only=True)
    saved = torch.load(out / "model.pt", weights_only=True)
    averaged = {k.removeprefix("module."): v for k, v in state["averaged"].items() if k.startswith("module.")}
    assert int(state["averaged"]["n_averaged"]) == 64 // 8  # updated after every optimiser step of the epoch
    assert saved.keys() == averaged.keys() == state["model"].keys()
    assert all(torch.equal(saved[k], averaged[k]) for k in saved)  # the one epoch is the best: its average is saved
    assert any(not torch.equal(saved[k], state["model"][k]) for k in saved)  # ... not the weights as trained
    # resuming carries the average on
    assert main(["train", str(dataset), "--out", str(out), "--epochs", "2", "--resume", "--ema-decay", "0.9", *TINY]) == 0
    assert int(torch.load(out / "checkpoints" / "last.pt", weights_only=True)["averaged"]["n_averaged"]) == 2 * 64 // 8
