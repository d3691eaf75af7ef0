"""Saving and loading networks: state_dicts only, read with ``weights_only=True``, plus a JSON sidecar.

A model folder holds ``model.pt`` (the chosen weights), ``model.json`` (network name,
input normalisation, width scale, post-processing, training config and metrics),
``split.json`` and ``checkpoints/last.pt`` (weights, optimiser, scheduler and epoch
for ``--resume``).
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import torch

from ..common.atomic import write_bytes_atomic, write_json_atomic
from .networks import build

WEIGHTS = "model.pt"
SIDECAR = "model.json"
LAST = "checkpoints/last.pt"
MODEL_FORMAT = "bingrasp.ggcnn_model"


def save_state(path: str | Path, state: dict) -> Path:
    """``torch.save`` of a dict of tensors and plain values, written atomically."""
    buf = io.BytesIO()
    torch.save(state, buf)
    return write_bytes_atomic(path, buf.getvalue())


def load_state(path: str | Path, map_location="cpu") -> dict:
    """A state saved by :func:`save_state` (weights only: no code is unpickled)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no checkpoint here; train a model first")
    try:
        return torch.load(path, map_location=map_location, weights_only=True)
    except Exception as err:  # torch raises several types for a bad file
        raise ValueError(f"{path}: not a readable bingrasp checkpoint ({type(err).__name__}: {err})") from None


def save_model(folder: str | Path, model: torch.nn.Module, meta: dict) -> None:
    """Write the weights then the sidecar (the sidecar last: a folder with it is complete)."""
    folder = Path(folder)
    save_state(folder / WEIGHTS, {k: v.detach().float().cpu() for k, v in model.state_dict().items()})
    write_json_atomic(folder / SIDECAR, {"format": MODEL_FORMAT, "version": "1.0", "weights": WEIGHTS, **meta})


def read_sidecar(path: str | Path) -> tuple[Path, dict]:
    """(weights path, sidecar) of a model folder, a model.json or a .pt with a model.json beside it."""
    path = Path(path).expanduser()
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such model folder or file; pass a folder written by `python -m bingrasp.model train`")
    sidecar = path / SIDECAR if path.is_dir() else path if path.suffix == ".json" else path.parent / SIDECAR
    try:
        meta = json.loads(sidecar.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FileNotFoundError(f"{sidecar}: no model sidecar; pass a folder written by `python -m bingrasp.model train`") from None
    if meta.get("format") != MODEL_FORMAT:
        raise ValueError(f"{sidecar}: not a bingrasp GG-CNN model description")
    weights = path if path.suffix == ".pt" else sidecar.parent / meta.get("weights", WEIGHTS)
    return weights, meta


def load_model(path: str | Path) -> tuple[torch.nn.Module, dict]:
    """(network in eval mode on the CPU, sidecar) from a model folder or file."""
    weights, meta = read_sidecar(path)
    state = load_state(weights)
    if "model" in state and isinstance(state["model"], dict):  # a training checkpoint
        state = state["model"]
    model = build(meta["network"], meta.get("input_channels", 1))
    try:
        model.load_state_dict(state)
    except RuntimeError as err:
        raise ValueError(f"{weights}: weights do not fit network {meta['network']!r} ({err})") from None
    return model.eval(), meta
