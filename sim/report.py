"""``python -m bingrasp.sim report LIBRARY``: plots and tables of a library's success rates.

Writes into ``LIBRARY/report/`` (or ``--out``):

* ``success_<object>.png`` and ``success_overall.png``: trial success rate against
  mass, grasp force and friction (quantile bins, Wilson 95 % intervals);
* ``candidate_rates.png``: histogram of candidate success rates per object;
* ``candidates.csv``: one row per candidate (trials, successes, rate, interval, quality, width, contact angle);
* ``summary.md``: per object the spread (share below 50 % and above 90 %), success
  at low and high force / mass / friction, and for objects with slanted contacts the
  rate of slanted-face grasps against parallel (face-to-face, edge) grasps.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from ..common.atomic import write_bytes_atomic, write_text_atomic
from ..common.library import GraspLibrary
from .stats import wilson_interval

PARAMS = (("mass_kg", "mass (kg)"), ("force_n", "grasp force (N)"), ("lateral_friction", "lateral friction"))
SLANTED_RAD = np.deg2rad(10.0)
PARALLEL_RAD = np.deg2rad(3.0)


def collect(library: GraspLibrary) -> tuple[dict, list]:
    """Per object: trial arrays; plus one row per candidate."""
    trials, rows = {}, []
    for entry in library.entries():
        doc = library.load_object(entry.object_id)
        cols = {k: [] for k, _ in PARAMS}
        cols["success"] = []
        for g in doc["grasps"]:
            for t in g["trials"]:
                for k, _ in PARAMS:
                    cols[k].append(t.get(k, np.nan))
                cols["success"].append(bool(t["success"]))
            s = g["stats"]
            rows.append(
                {
                    "object": entry.object_id,
                    "grasp_id": g["grasp_id"],
                    "n_trials": s["n_trials"],
                    "n_success": s["n_success"],
                    "success_rate": s["success_rate"],
                    "wilson_low": s["wilson_low"],
                    "wilson_high": s["wilson_high"],
                    "quality": g["quality"],
                    "width_m": g["width_m"],
                    "antipodal_angle_deg": round(np.degrees(g.get("antipodal_angle_rad", np.nan)), 2),
                }
            )
        data = {k: np.asarray(v, dtype=float) for k, v in cols.items()}
        lo, hi = (doc.get("parameters", {}).get("mass_kg") or [np.nan, np.nan])[:2]
        data["mass_rel"] = (data["mass_kg"] - lo) / (hi - lo) if hi > lo else np.full(len(data["mass_kg"]), np.nan)
        trials[entry.object_id] = data
    return trials, rows


def binned(x: np.ndarray, success: np.ndarray, bins: int = 6):
    """Bin centres, success rates and Wilson intervals over quantile bins of ``x``."""
    ok = np.isfinite(x)
    x, success = x[ok], success[ok]
    if len(x) == 0:
        return np.zeros(0), np.zeros(0), np.zeros((2, 0))
    edges = np.unique(np.quantile(x, np.linspace(0, 1, bins + 1)))
    idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)
    centres, rates, err = [], [], []
    for b in range(len(edges) - 1):
        sel = idx == b
        if not sel.any():
            continue
        k, n = int(success[sel].sum()), int(sel.sum())
        low, high = wilson_interval(k, n)
        centres.append(float(x[sel].mean()))
        rates.append(k / n)
        err.append((max(0.0, k / n - low), max(0.0, high - k / n)))
    return np.array(centres), np.array(rates), np.array(err).T


def low_high(x: np.ndarray, success: np.ndarray) -> tuple[float, float]:
    """Success rate in the lowest and the highest third of ``x``."""
    if len(x) < 3:
        return float("nan"), float("nan")
    lo, hi = np.quantile(x, [1 / 3, 2 / 3])
    return float(success[x <= lo].mean()), float(success[x >= hi].mean())


def _plot_object(name: str, data: dict, path: Path, params=PARAMS) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), sharey=True)
    success = data["success"].astype(bool)
    for ax, (key, label) in zip(axes, params):
        c, r, e = binned(data[key], success)
        ax.errorbar(c, r, yerr=e if e.size else None, marker="o", capsize=3)
        ax.set_xlabel(label)
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("trial success rate")
    fig.suptitle(f"{name}: {len(success)} trials, {success.mean():.0%} held")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    write_bytes_atomic(path, buf.getvalue())


def _plot_histogram(rows: list, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    objects = sorted({r["object"] for r in rows})
    fig, ax = plt.subplots(figsize=(8, 4))
    data = [[r["success_rate"] for r in rows if r["object"] == o] for o in objects]
    ax.hist(data, bins=np.linspace(0, 1, 11), stacked=True, label=objects)
    ax.set_xlabel("candidate success rate")
    ax.set_ylabel("candidates")
    ax.legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    write_bytes_atomic(path, buf.getvalue())


def summary_lines(trials: dict, rows: list) -> list[str]:
    lines = [
        "| object | candidates | trials | mean | <50 % | >90 % | force low/high | mass low/high | friction low/high | slanted/parallel grasps |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    names = list(trials) + ["overall"]
    for name in names:
        sel = [r for r in rows if name == "overall" or r["object"] == name]
        if not sel:
            continue
        rates = np.array([r["success_rate"] for r in sel])
        if name == "overall":
            data = {k: np.concatenate([trials[o][k] for o in trials]) for k in ("mass_rel", "force_n", "lateral_friction", "success")}
            data["mass_kg"] = data["mass_rel"]  # pooled over objects: mass relative to each object's interval
        else:
            data = trials[name]
        s = data["success"]
        f = low_high(data["force_n"], s)
        m = low_high(data["mass_kg"], s)
        mu = low_high(data["lateral_friction"], s)
        ang = np.radians([r["antipodal_angle_deg"] for r in sel])
        slanted, parallel = rates[ang > SLANTED_RAD], rates[ang < PARALLEL_RAD]
        sp = f"{slanted.mean():.2f} ({len(slanted)}) / {parallel.mean():.2f} ({len(parallel)})" if len(slanted) and len(parallel) else "-"
        lines.append(
            f"| {name} | {len(sel)} | {len(s)} | {rates.mean():.2f} | {np.mean(rates < 0.5):.0%} | {np.mean(rates > 0.9):.0%} | "
            f"{f[0]:.2f} / {f[1]:.2f} | {m[0]:.2f} / {m[1]:.2f} | {mu[0]:.2f} / {mu[1]:.2f} | {sp} |"
        )
    return lines


def write_report(library_path: str | Path, out: str | Path | None = None) -> dict:
    """Write the plots and tables; returns {"folder": Path, "text": summary table}."""
    library = GraspLibrary(library_path)
    folder = Path(out) if out else library.root / "report"
    folder.mkdir(parents=True, exist_ok=True)
    trials, rows = collect(library)
    for name, data in trials.items():
        if len(data["success"]):
            _plot_object(name, data, folder / f"success_{name}.png")
    if trials:
        overall = {k: np.concatenate([d[k] for d in trials.values()]) for k in ("mass_rel", "force_n", "lateral_friction", "success")}
        pooled = (("mass_rel", "mass within each object's interval (0 light, 1 heavy)"),) + PARAMS[1:]
        _plot_object("overall", overall, folder / "success_overall.png", pooled)
    if rows:
        _plot_histogram(rows, folder / "candidate_rates.png")
    buf = io.StringIO()
    fields = [
        "object",
        "grasp_id",
        "n_trials",
        "n_success",
        "success_rate",
        "wilson_low",
        "wilson_high",
        "quality",
        "width_m",
        "antipodal_angle_deg",
    ]
    writer = csv.DictWriter(buf, fieldnames=fields)
    writer.writeheader()
    writer.writerows(rows)
    write_text_atomic(folder / "candidates.csv", buf.getvalue())
    lines = summary_lines(trials, rows)
    text = "\n".join(lines)
    note = (
        "\n\nforce/mass/friction low/high: trial success rate in the lowest and highest third of that parameter "
        "(overall: mass relative to each object's mass interval, since objects differ in size). "
        f"slanted: largest contact-normal angle to the closing axis above {np.degrees(SLANTED_RAD):.0f} deg; "
        f"parallel: below {np.degrees(PARALLEL_RAD):.0f} deg (rate, count).\n"
    )
    write_text_atomic(folder / "summary.md", f"# Grasp library report: {library.root}\n\n{text}{note}")
    return {"folder": folder, "text": text}
