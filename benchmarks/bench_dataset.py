"""Figures of dataset/: export, report and picture time per scene, and silhouette rasterisation speed.

Run: .venv/bin/python benchmarks/bench_dataset.py [--scenes 16] [--width 640 --height 480]
Makes a synthetic dataset (numpy ray casting) in a temporary folder and times each
command on it; about a minute at the defaults on 2 cores.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from bingrasp.common import frames
from bingrasp.common import mesh_io as meshio
from bingrasp.dataset.config import ExportConfig, PicturesConfig, StatsConfig
from bingrasp.dataset.export import export
from bingrasp.dataset.pictures import write_pictures
from bingrasp.dataset.raster import silhouette
from bingrasp.dataset.reader import Dataset
from bingrasp.dataset.stats import write_report
from bingrasp.scene.synthetic import SyntheticConfig, make_dataset


def sphere(n_lat: int, n_lon: int, radius: float) -> meshio.Mesh:
    lat = np.linspace(0, np.pi, n_lat)[1:-1]
    lon = np.linspace(0, 2 * np.pi, n_lon, endpoint=False)
    v = (
        [[0, 0, radius]]
        + [[radius * np.sin(a) * np.cos(b), radius * np.sin(a) * np.sin(b), radius * np.cos(a)] for a in lat for b in lon]
        + [[0, 0, -radius]]
    )
    f = []
    rows = len(lat)
    for j in range(n_lon):
        f.append([0, 1 + j, 1 + (j + 1) % n_lon])
        f.append([len(v) - 1, 1 + (rows - 1) * n_lon + (j + 1) % n_lon, 1 + (rows - 1) * n_lon + j])
    for i in range(rows - 1):
        for j in range(n_lon):
            a, b = 1 + i * n_lon + j, 1 + i * n_lon + (j + 1) % n_lon
            f += [[a, a + n_lon, b], [b, a + n_lon, b + n_lon]]
    return meshio.Mesh(np.array(v, float), np.array(f))


def timed(fn, *args, **kwargs):
    t = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--scenes", type=int, default=16)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root, t_make = timed(make_dataset, Path(tmp) / "ds", SyntheticConfig(scenes=a.scenes, width=a.width, height=a.height, seed=1))
        print(f"synthetic dataset: {a.scenes} scenes at {a.width}x{a.height}: {t_make / a.scenes * 1000:.0f} ms/scene")
        base = None
        for fmt in ("coco", "bop", "jacquard", "cornell"):
            _, t = timed(export, Dataset(root), Path(tmp) / fmt, ExportConfig(format=fmt))
            base = base or t
            print(f"export {fmt:9s} {t / a.scenes * 1000:7.1f} ms/scene  ({t / base:.2f}x COCO)")
        _, t = timed(export, Dataset(root), Path(tmp) / "bop", ExportConfig(format="bop"))
        print(f"export bop rerun (all skipped) {t * 1000:.0f} ms total")
        _, t = timed(write_report, Dataset(root), Path(tmp) / "report", StatsConfig())
        print(f"stats report: {t:.2f} s for {a.scenes} scenes (mostly matplotlib)")
        _, t = timed(write_pictures, Dataset(root), Path(tmp) / "pics", PicturesConfig())
        print(f"pictures: {t / a.scenes * 1000:.0f} ms/scene")
    K = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])
    T = frames.make_transform(None, [0.05, 0.0, 0.6])
    for n_lat, n_lon in ((30, 60), (100, 200)):
        mesh = sphere(n_lat, n_lon, 0.05)
        sil, t = timed(silhouette, mesh.vertices, mesh.faces, T, K, 640, 480)
        r_px = 600 * 0.05 / 0.6
        print(f"silhouette of a {len(mesh.faces)}-triangle sphere (~{np.pi * r_px**2:.0f} px): {t * 1000:.1f} ms, {sil.canvas.sum()} px")


if __name__ == "__main__":
    main()
