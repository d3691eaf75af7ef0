"""The bias report's plots (matplotlib, Agg, no pyplot state) and its Markdown / HTML / JSON pages."""

from __future__ import annotations

import datetime
import html
import io
import os
from collections import Counter
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..common.atomic import write_bytes_atomic, write_json_atomic, write_text_atomic
from .balance import table_rows
from .config import to_toml


def _save(fig: Figure, path: Path) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    write_bytes_atomic(path, buf.getvalue())
    return path.name


def _hist(ax, values, title, xlabel, bins=20, color="#4477aa"):
    values = np.asarray(values, float)
    if len(values):
        ax.hist(values, bins=bins, color=color, edgecolor="white")
    else:
        ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("count")


def _bars(ax, counter: Counter, title, color="#4477aa", rotate=True):
    items = counter.most_common()
    if items:
        names, counts = zip(*items)
        ax.bar(range(len(names)), counts, color=color)
        ax.set_xticks(
            range(len(names)), [str(n) for n in names], rotation=35 if rotate else 0, ha="right" if rotate else "center", fontsize=8
        )
    else:
        ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes)
    ax.set_title(title, fontsize=10)
    ax.set_ylabel("count")


def _swatches(ax, colors, title):
    colors = np.clip(np.asarray(colors, float).reshape(-1, 3), 0, 1)
    if len(colors):
        order = np.argsort(colors[:, 0] - colors[:, 2])  # cool to warm
        ax.imshow(colors[order][None, :, :], aspect="auto", interpolation="nearest")
    else:
        ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes)
    ax.set_yticks([])
    ax.set_xlabel("sorted from cool to warm")
    ax.set_title(title, fontsize=10)


def plot_all(s: dict, out: Path) -> dict:
    """Write the report's PNG plots; returns section -> file name."""
    files = {}
    fig = Figure(figsize=(13, 3.4))
    ax = fig.subplots(1, 4)
    _hist(ax[0], s["camera_tilt_deg"], "camera tilt from straight down", "deg")
    _hist(ax[1], s["camera_distance_m"], "camera distance to world origin", "m")
    _hist(ax[2], s["camera_azimuth_deg"], "camera azimuth", "deg", bins=24)
    xy = s["camera_xy"]
    ax[3].scatter(xy[:, 0], xy[:, 1], s=10, c="#4477aa") if len(xy) else None
    ax[3].set_aspect("equal", adjustable="datalim")
    ax[3].set_title("camera position (top view)", fontsize=10)
    ax[3].set_xlabel("x (m)")
    ax[3].set_ylabel("y (m)")
    files["camera"] = _save(fig, out / "camera.png")

    fig = Figure(figsize=(13, 3.4))
    ax = fig.subplots(1, 4)
    _hist(ax[0], s["light_power_w"], "light power", "W", color="#ee9944")
    _swatches(ax[1], s["light_colors"], "light colours")
    _bars(ax[2], s["light_types"], "light types", color="#ee9944", rotate=False)
    _hist(
        ax[3],
        s["lights_per_scene"],
        "lights per scene",
        "lights",
        bins=np.arange(-0.5, max(s["lights_per_scene"].max(initial=0), 1) + 1.5),
        color="#ee9944",
    )
    files["lights"] = _save(fig, out / "lights.png")

    fig = Figure(figsize=(13, 3.4))
    ax = fig.subplots(1, 4)
    _bars(ax[0], s["carrier_kinds"], "carrier kinds", color="#228833")
    _swatches(ax[1], s["carrier_colors"], "carrier colours")
    _bars(ax[2], s["packaging_kinds"], "packaging kinds (scenes)", color="#228833")
    _hist(ax[3], s["packaging_per_scene"], "packaging pieces per scene", "pieces", color="#228833")
    files["carrier"] = _save(fig, out / "carrier_packaging.png")

    fig = Figure(figsize=(13, 3.4))
    ax = fig.subplots(1, 3)
    top = max(s["objects_per_scene"].max(initial=0), 1)
    _hist(ax[0], s["objects_per_scene"], "objects per scene", "objects", bins=np.arange(-0.5, top + 1.5))
    _bars(ax[1], s["instances_per_object"], "instances per object")
    _hist(ax[2], s["visible_fraction"], "visible fraction of object instances", "fraction", bins=np.linspace(0, 1, 21))
    files["objects"] = _save(fig, out / "objects.png")

    fig = Figure(figsize=(13, 3.6))
    ax = fig.subplots(1, 3)
    names = [n for n, _ in s["grasps_per_object"].most_common()]
    reach = np.array([s["reachable_per_object"].get(n, 0) for n in names])
    total = np.array([s["grasps_per_object"][n] for n in names])
    ax[0].bar(range(len(names)), reach, color="#228833", label="reachable")
    ax[0].bar(range(len(names)), total - reach, bottom=reach, color="#bbbbbb", label="rejected")
    ax[0].set_xticks(range(len(names)), names, rotation=35, ha="right", fontsize=8)
    ax[0].legend(fontsize=8)
    ax[0].set_title("grasps per object", fontsize=10)
    bins = np.linspace(0, 1, 21)
    if len(s["quality_all"]):
        ax[1].hist(s["quality_all"], bins=bins, color="#bbbbbb", label="all")
        ax[1].hist(s["quality_reachable"], bins=bins, color="#228833", label="reachable")
        ax[1].legend(fontsize=8)
    ax[1].set_title("grasp quality", fontsize=10)
    ax[1].set_xlabel("quality")
    _bars(ax[2], s["reasons"], "reachability (reason of rejection)", color="#aa3377")
    files["grasps"] = _save(fig, out / "grasps.png")

    fig = Figure(figsize=(13, 3.4))
    ax = fig.subplots(1, 3)
    _hist(ax[0], s["approach_tilt_deg"], "approach vs optical axis (reachable)", "deg", color="#66ccee")
    _hist(ax[1], s["rect_angle_deg"], "rectangle angle in the image (reachable)", "deg", bins=np.linspace(-90, 90, 19), color="#66ccee")
    if s.get("reachable_per_shape"):
        _bars(ax[2], s["reachable_per_shape"], "reachable grasps per shape class", color="#66ccee", rotate=False)
    else:
        ax[2].text(0.5, 0.5, "no library: shapes unknown", ha="center", va="center", transform=ax[2].transAxes)
        ax[2].set_axis_off()
    files["geometry"] = _save(fig, out / "grasp_geometry.png")
    return files


def _summary_rows(s: dict) -> list[tuple[str, str]]:
    rows = [
        ("scenes", str(s["n_scenes"])),
        ("object instances", str(sum(s["instances_per_object"].values()))),
        ("objects (distinct)", str(len(s["instances_per_object"]))),
        ("grasps", str(s["n_grasps"])),
        ("reachable grasps", f"{s['n_reachable']} ({s['n_reachable'] / max(s['n_grasps'], 1):.1%})"),
    ]
    if len(s["quality_reachable"]):
        rows.append(("mean quality (reachable)", f"{s['quality_reachable'].mean():.3f}"))
    if s.get("geometry_known_reachable"):
        rows.append(("reachable grasps on parallel faces", f"{s['parallel_reachable'] / s['geometry_known_reachable']:.1%}"))
    if len(s["camera_tilt_deg"]):
        rows.append(("camera tilt (deg)", f"{s['camera_tilt_deg'].min():.1f} to {s['camera_tilt_deg'].max():.1f}"))
    if len(s["light_power_w"]):
        rows.append(("light power (W)", f"{s['light_power_w'].min():.0f} to {s['light_power_w'].max():.0f}"))
    return rows


FILL_ROWS = (
    ("fill_volume_fraction", "objects' volume / inner volume"),
    ("fill_height_fraction", "highest object / inner height"),
    ("fill_packaging_volume_fraction", "packaging volume / inner volume"),
    ("fill_target_volume_fraction", "target volume fraction ([objects] fill_fraction)"),
)


def fill_rows(s: dict) -> list[tuple[str, str, str, str, str]]:
    """The fill table: (quantity, scenes, min, median, max) of each fill column with values (annotation fill blocks)."""
    out = []
    for key, name in FILL_ROWS:
        v = np.asarray(s.get(key, ()), float)
        if len(v):
            out.append((name, str(len(v)), f"{v.min():.3f}", f"{np.median(v):.3f}", f"{v.max():.3f}"))
    return out


SECTIONS = (
    ("Camera pose", "camera"),
    ("Lights", "lights"),
    ("Carrier and packaging", "carrier"),
    ("Objects", "objects"),
    ("Grasps, quality and reachability", "grasps"),
    ("Grasp geometry", "geometry"),
)


def _jsonable(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Counter):
        return dict(value.most_common())
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (np.integer, np.floating)):
        return value.item()
    return value


BALANCE_INTRO = (
    "Counts over fixed bins of the scene config's range (dataset/balance.py): largest / smallest share of a bin "
    "(1 = even, inf = a bin is empty) and the distance from even (0.5 * sum |share - 1 / bins|, 0 = even)."
)


def render_report(dataset, out: Path, s: dict, warnings: list[str], cfg, contact_sheet: str | None, balance: dict | None = None) -> dict:
    """report.md, report.html, stats.json and the plots under ``out``; ``balance``: {"figures": histograms, "rebalance": the
    written rebalance config (dataset/rebalance.py)} or None."""
    out.mkdir(parents=True, exist_ok=True)
    balance = balance or {"figures": [], "rebalance": None}
    brows, written = table_rows(balance["figures"]), balance["rebalance"]
    rebalance_rel = os.path.relpath(written["path"], out) if written else None
    files = plot_all(s, out)
    title = f"bingrasp dataset report: {dataset.root.name}"
    when = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    rows = _summary_rows(s)
    # without one from this run, link where `pictures DATASET` puts it (it may come later)
    sheet = Path(contact_sheet) if contact_sheet else dataset.root / "pictures" / "contact_sheet.png"
    sheet_rel = os.path.relpath(sheet, out)
    md = [f"# {title}", "", f"Dataset `{dataset.root}`, {when}, from `index.sqlite`.", "", "| | |", "|---|---|"]
    md += [f"| {k} | {v} |" for k, v in rows]
    md += ["", "## Bias warnings", ""]
    md += [f"- **{w}**" for w in warnings] or ["- none"]
    if s.get("library_note"):
        md += ["", f"_Note: {s['library_note']}_"]
    md += ["", "## Balance", "", BALANCE_INTRO, ""]
    md += ["| | bins | largest / smallest share | empty bins | distance from even |", "|---|---|---|---|---|"]
    md += [f"| {' | '.join(r)} |" for r in brows]
    if written:
        md += [
            "",
            f"Rebalance config: [`{rebalance_rel}`]({rebalance_rel}), a scene config whose extra scenes fill the under-represented bins (see its header).",
        ]
        md += [f"_Note: {written['note']}_"] if written["note"] else []
    fills = fill_rows(s)
    md += ["", "## Fill", ""]
    if fills:
        md += ["| | scenes | min | median | max |", "|---|---|---|---|---|"] + [f"| {' | '.join(r)} |" for r in fills]
    else:
        md += ["_No scene has a fill block (annotations of an older bingrasp, or objects on a plane)._"]
    for heading, key in SECTIONS:
        md += ["", f"## {heading}", "", f"![{heading}]({files[key]})"]
    md += ["", "## Contact sheet", ""]
    if not sheet.is_file():
        md += [f"_Not made yet: run `python -m bingrasp.dataset pictures {dataset.root}`._", ""]
    md += [f"![contact sheet]({sheet_rel})"]
    md_path = write_text_atomic(out / "report.md", "\n".join(md) + "\n")
    esc = html.escape
    body = [f"<h1>{esc(title)}</h1>", f"<p>Dataset <code>{esc(str(dataset.root))}</code>, {esc(when)}.</p>", "<table>"]
    body += [f"<tr><th>{esc(k)}</th><td>{esc(v)}</td></tr>" for k, v in rows] + ["</table>", "<h2>Bias warnings</h2><ul>"]
    body += [f'<li class="warn">{esc(w)}</li>' for w in warnings] or ["<li>none</li>"]
    body.append(f"</ul><h2>Balance</h2><p>{esc(BALANCE_INTRO)}</p><table>")
    body.append("<tr><th></th><th>bins</th><th>largest / smallest share</th><th>empty bins</th><th>distance from even</th></tr>")
    body += ["<tr>" + "".join(f"<td>{esc(c)}</td>" for c in r) + "</tr>" for r in brows] + ["</table>"]
    if written:
        body.append(f'<p>Rebalance config: <a href="{esc(rebalance_rel)}"><code>{esc(rebalance_rel)}</code></a> (see its header).</p>')
        body += [f'<p class="warn">{esc(written["note"])}</p>'] if written["note"] else []
    body.append("<h2>Fill</h2>")
    if fills:
        body.append("<table><tr><th></th><th>scenes</th><th>min</th><th>median</th><th>max</th></tr>")
        body += ["<tr>" + "".join(f"<td>{esc(c)}</td>" for c in r) + "</tr>" for r in fills] + ["</table>"]
    else:
        body.append("<p>No scene has a fill block.</p>")
    for heading, key in SECTIONS:
        body.append(f'<h2>{esc(heading)}</h2><img src="{esc(files[key])}" alt="{esc(heading)}">')
    body.append(f'<h2>Contact sheet</h2><img src="{esc(sheet_rel)}" alt="contact sheet (run the pictures command)">')
    style = (
        "body{font-family:sans-serif;max-width:1250px;margin:auto}img{max-width:100%}.warn{color:#a00}th{text-align:left;padding-right:1em}"
    )
    html_path = write_text_atomic(
        out / "report.html", f"<!doctype html><meta charset=utf-8><title>{esc(title)}</title><style>{style}</style>" + "".join(body)
    )
    imbalance = [h.row() for h in balance["figures"]]
    doc = {"warnings": warnings, "imbalance": imbalance, "rebalance": written, **{k: _jsonable(v) for k, v in s.items()}}
    write_json_atomic(out / "stats.json", doc)
    write_text_atomic(out / "stats_config.toml", to_toml("stats", cfg))
    return {
        "markdown": str(md_path),
        "html": str(html_path),
        "warnings": warnings,
        "plots": [str(out / f) for f in files.values()],
        "imbalance": imbalance,
        "rebalance": written["path"] if written else None,
        "rebalance_note": written["note"] if written else None,
    }
