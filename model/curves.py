"""The training curves as a PNG: losses and validation accuracy per epoch (matplotlib, Agg)."""

from __future__ import annotations

import io
from pathlib import Path

from ..common.atomic import write_bytes_atomic


def plot_history(history: list[dict], path: str | Path) -> Path:
    """Two panels: train/val loss (log scale) and IoU accuracy (image-wise, held-out objects)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 3.6), dpi=100)
    ax_loss, ax_acc = fig.subplots(1, 2)
    ep = [h["epoch"] + 1 for h in history]
    ax_loss.plot(ep, [h["train_loss"] for h in history], "o-", label="train")
    if any(h.get("val_loss") is not None for h in history):
        ax_loss.plot(ep, [h.get("val_loss") for h in history], "s-", label="validation")
    ax_loss.set_yscale("log")
    ax_loss.set_xlabel("epoch")
    ax_loss.set_ylabel("loss (sum of 4 weighted MSE)")
    ax_loss.legend()
    ax_loss.grid(alpha=0.3)
    for key, label in (("val_top1", "image-wise top-1"), ("val_topk", "image-wise top-k"), ("heldout_top1", "held-out objects top-1")):
        vals = [h.get(key) for h in history]
        if any(v is not None for v in vals):
            ax_acc.plot(ep, [100 * v if v is not None else float("nan") for v in vals], "o-", label=label)
    ax_acc.set_ylim(0, 100)
    ax_acc.set_xlabel("epoch")
    ax_acc.set_ylabel("IoU accuracy (%)")
    ax_acc.legend(loc="lower right")
    ax_acc.grid(alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return write_bytes_atomic(path, buf.getvalue())
