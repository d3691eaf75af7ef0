"""Writing the benchmark's results: JSON, a Markdown table, a PNG of a few attempts."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..common.atomic import write_json_atomic, write_text_atomic
from .figures import RoundResult, markdown_table
from .grasps import to_pixel_grasp

EXACT_DEPTH = "exact depth"  # results.json meta "sensor" of a run whose planners saw the renderer's depth as it is


def _finite(x):
    """JSON has no NaN: a figure without attempts is written as null."""
    return None if x is None or not np.isfinite(x) else float(x)


def write_results(out: Path, results: dict, meta: dict, paired: str = "") -> Path:
    """``results[(planner, mode)] = summarise(...)`` as results.json and results.md in ``out``
    (``per_round`` as [placed, attempts, successes, removed]); ``paired``: the scene-by-scene
    table (figures.paired_table), written after the figures when given."""
    rows = []
    for (planner, mode), s in sorted(results.items()):
        rows.append(
            {
                "planner": planner,
                "mode": mode,
                "rounds": s["rounds"],
                "attempts": s["attempts"],
                "success_pct": _finite(s["success"].value),
                "success_ci": [_finite(s["success"].low), _finite(s["success"].high)],
                "cleared_pct": _finite(s["cleared"].value),
                "cleared_ci": [_finite(s["cleared"].low), _finite(s["cleared"].high)],
                "outcomes": s.get("outcomes", {}),
                "seconds_per_round": s.get("seconds_per_round"),
                "per_round": [[r.placed, r.attempts, r.successes, r.removed] for r in s.get("per_round", [])],
            }
        )
    write_json_atomic(out / "results.json", {"meta": meta, "results": rows})
    table = markdown_table(results)
    text = "# Closed-loop picking benchmark\n\n" + bins_line(meta) + depth_line(meta) + table + "\nIntervals: 95 % bootstrap over rounds.\n"
    if paired:
        text += (
            "\n## The network against the baselines, scene by scene\n\n"
            + paired
            + "\nEvery planner faces the same scenes, so the differences are bootstrapped over rounds in pairs.\n"
        )
    outcomes = outcome_table(results)
    if outcomes:
        text += "\n## What happened to the attempts, and why rounds ended\n\n" + outcomes
    write_text_atomic(out / "results.md", text)
    return out / "results.md"


def read_rounds(path: Path) -> tuple[dict, dict]:
    """The inverse of :func:`write_results` for the rounds: ``(meta, {(planner, mode): [RoundResult, ...]})`` of a
    results.json. Raises OSError, ValueError, KeyError or TypeError on a file that is not one."""
    doc = json.loads(Path(path).read_text())
    return doc["meta"], {(r["planner"], r["mode"]): [RoundResult(*x) for x in r["per_round"]] for r in doc["results"]}


def depth_line(meta: dict) -> str:
    """The line of results.md that says which depth the planners saw (``meta["sensor"]``; none in older runs)."""
    sensor = meta.get("sensor")
    if not sensor:
        return ""
    if sensor == EXACT_DEPTH:
        return "Depth: exact (the renderer's z-buffer)\n\n"
    return f"Depth: as the {sensor} sensor model reads it (scene/sensor_models.py)\n\n"


def bins_line(meta: dict) -> str:
    """The line of results.md that says which bins the rounds ran in (``meta["bins"]``: "scene" or "classic")."""
    bins = meta.get("bins")
    if bins == "scene":
        source = (meta.get("scene_bins") or {}).get("source", "")
        clutter = {
            "plan": "; clutter: the plan's packaging and the distractors inside the carrier, not scored",
            "none": "; clutter: none",
        }.get(meta.get("clutter"), "")
        return f"Bins: scene (drawn by the scene sampler from {source}{clutter}; sim/picking/plan_view.py)\n\n"
    if bins == "classic":
        return "Bins: classic (the benchmark's own 560 x 360 x 120 mm carrier, heap and packed rows; sim/picking/world.py)\n\n"
    return ""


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


def example_attempts(examples: dict, title: str, attempts: list) -> None:
    """Keep the first picked and the first failed attempt (with its depth image) under ``title``.

    ``examples[(title, success)] = (label, attempt)``; a bounded set, so a long benchmark does not
    hold every depth image.
    """
    for attempt in attempts:
        key = (title, bool(attempt.success))
        if attempt.depth is not None and key not in examples:
            examples[key] = (f"{title}: {attempt.reason or ('picked' if attempt.success else 'failed')}", attempt)


def choose_panels(examples: dict, max_panels: int = 8) -> list:
    """(label, attempt) pairs in the order the groups ran: a picked, then a failed attempt per group."""
    titles = list(dict.fromkeys(title for title, _ in examples))
    ordered = [examples[(t, ok)] for t in titles for ok in (True, False) if (t, ok) in examples]
    return ordered[:max_panels]


def _crop_to_carrier(depth: np.ndarray, margin_px: int = 6) -> tuple:
    """Row and column bounds of what stands above the ground (carrier and objects), with a margin."""
    valid = depth > 0
    h, w = depth.shape
    if not valid.any():
        return 0, h, 0, w
    ground = float(depth[valid].max())
    raised = valid & (depth < ground - 0.005)
    if not raised.any():
        raised = valid
    rows, cols = np.nonzero(raised)
    return (
        max(rows.min() - margin_px, 0),
        min(rows.max() + 1 + margin_px, h),
        max(cols.min() - margin_px, 0),
        min(cols.max() + 1 + margin_px, w),
    )


def attempts_picture(path: Path, attempts: list, K: np.ndarray, max_panels: int = 8) -> Path | None:
    """Depth images cropped to the carrier with the chosen grasp drawn (green: picked, red: failed, with why)."""
    shown = [(title, a) for title, a in attempts if a.depth is not None][:max_panels]
    if not shown:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n_cols = min(4, len(shown))
    n_rows = int(np.ceil(len(shown) / n_cols))
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(3.6 * n_cols, 3.0 * n_rows), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, (title, attempt) in zip(axes.ravel(), shown):
        r0, r1, c0, c1 = _crop_to_carrier(attempt.depth)
        depth = np.where(attempt.depth > 0, attempt.depth, np.nan)[r0:r1, c0:c1]
        floor = float(np.nanmedian(depth))  # the carrier floor fills most of the crop
        lo, hi = floor - 0.06, floor + 0.005  # colours for the objects on it (a few cm tall); the walls saturate
        ax.imshow(depth, cmap="viridis_r", vmin=lo, vmax=hi, extent=(c0, c1, r1, r0))
        g = to_pixel_grasp(attempt.T_cam_grasp, attempt.width_m, K)
        d = 0.5 * g.width_px * np.array([np.cos(g.angle_rad), np.sin(g.angle_rad)])
        colour = "lime" if attempt.success else "red"
        ax.plot([g.u - d[0], g.u + d[0]], [g.v - d[1], g.v + d[1]], color=colour, lw=2.5)
        ax.plot([g.u], [g.v], "o", color=colour, ms=4)
        ax.set_title(title, fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
