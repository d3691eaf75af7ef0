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
    if path.is_dir():
        raise FileNotFoundError(f"{path}: is a folder, not a checkpoint file; pass the model folder (with model.json) or its model.pt")
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no checkpoint here; train a model first")
    try:
        state = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as err:  # torch raises several types for a bad file; its advice to unpickle must not reach the user
        raise ValueError(
            f"{path}: not a bingrasp checkpoint ({_reason(err)}); bingrasp reads only weights it wrote itself "
            "(`python -m bingrasp.model train`), never arbitrary pickled objects; train a model or pass its folder"
        ) from None
    if not isinstance(state, dict):
        raise ValueError(
            f"{path}: not a bingrasp checkpoint (holds a {type(state).__name__}, not a dict of tensors); train a model or pass its folder"
        )
    return state


def _reason(err: Exception) -> str:
    """A one-line reason for a failed ``torch.load``, without torch's advice to load with ``weights_only=False``."""
    text = str(err)
    if isinstance(err, EOFError) or "Ran out of input" in text:
        return "the file is empty or cut short"
    if "Unsupported global" in text or "GLOBAL" in text:
        return "it holds Python objects other than tensors"
    if "Unsupported operand" in text or "zip archive" in text or "invalid load key" in text or "magic number" in text:
        return "not a PyTorch weights file"
    return f"unreadable: {type(err).__name__}"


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
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ValueError(
            f"{sidecar}: corrupt JSON ({err}); it is written last by `python -m bingrasp.model train`: train again "
            "(or --resume) to rewrite it"
        ) from None
    except IsADirectoryError:
        raise ValueError(f"{sidecar}: is a folder, not the model description file; remove it and train again") from None
    if not isinstance(meta, dict) or meta.get("format") != MODEL_FORMAT:
        raise ValueError(
            f"{sidecar}: not a bingrasp GG-CNN model description (format tag {meta.get('format') if isinstance(meta, dict) else None!r}, "
            f"expected {MODEL_FORMAT!r}); pass a folder written by `python -m bingrasp.model train`"
        )
    if not isinstance(meta.get("network"), str):
        raise ValueError(f"{sidecar}: field network: {meta.get('network')!r} is not a network name; train again to rewrite the file")
    weights = path if path.suffix == ".pt" else sidecar.parent / meta.get("weights", WEIGHTS)
    return weights, meta


def load_model(path: str | Path) -> tuple[torch.nn.Module, dict]:
    """(network in eval mode on the CPU, sidecar) from a model folder or file."""
    weights, meta = read_sidecar(path)
    state = load_state(weights)
    if "model" in state and isinstance(state["model"], dict):  # a training checkpoint
        state = state["model"]
    model = build(meta["network"], meta.get("input_channels", 1), room_head=bool(meta.get("room_head")))
    try:
        model.load_state_dict(state)
    except RuntimeError as err:
        raise ValueError(f"{weights}: weights do not fit network {meta['network']!r} ({err})") from None
    return model.eval(), meta
