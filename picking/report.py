"""Writing the benchmark's results: JSON, a Markdown table, a PNG of a few attempts."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..common.atomic import write_json_atomic, write_text_atomic
from .figures import markdown_table
from .grasps import to_pixel_grasp


def _finite(x):
    """JSON has no NaN: a figure without attempts is written as null."""
    return None if x is None or not np.isfinite(x) else float(x)


def write_results(out: Path, results: dict, meta: dict) -> Path:
    """``results[(planner, mode)] = summarise(...)`` as results.json and results.md in ``out``."""
    rows = []
    for (planner, mode), s in sorted(results.items()):
        rows.append({
            "planner": planner, "mode": mode, "rounds": s["rounds"], "attempts": s["attempts"],
            "success_pct": _finite(s["success"].value), "success_ci": [_finite(s["success"].low), _finite(s["success"].high)],
            "cleared_pct": _finite(s["cleared"].value), "cleared_ci": [_finite(s["cleared"].low), _finite(s["cleared"].high)],
            "outcomes": s.get("outcomes", {}),
        })
    write_json_atomic(out / "results.json", {"meta": meta, "results": rows})
    table = markdown_table(results)
    text = "# Closed-loop picking benchmark\n\n" + table + "\nIntervals: 95 % bootstrap over rounds.\n"
    outcomes = outcome_table(results)
    if outcomes:
        text += "\n## What happened to the attempts, and why rounds ended\n\n" + outcomes
    write_text_atomic(out / "results.md", text)
    return out / "results.md"


def outcome_table(results: dict) -> str:
    """Counts of attempt outcomes (sim/picking/world.py GraspOutcome.reason) and round endings per planner and mode."""
    keys = sorted({k for s in results.values() for k in s.get("outcomes", {})}, key=lambda k: (k.startswith("round"), k != "picked", k))
    if not keys:
        return ""
    lines = ["| planner | mode | " + " | ".join(keys) + " |", "|---|---|" + "---|" * len(keys)]
    for (planner, mode), s in sorted(results.items()):
        counts = s.get("outcomes", {})
        lines.append(f"| {planner} | {mode} | " + " | ".join(str(counts.get(k, 0)) for k in keys) + " |")
    return "\n".join(lines) + "\n"


def attempts_picture(path: Path, attempts: list, K: np.ndarray, max_panels: int = 6) -> Path | None:
    """Depth images with the chosen grasp drawn (green: success, red: failure)."""
    shown = [(title, a) for title, a in attempts if a.depth is not None][:max_panels]
    if not shown:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = min(3, len(shown))
    rows = int(np.ceil(len(shown) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3.2 * rows), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, (title, attempt) in zip(axes.ravel(), shown):
        valid = attempt.depth > 0
        rows, cols = np.nonzero(valid)
        r0, r1, c0, c1 = rows.min(), rows.max() + 1, cols.min(), cols.max() + 1  # crop to what the camera saw
        depth = np.where(valid, attempt.depth, np.nan)[r0:r1, c0:c1]
        lo, hi = np.nanpercentile(depth, [1, 99])
        ax.imshow(depth, cmap="viridis_r", vmin=lo, vmax=hi, extent=(c0, c1, r1, r0))
        g = to_pixel_grasp(attempt.T_cam_grasp, attempt.width_m, K)
        d = 0.5 * g.width_px * np.array([np.cos(g.angle_rad), np.sin(g.angle_rad)])
        colour = "lime" if attempt.success else "red"
        ax.plot([g.u - d[0], g.u + d[0]], [g.v - d[1], g.v + d[1]], color=colour, lw=2.5)
        ax.plot([g.u], [g.v], "o", color=colour, ms=4)
        ax.set_title(f"{title}: {'picked' if attempt.success else 'failed'}", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
