"""GG-CNN speed and accuracy parity on the CPU (or a GPU when present): prints its figures.

    .venv/bin/python benchmarks/bench_ggcnn.py                 # random weights for speed, trains a quick model for parity
    .venv/bin/python benchmarks/bench_ggcnn.py --model M --dataset D   # parity with your trained model
    .venv/bin/python benchmarks/bench_ggcnn.py --fused-parts --skip-accuracy  # also what each part of fused gives

Figures: inference ms per 300x300 image at batch 1 and images/s at batch 32 for each
backend beside plain eager fp32 (same run, ratios), the fp32 backends' largest output
difference from eager (must be < 1e-4), training images/s (network step alone and
with augmentation), and the rectangle-metric accuracy of each backend with trained
weights (reduced precision must stay within one point of fp32 eager).
Timings on a busy 2-core machine are pessimistic; compare ratios within one run.
The header names the CPU model and the instruction set oneDNN dispatches to (its own report, with the
convolution kernel it picked); ``--fused-parts`` times the fused backend with each of its parts switched off,
interleaved in one process (the C Winograd convt3, its folded heads, the C heads sum, the pre-packed weights),
so the table shows what each gives on this machine.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # a checkout without the editable install

from bingrasp.model.engine import BACKENDS, Predictor, set_threads  # noqa: E402
from bingrasp.model.networks import build, compute_loss  # noqa: E402


def _time(fn, reps: int, warmup: int = 3, best: bool = False) -> float:
    """Median seconds per call (``best``: the fastest call, what the code does when the machine is quiet)."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times) if best else statistics.median(times)


def onednn_isa() -> str:
    """oneDNN's own report of the ISA it dispatches to and the kernel it picks for a small fp32 convolution
    (its verbose output, read from file descriptor 1), e.g. 'oneDNN v3.13.3, ISA Intel AVX2, kernel brg_conv_fwd:avx2'."""
    import os

    x = torch.rand(1, 16, 24, 24).contiguous(memory_format=torch.channels_last)
    w = torch.rand(32, 16, 3, 3)
    with tempfile.TemporaryFile() as f:
        sys.stdout.flush()
        saved = os.dup(1)
        os.dup2(f.fileno(), 1)
        try:
            with torch.backends.mkldnn.verbose(torch.backends.mkldnn.VERBOSE_ON):
                torch.ops.mkldnn._convolution_pointwise(x, w, None, [1, 1], [1, 1], [1, 1], 1, "none", [], "")
        except (RuntimeError, AttributeError) as err:
            return f"oneDNN not usable: {err}"
        finally:
            os.dup2(saved, 1)
            os.close(saved)
        f.seek(0)
        lines = f.read().decode(errors="replace").splitlines()
    field = {"version": "", "isa": "", "kernel": ""}
    for line in lines:
        parts = line.split(",")
        if ",info,oneDNN" in line or ",info,oneDNN v" in line:
            field["version"] = next((p for p in parts if p.startswith("oneDNN")), "").split(" (")[0]
        elif ",info,cpu,isa:" in line:
            field["isa"] = line.split("isa:", 1)[1]
        elif ",exec,cpu,convolution," in line:
            field["kernel"] = parts[parts.index("convolution") + 1]
    return f"{field['version'] or 'oneDNN'}, ISA {field['isa'] or 'not reported'}, kernel {field['kernel'] or 'not reported'}"


def winograd_status() -> str:
    """Which code the fused backend's convt3 runs here: the C Winograd AVX2 + FMA path, or why not."""
    from bingrasp.model import winograd

    return "not built" if winograd.kernel() is None else "AVX2 + FMA path" if winograd.avx2() else "generic path only (not used)"


def bench_fused_parts(model, rounds: int):
    """The fused backend with each part switched off, interleaved (a round times every variant 5 times, in a
    rotating order), medians over rounds and the median ratio to the whole: what each part gives here."""
    from bingrasp.model import phase_sum
    from bingrasp.model.fast_ggcnn import FusedConv, fuse

    x = torch.from_numpy(np.random.default_rng(0).uniform(-1, 1, (1, 1, 300, 300)).astype(np.float32))
    native = phase_sum.kernel
    whole, unfolded, nowino, nosum, nopack, none = (fuse(model) for _ in range(6))
    unfolded.fold_heads = False  # Winograd convt3, then the heads' 1x1 convolution by oneDNN
    for f in (nowino, none):
        f.convt3.winograd = None  # convt3 by oneDNN's direct convolution, as before Winograd
    for f in (nopack, none):
        for m in f.modules():
            if isinstance(m, FusedConv):
                m._packed = m.weight  # the plain weight: reordered by oneDNN at every call, as before
    variants = {"fused": (whole, native), "heads not folded": (unfolded, native), "no Winograd": (nowino, native)}
    variants |= {"no C heads sum": (nosum, None), "plain weights": (nopack, native), "none of them": (none, None)}
    times = {k: [] for k in variants}
    with torch.inference_mode():
        ref = torch.cat(model(x), 1)
        diffs = {k: float((f.stacked(x) - ref).abs().max()) for k, (f, _) in variants.items()}
        for r in range(rounds + 1):
            names = list(variants)[r % len(variants) :] + list(variants)[: r % len(variants)]
            for name in names:
                f, kernel = variants[name]
                phase_sum.kernel = native if kernel is not None else (lambda: None)
                try:
                    runs = []
                    for _ in range(5):
                        t = time.perf_counter()
                        f.stacked(x)
                        runs.append(time.perf_counter() - t)
                finally:
                    phase_sum.kernel = native
                if r:  # round 0 warms up
                    times[name].append(1000 * statistics.median(runs))
    print(
        f"\nfused backend parts, 300x300, {torch.get_num_threads()} threads, {rounds} interleaved rounds "
        f"(C heads sum built: {native() is not None}; C Winograd convt3: {winograd_status()})"
    )
    print(f"  {'variant':16s} {'median ms':>10s} {'best':>8s} {'vs fused':>9s} {'max |diff| vs eager':>20s}")
    for name, ts in times.items():
        ratio = statistics.median(a / b for a, b in zip(ts, times["fused"]))
        print(f"  {name:16s} {statistics.median(ts):10.2f} {min(ts):8.2f} {ratio:8.3f}x {diffs[name]:20.2e}")


WAIT_CHILD = """
import statistics, sys, time, torch
from bingrasp.model.engine import keep_freed_memory, set_threads
from bingrasp.model.fast_ggcnn import fuse
from bingrasp.model.networks import build
keep_freed_memory(); set_threads(int(sys.argv[1])); torch.manual_seed(0)
f, x, ts = fuse(build("ggcnn").eval()), torch.rand(1, 1, 300, 300) * 2 - 1, []
with torch.inference_mode():
    for i in range(45):
        t = time.perf_counter(); f.stacked(x); ts.append(time.perf_counter() - t)
print(1000 * statistics.median(ts[5:]), 1000 * min(ts[5:]))
"""


def bench_wait_policies(threads: int, rounds: int):
    """The fused backend at batch 1 under each libgomp wait policy, one fresh process per run (libgomp reads
    OMP_WAIT_POLICY / GOMP_SPINCOUNT when torch loads it, so only a process's environment can set them),
    the policies interleaved round by round: median ms of 40 calls per process, medians over rounds."""
    import os
    import subprocess

    policies = {"unset": {}, "PASSIVE": {"OMP_WAIT_POLICY": "PASSIVE"}, "ACTIVE": {"OMP_WAIT_POLICY": "ACTIVE"}}
    policies["GOMP_SPINCOUNT=10000"] = {"GOMP_SPINCOUNT": "10000"}
    base = {k: v for k, v in os.environ.items() if k not in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT")}
    base["PYTHONPATH"] = os.pathsep.join([str(Path(__file__).resolve().parents[2]), base.get("PYTHONPATH", "")])
    runs = {k: [] for k in policies}
    for r in range(rounds):
        for name in list(policies)[r % len(policies) :] + list(policies)[: r % len(policies)]:
            cmd = [sys.executable, "-c", WAIT_CHILD, str(threads)]
            out = subprocess.run(cmd, env={**base, **policies[name]}, capture_output=True, text=True, check=True, timeout=600)
            runs[name].append([float(v) for v in out.stdout.split()[-2:]])
    print(f"\nfused backend under libgomp wait policies, 300x300, {threads} threads, {rounds} interleaved processes each")
    print(f"  {'policy':22s} {'median ms':>10s} {'best':>8s} {'vs unset':>9s}")
    for name, rs in runs.items():
        ratio = statistics.median(a[0] / b[0] for a, b in zip(rs, runs["unset"]))
        print(f"  {name:22s} {statistics.median(m for m, _ in rs):10.2f} {min(b for _, b in rs):8.2f} {ratio:8.3f}x")


def bench_inference(model, backends, reps: int, batch: int):
    x1 = np.random.default_rng(0).uniform(-1, 1, (1, 1, 300, 300)).astype(np.float32)
    xb = np.random.default_rng(1).uniform(-1, 1, (batch, 1, 300, 300)).astype(np.float32)
    ref1 = Predictor(model, "eager")(x1)
    rows = []
    for b in backends:
        try:
            p = Predictor(model, b)
        except Exception as err:  # e.g. onnx not installed
            print(f"  {b:14s} unavailable: {err}")
            continue
        ms = 1000 * _time(lambda: p(x1), reps)
        ms_best = 1000 * _time(lambda: p(x1), reps, warmup=0, best=True)
        ips = batch / _time(lambda: p(xb), max(reps // 5, 3), warmup=1)
        diff = float(np.abs(p(x1) - ref1).max())
        rows.append((b, ms, ips, diff, ms_best))
    eager_ms, eager_ips = rows[0][1], rows[0][2]
    print(
        f"\ninference, 300x300, {torch.get_num_threads()} threads ({'random' if not getattr(model, '_trained', False) else 'trained'} weights)"
    )
    print(
        f"  {'backend':14s} {'ms @ batch 1':>12s} {'(best)':>8s} {'speed-up':>9s} {'img/s @ ' + str(batch):>12s} {'speed-up':>9s} {'max |diff| vs eager':>20s}"
    )
    for b, ms, ips, diff, ms_best in rows:
        note = "" if b == "eager" else ("  ok (< 1e-4)" if diff < 1e-4 else "  (reduced precision)" if b == "bf16" else "  MISMATCH")
        print(f"  {b:14s} {ms:12.2f} {ms_best:8.2f} {eager_ms / ms:8.2f}x {ips:12.1f} {ips / eager_ips:8.2f}x {diff:20.2e}{note}")
    best = min(rows, key=lambda r: r[1])
    print(
        f"  fastest at batch 1 (median): {best[0]} {best[1]:.2f} ms (target <= 10 ms: {'met' if best[1] <= 10 else 'not met'}); "
        f"medians suffer most from other load on the cores, the best call shows the quiet-machine figure"
    )
    return rows


def bench_training(network: str, steps: int, dataset: Path | None):
    print(f"\ntraining, batch 8 of 300x300 crops, {torch.get_num_threads()} threads")
    x = torch.rand(8, 1, 300, 300) * 2 - 1
    y = torch.rand(8, 4, 300, 300) * 0.1
    for name, cl, bf16 in (("eager fp32", False, False), ("channels-last fp32", True, False), ("bf16 autocast, channels-last", True, True)):
        torch.manual_seed(0)
        model = build(network)
        if cl:
            model = model.to(memory_format=torch.channels_last)
        opt = torch.optim.Adam(model.parameters(), 1e-3)
        xx = x.contiguous(memory_format=torch.channels_last) if cl else x

        def step():
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
                out = model(xx)
            loss, _ = compute_loss(out, y)
            opt.zero_grad()
            loss.backward()
            opt.step()

        s = _time(step, steps, warmup=2)
        print(f"  {name:30s} {8 / s:8.1f} img/s (network step only)")
    if dataset is not None:
        from bingrasp.model.augment import AugmentConfig, make_sample
        from bingrasp.model.data import GraspFilter, SceneCache, list_scenes
        from bingrasp.model.depth_io import Normaliser

        infos = list_scenes(dataset)
        cache = SceneCache(infos, GraspFilter())
        rng = np.random.default_rng(0)
        cfg, norm = AugmentConfig(), Normaliser()
        for s in infos:
            cache.get(s.scene_id)
        t = time.perf_counter()
        n = 64
        for i in range(n):
            make_sample(cache.get(infos[i % len(infos)].scene_id), rng, cfg, norm, 150.0)
        per = (time.perf_counter() - t) / n
        print(f"  augmentation + target maps: {1000 * per:.1f} ms per crop ({1 / per:.0f} crops/s, single thread)")


def bench_accuracy(model_dir: Path, dataset: Path, backends):
    from bingrasp.model.checkpoint import load_model
    from bingrasp.model.data import GraspFilter, SceneCache, list_scenes
    from bingrasp.model.depth_io import Normaliser
    from bingrasp.model.evaluate import evaluate_scenes
    from bingrasp.model.metric import accuracy
    from bingrasp.model.postprocess import PostprocessConfig
    from bingrasp.model.splits import read_split

    model, meta = load_model(model_dir)
    split = read_split(model_dir)
    infos = list_scenes(dataset)
    cache = SceneCache(infos, GraspFilter(quality_target=meta["train"].get("quality_target", "one")))
    ids = [s.scene_id for s in infos]
    held_scenes = [s.scene_id for s in infos if set(s.objects) & set(split["heldout_objects"])]
    post = PostprocessConfig(**{**meta["postprocess"], "top_k": 5})
    norm = Normaliser(meta["normalisation"]["mode"], meta["normalisation"].get("offset_m", 0.0))
    print(f"\naccuracy with trained weights ({model_dir}), all {len(ids)} scenes of {dataset}; held-out objects {split['heldout_objects']}")
    print(f"  {'backend':14s} {'image top-1':>11s} {'image top-5':>11s} {'object top-1':>12s} {'same top-1 result':>17s}")
    ref_top = None
    for b in backends:
        try:
            p = Predictor(model, b)
        except Exception as err:
            print(f"  {b:14s} unavailable: {err}")
            continue
        common = dict(normaliser=norm, width_scale=meta["width_scale_px"], post=post)
        img = evaluate_scenes(p, cache, ids, **common)
        obj = evaluate_scenes(p, cache, held_scenes, heldout_objects=split["heldout_objects"], image_wise=False, **common)
        tops = [r.matched[:1] for r in img.image_wise]
        if ref_top is None:
            ref_top, ref_acc = tops, accuracy(img.image_wise, 1)
        same = np.mean([a == b for a, b in zip(tops, ref_top)])
        acc1 = accuracy(img.image_wise, 1)
        o1 = accuracy(obj.object_wise, 1) if obj.object_wise else float("nan")
        print(
            f"  {b:14s} {100 * acc1:10.1f}% {100 * accuracy(img.image_wise, 5):10.1f}% {100 * o1:11.1f}% {100 * same:16.1f}%"
            f"   (top-1 {100 * (acc1 - ref_acc):+.1f} points vs eager)"
        )


class _Tee:
    """stdout that also keeps what was written (for RESULTS.md)."""

    def __init__(self, stream):
        self.stream, self.parts = stream, []

    def write(self, text):
        self.parts.append(text)
        return self.stream.write(text)

    def flush(self):
        self.stream.flush()


def main(argv=None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if "--record" not in args:
        return _main(args)
    import contextlib

    tee = _Tee(sys.stdout)
    with contextlib.redirect_stdout(tee):
        rc = _main(args)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from results_md import record

    record(args[args.index("--record") + 1], "".join(tee.parts).splitlines())
    return rc


def _main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--network", default="ggcnn", choices=["ggcnn", "ggcnn2"])
    ap.add_argument("--room-head", action="store_true", help="time the network with its room head (model/networks.py RoomNet)")
    ap.add_argument("--threads", default="1,0", help="comma-separated thread counts for the inference table (0: all usable cores)")
    ap.add_argument("--reps", type=int, default=20)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument(
        "--backends", default=",".join(BACKENDS), help="comma-separated inference backends to time (eager first: the reference)"
    )
    ap.add_argument("--record", default="", help="also write what is printed into this section of benchmarks/RESULTS.md")
    ap.add_argument("--train-steps", type=int, default=6)
    ap.add_argument("--model", type=Path, help="trained model folder for the accuracy parity")
    ap.add_argument("--dataset", type=Path, help="dataset for the parity (default: the model's)")
    ap.add_argument("--train-seconds", type=float, default=90.0, help="without --model: train a quick model this long for the parity")
    ap.add_argument("--skip-accuracy", action="store_true")
    ap.add_argument("--fused-parts", action="store_true", help="also time the fused backend with each of its parts switched off")
    ap.add_argument("--parts-rounds", type=int, default=20, help="interleaved rounds for --fused-parts")
    ap.add_argument("--wait-policies", type=int, default=0, metavar="ROUNDS", help="also time fused under libgomp wait policies")
    args = ap.parse_args(argv)
    from bingrasp.model.engine import cpu_description, cpu_threads, default_backend, keep_freed_memory

    # the fused backend sets this process-wide when it is built: set it first so every backend is timed alike
    kept = keep_freed_memory()
    print(
        f"{cpu_description()}; default inference backend here: {default_backend('cpu')}; load average "
        f"{' '.join(f'{v:.1f}' for v in __import__('os').getloadavg())}; glibc keeps freed memory: {kept}"
    )
    print(
        f"torch {torch.__version__}, {cpu_threads()} usable cores, oneDNN: {torch.backends.mkldnn.is_available()}, "
        f"GPU: {torch.cuda.get_device_name(0) if torch.cuda.is_available() else 'none'} (the figures below are CPU)"
    )
    print(f"{onednn_isa()}; OMP_WAIT_POLICY {__import__('os').environ.get('OMP_WAIT_POLICY', 'unset')}")
    print(f"fused backend's C Winograd convt3: {winograd_status()}")
    torch.manual_seed(0)
    model = build(args.network, room_head=args.room_head).eval()
    print(f"network {args.network}{' with its room head' if args.room_head else ''}")
    counts = []
    for t in (int(v) for v in args.threads.split(",")):
        n = t if t > 0 else cpu_threads()
        if n not in counts:
            counts.append(n)
    for n in counts:
        set_threads(n)
        bench_inference(model, [b for b in args.backends.split(",") if b], args.reps, args.batch)
        if args.fused_parts and args.network == "ggcnn":
            bench_fused_parts(model, args.parts_rounds)
        if args.wait_policies and args.network == "ggcnn":
            bench_wait_policies(n, args.wait_policies)
    n = set_threads(counts[-1])
    with tempfile.TemporaryDirectory(prefix="bench_ggcnn_") as tmp:
        dataset = args.dataset
        if dataset is None and (args.model is None or not args.skip_accuracy):
            from bingrasp.scene.synthetic import make_dataset, top_down_plane

            dataset = make_dataset(Path(tmp) / "ds", top_down_plane(scenes=14, seed=0)) if args.model is None else None
        if args.train_steps > 0:  # 0: no training table
            bench_training(args.network, args.train_steps, dataset)
        if args.skip_accuracy:
            return 0
        model_dir = args.model
        if model_dir is None:
            from bingrasp.model.config import load_config
            from bingrasp.model.train import train

            model_dir = Path(tmp) / "model"
            print(f"\ntraining a quick model for the parity check ({args.train_seconds:.0f} s) ...")
            train(
                dataset,
                model_dir,
                load_config("quick", None, {"network": args.network, "time_limit_s": args.train_seconds, "epochs": 40, "threads": n}),
                progress=False,
            )
        if dataset is None:
            import json

            dataset = Path(json.loads((model_dir / "model.json").read_text())["dataset"])
        bench_accuracy(model_dir, dataset, ["eager", "channels_last", "fused", "bf16", "torchscript", "onnx"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
