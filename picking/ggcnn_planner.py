"""The GG-CNN from model/ as a pixel planner (inference through model.predict)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..model.postprocess import grasps_from_maps, room_ranking
from .grasps import PixelGrasp
from .planners import foreground_mask


class GGCNNPlanner:
    """Ranked grasps from a trained checkpoint: ``(depth_m, K, rng) -> [PixelGrasp, ...]``.

    Peaks are looked for only on the foreground (workspace pixels at least ``margin_m``
    above the carrier floor, the same mask the baselines use; ``margin_m=None``: the whole
    workspace): a grasp centre on the bare floor cannot close on anything. ``flips`` (the
    default): the network's heads are averaged over the depth image and its mirror images
    (model/predict.py, :data:`~bingrasp.model.predict.FLIPS`); ``False``: the image alone. A room head
    ranks by quality times room inside the workspace, unless ``hand_checked`` (a clearance check of the
    hand's room follows, picking ``+clearance``): then by quality alone. On 60
    fresh rounds (seed 100) and three training seeds the average raised the network alone's success
    by 1 to 9 points on pile scenes (cleared 1 to 15) and by 2 to 7 on packed ones (cleared 5 to 8).
    """

    name = "ggcnn"

    def __init__(
        self,
        checkpoint: str | Path,
        backend: str = "channels_last",
        top_k: int = 10,
        threshold: float | None = None,
        margin_m: float | None = 0.01,
        flips: bool = True,
        hand_checked: bool = False,
    ):
        from ..model.checkpoint import load_model
        from ..model.engine import Predictor
        from ..model.postprocess import PostprocessConfig

        model, self.meta = load_model(checkpoint)
        saved = {k: v for k, v in self.meta.get("postprocess", {}).items() if k in {f.name for f in dataclasses.fields(PostprocessConfig)}}
        # closed loop: always execute the best peak, however low, even below 0 (None; the evaluation keeps the trained
        # threshold); a finite floor keeps masked-out pixels (-inf) from ever being peaks
        floor = -float(np.finfo(np.float32).max) if threshold is None else threshold
        self.post = PostprocessConfig(**{**saved, "top_k": top_k, "threshold": floor})
        self.predictor = Predictor(model, backend=backend, device="cpu", input_scale=self.meta.get("input_scale", 1.0))
        self.margin_m = margin_m
        self.flips = flips
        self.hand_checked = hand_checked

    def __call__(self, depth: np.ndarray, K: np.ndarray, rng: np.random.Generator, workspace: np.ndarray | None = None) -> list:
        from ..model.predict import FLIPS, predict_depth

        post = room_ranking(self.post, workspace, self.hand_checked)  # the room ranks only inside the carrier, unchecked
        _, maps, _ = predict_depth(self.predictor, depth, self.meta, post, flips=FLIPS if self.flips else ((),))
        mask = workspace
        if self.margin_m is not None:
            fg = foreground_mask(depth, self.margin_m, workspace)
            if fg.any():
                mask = fg
        rects, _ = grasps_from_maps(maps, post, mask=mask)
        out = []
        for rank, r in enumerate(np.asarray(rects).reshape(-1, 5)):
            cu, cv, angle, width_px, _ = (float(v) for v in r)
            out.append(PixelGrasp(cu, cv, angle, width_px, quality=1.0 / (1 + rank)))
        return out
