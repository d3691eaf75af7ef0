"""The room head: the hand label of every positive as a target of its own, learnt beside the quality (model/)."""

import dataclasses
import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from bingrasp.common.dataset_layout import scene_dirs  # noqa: E402
from bingrasp.model.augment import room_maps  # noqa: E402
from bingrasp.model.checkpoint import load_model  # noqa: E402
from bingrasp.model.cli import main  # noqa: E402
from bingrasp.model.config import ConfigError, load_config  # noqa: E402
from bingrasp.model.data import GraspFilter, load_scene  # noqa: E402
from bingrasp.model.epochs import SELECTION_RULE, score  # noqa: E402
from bingrasp.model.fast_ggcnn import fuse  # noqa: E402
from bingrasp.model.networks import build, compute_loss  # noqa: E402
from bingrasp.model.postprocess import PostprocessConfig, decode_heads, grasps_from_maps, room_ranking  # noqa: E402
from bingrasp.model.predict import ROOM_HAND_CHECKED, ROOM_WITHOUT_WORKSPACE  # noqa: E402
from bingrasp.scene.synthetic import SyntheticConfig, make_dataset  # noqa: E402


@pytest.fixture(scope="module")
def trays(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("room") / "tray", SyntheticConfig(scenes=3, width=192, height=144, seed=3, objects=(6, 9)))


def test_each_positive_carries_its_stored_hand_label_as_its_room(trays):
    seen = set()
    for folder in scene_dirs(trays):
        plain = load_scene(folder, GraspFilter(positives="top_down"), with_mask=False)
        with_room = load_scene(folder, GraspFilter(positives="top_down", room_label="clear_of_carrier"), with_mask=False)
        clear = load_scene(folder, GraspFilter(positives="clear_of_carrier"), with_mask=False)
        assert plain.room is None
        np.testing.assert_allclose(with_room.rects, plain.rects)  # the room adds a label, it drops no positive
        is_clear = [any(np.allclose(r, c) for c in clear.rects) for r in with_room.rects]
        np.testing.assert_array_equal(with_room.room, np.asarray(is_clear, float))
        seen |= set(with_room.room.tolist())
    assert seen == {0.0, 1.0}  # these trays hold grasps of either kind
    with pytest.raises(ValueError, match="room_label"):
        GraspFilter(room_label="reachable")
    with pytest.raises(ConfigError, match="room_head"):
        load_config("quick", overrides={"room_head": "walls"})


def test_room_maps_paint_the_room_where_a_grasp_paints_and_know_nothing_elsewhere():
    rects = np.array([[20.0, 20.0, 0.0, 18.0, 8.0], [60.0, 40.0, 0.0, 18.0, 8.0], [63.0, 40.0, 0.0, 18.0, 8.0]])
    room, known = room_maps(rects, np.array([1.0, 0.0, 1.0]), (64, 96))
    assert room[20, 20] == 1 and known[20, 20] == 1  # a grasp with room
    assert room[40, 58] == 0 and known[40, 58] == 1  # one without: known to have none
    assert room[40, 62] == 1  # where two overlap, the one with room wins
    assert known[5, 80] == 0 and room[5, 80] == 0  # no grasp: not known
    assert set(np.unique(room)) <= {0.0, 1.0} and (room <= known).all()


def test_the_room_loss_counts_only_where_the_room_is_known():
    target = torch.zeros(1, 6, 24, 24)
    target[:, 5, 4:8, 4:8] = 1.0  # known there, room 0
    heads = [torch.zeros(1, 1, 24, 24) for _ in range(5)]
    _, base = compute_loss(heads, target)
    heads[4][:, :, 12:, 12:] = 3.0  # wrong far from every grasp: no loss
    assert compute_loss(heads, target)[1]["room"] == base["room"] == 0.0
    heads[4][:, :, 4:6, 4:8] = 1.0  # wrong on half the known pixels
    assert compute_loss(heads, target)[1]["room"] == pytest.approx(0.5)
    assert compute_loss(heads[:4], target[:, :4])[1].keys() == {"quality", "cos", "sin", "width"}


def test_the_room_loss_does_not_choose_the_best_epoch():
    tie = dict(val_top1=0.5, val_images=10, heldout_top1=0.5, heldout_images=10)
    grasp_better = {**tie, "val_loss": 0.40, "val_room_loss": 0.20}  # grasp heads 0.20
    room_better = {**tie, "val_loss": 0.35, "val_room_loss": 0.05}  # grasp heads 0.30, the sum lower
    assert score(grasp_better) > score(room_better)
    assert score(grasp_better) == score({**tie, "val_loss": 0.20})  # as the same grasp heads without a room head
    assert "grasp heads" in SELECTION_RULE


def test_ranking_is_by_quality_times_room_unless_switched_off():
    q = np.zeros((40, 40), np.float32)
    q[10, 10], q[30, 30], q[5, 30] = 1.0, 0.8, 0.1
    room = np.zeros((40, 40), np.float32)
    room[25:, 25:] = room[:10, 25:] = 1.0  # only the weaker grasps have room
    heads = np.stack([q, np.ones_like(q), np.zeros_like(q), np.ones_like(q), room])
    post = PostprocessConfig(quality_sigma=0.0, threshold=0.2, top_k=3)
    rects, qualities = grasps_from_maps(decode_heads(heads, 50.0, post), post)
    np.testing.assert_allclose(rects[:, :2], [[30.5, 30.5], [10.5, 10.5]])  # room first; 0.1 stays below the threshold
    np.testing.assert_allclose(qualities, [0.8, 1.0])  # each grasp keeps its quality
    alone = PostprocessConfig(quality_sigma=0.0, threshold=0.2, top_k=3, use_room=False)
    rects_alone, _ = grasps_from_maps(decode_heads(heads, 50.0, alone), alone)
    np.testing.assert_allclose(rects_alone, grasps_from_maps(decode_heads(heads[:4], 50.0, post), post)[0])
    np.testing.assert_allclose(rects_alone[:, :2], [[10.5, 10.5], [30.5, 30.5]])


@pytest.mark.parametrize("network", ["ggcnn", "ggcnn_context"])
def test_the_fused_backend_gives_the_room_head_too(network):
    torch.manual_seed(0)
    model = build(network, room_head=True).eval()
    x = torch.rand(1, 1, 72, 96) * 2 - 1
    with torch.no_grad():
        eager, fused = model(x), fuse(model)(x)
    assert len(eager) == len(fused) == 5
    for a, b in zip(eager, fused):
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("backend", ["channels_last", "torchscript", "onnx"])
def test_every_backend_gives_the_room_head(backend):
    if backend == "onnx":
        pytest.importorskip("onnx")
        pytest.importorskip("onnxruntime")
    from bingrasp.model.engine import Predictor

    torch.manual_seed(0)
    model = build("ggcnn", room_head=True).eval()
    x = np.random.default_rng(0).random((96, 96), dtype=np.float32)
    reference = Predictor(model, backend="eager", device="cpu")(x)
    assert reference.shape == (1, 5, 96, 96)
    np.testing.assert_allclose(Predictor(model, backend=backend, device="cpu")(x), reference, atol=1e-5)


TINY = ["--crop-size", "96", "--samples-per-epoch", "32", "--batch-size", "8", "--val-samples", "8", "--threads", "1", "--no-progress"]


def test_the_room_head_leaves_the_grasp_network_as_it_trains_without_one(trays, tmp_path):
    for name, room in (("plain", "none"), ("room", "clear_of_carrier")):
        assert main(["train", str(trays), "--out", str(tmp_path / name), "--epochs", "3", "--room-head", room, *TINY]) == 0
    chosen = [json.loads((tmp_path / name / "model.json").read_text())["metrics"]["epoch"] for name in ("plain", "room")]
    assert chosen[0] == chosen[1]  # the same best epoch: the room head's loss takes no part in the choice
    plain, with_room = (load_model(tmp_path / name)[0].state_dict() for name in ("plain", "room"))
    assert {key.split(".")[0] for key in set(with_room) - set(plain)} == {"room_net"}
    for key, value in plain.items():  # the room head has a network of its own
        torch.testing.assert_close(with_room[key], value, rtol=0, atol=0)


@pytest.fixture(scope="module")
def room_model(trays, tmp_path_factory):
    """A network trained one epoch with a room head, its threshold off (every peak counts)."""
    out = tmp_path_factory.mktemp("room_model") / "m"
    assert main(["train", str(trays), "--out", str(out), "--epochs", "1", "--room-head", "clear_of_carrier", *TINY]) == 0
    meta = json.loads((out / "model.json").read_text())
    meta["postprocess"]["threshold"] = -1.0
    (out / "model.json").write_text(json.dumps(meta))
    return out


def test_a_network_trained_with_a_room_head_saves_loads_and_predicts_it(trays, room_model, tmp_path):
    meta = json.loads((room_model / "model.json").read_text())
    assert meta["room_head"] == "clear_of_carrier"
    model, _ = load_model(room_model)
    assert model.room_net is not None and len(model(torch.zeros(1, 1, 96, 96))) == 5
    history = json.loads((room_model / "history.json").read_text())
    assert np.isfinite(history[-1]["val_room_loss"]) and history[-1]["val_room_loss"] < history[-1]["val_loss"]
    scene = next(iter(scene_dirs(trays)))
    args = ["predict", str(scene / "depth.npy"), "--model", str(room_model), "--no-progress", "--top-k", "8"]
    assert main([*args, "--out", str(tmp_path / "ws"), "--workspace", "0,0,192,144"]) == 0
    doc = json.loads((tmp_path / "ws" / "depth.grasps.json").read_text())
    grasps = doc["grasps"]
    assert grasps and all(0 <= g["room"] <= 1 for g in grasps)
    scores = [g["quality"] * g["room"] for g in grasps]
    assert scores == sorted(scores, reverse=True)  # inside a workspace: ranked by quality times room
    assert ROOM_WITHOUT_WORKSPACE not in doc["notes"]


def test_without_a_workspace_a_room_head_ranks_by_quality_and_says_so(trays, room_model, tmp_path):
    scene = next(iter(scene_dirs(trays)))
    assert main(["predict", str(scene / "depth.npy"), "--model", str(room_model), "--no-progress", "--out", str(tmp_path)]) == 0
    doc = json.loads((tmp_path / "depth.grasps.json").read_text())
    qualities = [g["quality"] for g in doc["grasps"]]
    assert qualities and qualities == sorted(qualities, reverse=True) and not any("room" in g for g in doc["grasps"])
    assert ROOM_WITHOUT_WORKSPACE in doc["notes"]


def test_room_ranking_needs_a_workspace_unless_told_otherwise():
    workspace = np.ones((4, 4), bool)
    post = PostprocessConfig()
    assert room_ranking(post, workspace) is post and room_ranking(post, None).use_room is False
    everywhere = PostprocessConfig(room_needs_workspace=False)
    assert room_ranking(everywhere, None) is everywhere
    alone = PostprocessConfig(use_room=False)
    assert room_ranking(alone, workspace).use_room is False
    assert room_ranking(post, workspace, hand_checked=True).use_room is False  # the hand check decides the room
    assert room_ranking(everywhere, None, hand_checked=True).use_room is False


def test_the_picking_planner_ranks_by_room_inside_its_workspace_only(room_model):
    from bingrasp.picking.ggcnn_planner import GGCNNPlanner

    q = np.zeros((40, 40), np.float32)
    q[10, 10], q[30, 30] = 1.0, 0.8
    room = np.zeros((40, 40), np.float32)
    room[25:, 25:] = 1.0  # only the weaker grasp has room
    heads = np.stack([q, np.ones_like(q), np.zeros_like(q), np.ones_like(q), room])
    planner = GGCNNPlanner(room_model, backend="eager", top_k=1, margin_m=None, flips=False)
    planner.post = dataclasses.replace(planner.post, quality_sigma=0.0)
    planner.predictor = lambda x: heads[None]  # the heads a network might give: the planner's ranking alone is tested
    depth, K = np.full((40, 40), 0.8, np.float32), np.array([[200.0, 0, 20], [0, 200.0, 20], [0, 0, 1]])
    inside = planner(depth, K, np.random.default_rng(0), np.ones((40, 40), bool))
    whole = planner(depth, K, np.random.default_rng(0), None)
    assert [(g.u, g.v) for g in inside] == [(30.5, 30.5)]  # the carrier's inside: quality times room
    assert [(g.u, g.v) for g in whole] == [(10.5, 10.5)]  # a whole image: quality alone
    planner.hand_checked = True
    checked = planner(depth, K, np.random.default_rng(0), np.ones((40, 40), bool))
    assert [(g.u, g.v) for g in checked] == [(10.5, 10.5)]  # a clearance check follows: quality alone


def test_the_clearance_planners_propose_by_quality_the_planners_alone_by_room(room_model):
    from bingrasp.picking.cli import build_planners

    planners = build_planners(["ggcnn", "ggcnn+clearance"], str(room_model), 0.025)
    assert planners["ggcnn"].pixel_planner.hand_checked is False and planners["ggcnn"].hand is None
    assert planners["ggcnn+clearance"].pixel_planner.hand_checked is True and planners["ggcnn+clearance"].hand is not None


def test_predict_with_the_hand_check_ranks_by_quality_and_says_so(trays, room_model, tmp_path):
    scene = next(iter(scene_dirs(trays)))
    args = ["predict", str(scene / "depth.npy"), "--model", str(room_model), "--no-progress", "--out", str(tmp_path)]
    assert main([*args, "--workspace", "0,0,192,144", "--intrinsics", str(scene / "annotation.json"), "--hand-check"]) == 0
    notes = json.loads((tmp_path / "depth.grasps.json").read_text())["notes"]
    assert ROOM_HAND_CHECKED in notes and ROOM_WITHOUT_WORKSPACE not in notes
