"""The GG-CNN pixel planner (picking/ggcnn_planner.py) with an untrained network: where its peaks may lie."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from bingrasp.model.checkpoint import save_model  # noqa: E402
from bingrasp.model.networks import build  # noqa: E402
from bingrasp.picking.ggcnn_planner import GGCNNPlanner  # noqa: E402

K = np.array([[200.0, 0, 48], [0, 200.0, 36], [0, 0, 1]])


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    torch.manual_seed(0)
    folder = tmp_path_factory.mktemp("ggcnn")
    save_model(
        folder,
        build("ggcnn"),
        {"network": "ggcnn", "normalisation": {"mode": "median"}, "width_scale_px": 150.0, "postprocess": {"min_distance": 3}},
    )
    return folder


def test_peaks_lie_on_the_foreground_only(checkpoint):
    depth = np.full((72, 96), 0.9, np.float32)
    depth[30:42, 60:74] = 0.86  # one 4 cm high object on the floor
    planner = GGCNNPlanner(checkpoint, backend="eager")
    grasps = planner(depth, K, np.random.default_rng(0), np.ones_like(depth, bool))
    assert grasps, "an object in view must get proposals"
    for g in grasps:
        assert 60 <= g.u < 74 and 30 <= g.v < 42
    assert [g.quality for g in grasps] == sorted((g.quality for g in grasps), reverse=True)


def test_empty_floor_falls_back_to_the_workspace(checkpoint):
    depth = np.full((72, 96), 0.9, np.float32)
    workspace = np.zeros_like(depth, bool)
    workspace[10:60, 20:80] = True
    grasps = GGCNNPlanner(checkpoint, backend="eager")(depth, K, np.random.default_rng(0), workspace)
    assert grasps and all(20 <= g.u < 80 and 10 <= g.v < 60 for g in grasps)
