"""Sensor models (scene/sensor_models.py): a picture of one scene as each sensor sees it, and their cost against a training step.

    .venv/bin/python benchmarks/bench_sensors.py                      # prints the figures
    .venv/bin/python benchmarks/bench_sensors.py --picture docs/sensors.png --record

The scene is built in numpy (no Blender): a carrier floor 0.8 m below a top-down camera
(640x480, f = 500 px) on a table, its 15 cm walls, two boxes, a lying cylinder and a sphere,
ray cast analytically. Cost: the sensor step of training (the scene's angle of incidence warped to the
crop, then ``apply_sensor``) on one training
crop (144 px, the quick preset's, and 300 px) times the batch of 8, against one fp32 training
step (forward, backward, Adam) of GG-CNN on that batch, in the same run.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # a checkout without the editable install
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bingrasp.scene.sensor_models import SENSOR_MODELS, apply_sensor, incidence_angle  # noqa: E402

F, W, H = 500.0, 640, 480


def _box(x, y, lo, hi):
    """Depth along rays (x, y, 1) to an axis-aligned box lo..hi (X, Y, Z in m): top face or the four sides (inf: missed)."""
    best = np.full(x.shape, np.inf)
    z = lo[2]  # the face towards the camera
    X, Y = x * z, y * z
    best = np.where((X >= lo[0]) & (X <= hi[0]) & (Y >= lo[1]) & (Y <= hi[1]), z, best)
    with np.errstate(divide="ignore", invalid="ignore"):
        for axis, ray in ((0, x), (1, y)):
            for plane in (lo[axis], hi[axis]):
                t = plane / ray
                other = (y if axis == 0 else x) * t
                o = 1 - axis
                hit = (t >= lo[2]) & (t <= hi[2]) & (other >= lo[o]) & (other <= hi[o])
                best = np.where(hit, np.minimum(best, t), best)
    return best


def scene_depth(floor_m: float = 0.8) -> np.ndarray:
    """Exact z-depth (H, W) of the scene by analytic ray casting: a table, a carrier (floor and four 2 cm walls,
    15 cm high), two boxes, a sphere and a lying cylinder on its floor."""
    u = (np.arange(W) + 0.5 - W / 2) / F
    v = (np.arange(H) + 0.5 - H / 2) / F
    x, y = np.meshgrid(u, v)
    f = floor_m
    boxes = [
        ((-2, -2, f + 0.05), (2, 2, f + 0.06)),  # the table
        ((-0.26, -0.19, f), (0.26, 0.19, f + 0.05)),  # carrier floor (its top is the floor)
        ((-0.26, -0.19, f - 0.15), (-0.24, 0.19, f)),
        ((0.24, -0.19, f - 0.15), (0.26, 0.19, f)),  # walls
        ((-0.26, -0.19, f - 0.15), (0.26, -0.17, f)),
        ((-0.26, 0.17, f - 0.15), (0.26, 0.19, f)),
        ((-0.20, -0.12, f - 0.06), (-0.10, -0.05, f)),  # a box 6 cm high
        ((-0.05, 0.085, f - 0.03), (0.09, 0.135, f)),
    ]  # a flat box
    z = np.full(x.shape, np.inf)
    for lo, hi in boxes:
        z = np.minimum(z, _box(x, y, np.array(lo), np.array(hi)))
    n = np.sqrt(x * x + y * y + 1)
    for c, r in (((-0.02, -0.05, f - 0.04), 0.04),):  # a sphere on the floor: |t d - c| = r along d = (x, y, 1) / |.|
        c = np.array(c)
        b = (x * c[0] + y * c[1] + c[2]) / n
        disc = b * b - (c @ c - r * r)
        t = np.where(disc >= 0, b - np.sqrt(np.maximum(disc, 0)), np.inf)
        z = np.minimum(z, t / n)
    cx, cz, r = 0.16, f - 0.03, 0.03  # a cylinder lying along Y (|Y + 0.02| < 0.09): (X - cx)^2 + (Z - cz)^2 = r^2, Z = t
    a = x * x + 1
    b = x * cx + cz
    disc = b * b - a * (cx * cx + cz * cz - r * r)
    t = np.where(disc >= 0, (b - np.sqrt(np.maximum(disc, 0))) / a, np.inf)
    t = np.where(np.abs(y * t + 0.02) < 0.09, t, np.inf)
    z = np.minimum(z, t)
    return np.where(np.isfinite(z), z, 0).astype(np.float32)


def picture(depth: np.ndarray, path: Path, seed: int) -> None:
    import cv2

    from bingrasp.common.png import write_png

    valid = depth > 0
    lo, hi = float(depth[valid].min()), float(depth[valid].max())

    def tile(d, label):
        img = np.clip(255 * (hi - d) / (hi - lo), 0, 255).astype(np.uint8)
        out = cv2.applyColorMap(img, cv2.COLORMAP_VIRIDIS)
        out[d <= 0] = 0
        out = cv2.resize(np.ascontiguousarray(out[60:420, 80:560]), (360, 270), interpolation=cv2.INTER_NEAREST)  # the carrier
        cv2.putText(out, label, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
        return out

    tiles = [tile(depth, "exact depth")]
    for i, (name, m) in enumerate(SENSOR_MODELS.items()):
        d = apply_sensor(depth, m, np.random.default_rng([seed, i]), focal_px=F)
        tiles.append(tile(d, f"{name} ({100 * (d == 0).mean():.0f} % lost)"))
    tiles.append(np.zeros_like(tiles[0]))
    cv2.putText(tiles[-1], "black: no reading", (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    cv2.putText(tiles[-1], "same scene, same 500 px focal", (6, 40), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    cv2.putText(tiles[-1], "length for every sensor", (6, 60), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    rows = [np.hstack(tiles[i : i + 4]) for i in range(0, 8, 4)]
    write_png(path, np.vstack(rows), channel_order="bgr")


def _time(fn, reps: int) -> float:
    """The fastest of ``reps`` calls: on a shared machine the least disturbed one (medians are printed beside it)."""
    fn()
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    _time.last_median = statistics.median(times)
    return min(times)


def cost(depth: np.ndarray, reps: int, threads: int) -> list[str]:
    import torch

    from bingrasp.model.engine import cpu_description, set_threads
    from bingrasp.model.networks import build, compute_loss

    set_threads(threads)
    lines = [f"{cpu_description()}; torch {torch.__version__}; load average {' '.join(f'{v:.1f}' for v in __import__('os').getloadavg())}"]
    rng = np.random.default_rng(0)
    for size in (144, 300):
        crop = np.ascontiguousarray(depth[H // 2 - size // 2 : H // 2 + size // 2, W // 2 - size // 2 : W // 2 + size // 2])
        per, med = {}, {}
        scene_incidence = incidence_angle(depth, F)  # training works it out once per scene and warps it to each crop
        B = np.array([[1.0, 0.0, -(W // 2 - size // 2)], [0.0, 1.0, -(H // 2 - size // 2)]])

        def sensor_step(m):
            theta = cv2.warpAffine(scene_incidence, B, (size, size), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            return apply_sensor(crop, m, rng, focal_px=F, incidence=theta)

        for name, m in SENSOR_MODELS.items():
            per[name] = _time(lambda m=m: sensor_step(m), reps)
            med[name] = _time.last_median
        torch.manual_seed(0)
        net = build("ggcnn").to(memory_format=torch.channels_last)
        opt = torch.optim.Adam(net.parameters(), 1e-3)
        x = (torch.rand(8, 1, size, size) * 2 - 1).contiguous(memory_format=torch.channels_last)
        y = torch.rand(8, 4, size, size) * 0.1

        def step():
            loss, _ = compute_loss(net(x), y)
            opt.zero_grad()
            loss.backward()
            opt.step()

        step_s = _time(step, max(reps // 2, 3))
        step_med = _time.last_median
        mean_crop, mean_med = float(np.mean(list(per.values()))), float(np.mean(list(med.values())))
        lines.append(
            f"crop {size}x{size}: sensor model ms per crop (the scene's incidence warped to the crop + apply_sensor, as training "
            f"runs it), fastest (median) of {reps}: " + ", ".join(f"{n} {1000 * s:.2f} ({1000 * med[n]:.2f})" for n, s in per.items())
        )
        lines.append(
            f"crop {size}x{size}: training step (batch 8, fp32 channels-last, {torch.get_num_threads()} threads) fastest {1000 * step_s:.1f} ms "
            f"(median {1000 * step_med:.1f}); sensor models for the batch {8000 * mean_crop:.1f} ms = {100 * 8 * mean_crop / step_s:.1f} % of a "
            f"step, fastest against fastest (medians: {100 * 8 * mean_med / step_med:.1f} %; target < 10 %)"
        )
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--picture", type=Path, help="write the picture of each sensor's view here (docs/sensors.png)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--reps", type=int, default=20)
    ap.add_argument("--threads", type=int, default=0, help="torch threads of the training step (0: all usable cores)")
    ap.add_argument("--skip-cost", action="store_true", help="only the picture")
    ap.add_argument("--record", action="store_true", help="write the figures into benchmarks/RESULTS.md")
    args = ap.parse_args(argv)
    depth = scene_depth()
    if args.picture:
        picture(depth, args.picture, args.seed)
        print(f"picture: {args.picture}")
    if args.skip_cost:
        return 0
    lines = cost(depth, args.reps, args.threads)
    for line in lines:
        print(line)
    if args.record:
        from results_md import record

        record("sensor models", lines)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
