"""The GG-CNN from model/ as a pixel planner (inference through model.predict)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..model.postprocess import grasps_from_maps
from .grasps import PixelGrasp


class GGCNNPlanner:
    """Ranked grasps from a trained checkpoint: ``(depth_m, K, rng) -> [PixelGrasp, ...]``."""

    name = "ggcnn"

    def __init__(self, checkpoint: str | Path, backend: str = "channels_last", top_k: int = 5, threshold: float = 0.0):
        from ..model.checkpoint import load_model
        from ..model.engine import Predictor
        from ..model.postprocess import PostprocessConfig

        model, self.meta = load_model(checkpoint)
        saved = {k: v for k, v in self.meta.get("postprocess", {}).items() if k in {f.name for f in dataclasses.fields(PostprocessConfig)}}
        # closed loop: always execute the best peak, however low (the evaluation keeps the trained threshold)
        self.post = PostprocessConfig(**{**saved, "top_k": top_k, "threshold": threshold})
        self.predictor = Predictor(model, backend=backend, device="cpu")

    def __call__(self, depth: np.ndarray, K: np.ndarray, rng: np.random.Generator, workspace: np.ndarray | None = None) -> list:
        from ..model.predict import predict_depth

        _, maps, _ = predict_depth(self.predictor, depth, self.meta, self.post)
        rects, _ = grasps_from_maps(maps, self.post, mask=workspace)
        out = []
        for rank, r in enumerate(np.asarray(rects).reshape(-1, 5)):
            cu, cv, angle, width_px, _ = (float(v) for v in r)
            out.append(PixelGrasp(cu, cv, angle, width_px, quality=1.0 / (1 + rank)))
        return out
