"""Distractors as negatives: does a network trained so propose fewer grasps on distractors than one trained without?

    .venv/bin/python benchmarks/bench_distractors.py --dataset /tmp/dfinal/dataset --work /tmp/bd --seeds 0 1 --record
    .venv/bin/python benchmarks/bench_distractors.py --modes negative ignore masked --dataset D --work W
    .venv/bin/python benchmarks/bench_distractors.py --models RUN_NEGATIVE RUN_IGNORE      # trained model folders

For each seed GG-CNNs are trained on the same dataset, preset and seed (so the same split and initial weights),
differing only in ``train.distractors`` (model/data.py): ``negative`` (no grasp whose painted region covers a
distractor pixel teaches, so the network learns quality 0 there), ``ignore`` (those grasps kept: few, distractors
carry no labels, so their pixels stay negatives), ``masked`` (distractor pixels out of the loss: the network is told
nothing about them, as one trained without distractors). The first of ``--modes`` is the reference. A finished
training in ``--work`` (``{mode}_s{seed}``) is reused. Then on the validation scenes and, apart, on the scenes holding held-out
objects (mostly training images: the objects are new, the scenes are not) each network's top-1 and top-k grasps (no
quality threshold) are classed by the instance under the centre pixel (model/landing.py): target, distractor,
carrier, packaging, background. Shares with Wilson 95 % intervals; the top-k grasps of one image are not
independent, so their intervals are too narrow. The difference of the distractor share (other mode - reference) with
Newcombe's interval; "pixels" is the chance level (share of the image's pixels). ``--record`` writes RESULTS.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # a checkout without the editable install
sys.path.insert(0, str(Path(__file__).resolve().parent))

MODES = ("negative", "ignore")  # the default --modes
SHORT = {"target": "target", "distractor": "distr.", "carrier": "carrier", "packaging": "pack.", "background": "bg"}


def train_pair(dataset: Path, work: Path, preset: str, seed: int, extra: dict, modes) -> tuple[dict[str, Path], list[str]]:
    """The model folders of ``seed``, one per mode (trained here unless finished in ``work``), and a line per training."""
    from bingrasp.model.config import load_config
    from bingrasp.model.train import train

    folders, lines = {}, []
    for mode in modes:
        out = work / f"{mode}_s{seed}"
        cfg = load_config(preset, overrides={**extra, "seed": seed, "distractors": mode})
        t = time.perf_counter()
        report = train(dataset, out, cfg, progress=False)
        how = "reused" if report["skipped"] else f"trained in {time.perf_counter() - t:.0f} s"
        folders[mode] = out
        lines.append(f"seed {seed} {mode}: {out} ({how})")
    return folders, lines


def describe(folder: Path) -> str:
    """The trained model's mode, seed, chosen epoch and its validation IoU figures, from model.json."""
    meta = json.loads((folder / "model.json").read_text())
    m, t = meta["metrics"], meta["train"]
    pct = lambda v: "n/a" if v is None else f"{100 * v:.1f} %"  # noqa: E731
    return (
        f"{t.get('distractors', 'negative (older run)')} seed {t['seed']} ({folder}): epoch {meta['epoch'] + 1}, IoU val top-1 "
        f"{pct(m.get('val_top1'))} top-{t['top_k']} {pct(m.get('val_topk'))} of {m.get('val_images')}, held-out objects top-1 "
        f"{pct(m.get('heldout_top1'))} of {m.get('heldout_images')}"
    )


def count_pair(folders: dict[str, Path], dataset: Path | None, top_k: int, backend: str) -> tuple[dict, dict]:
    """{set: {mode: Landings}} on the validation and held-out-object scenes of the pair's (shared) split, and the scene counts."""
    from bingrasp.model.data import list_scenes
    from bingrasp.model.depth_io import Normaliser
    from bingrasp.model.landing import count_landings
    from bingrasp.model.predict import load_predictor
    from bingrasp.model.splits import read_split

    splits = {m: read_split(f) for m, f in folders.items()}
    a = next(iter(splits.values()))
    if any((b["val_scenes"], b["heldout_objects"]) != (a["val_scenes"], a["heldout_objects"]) for b in splits.values()):
        raise SystemExit(f"error: {', '.join(map(str, folders.values()))} have different splits; train them with the same seed")
    out = {"val": {}, "heldout": {}}
    for mode, folder in folders.items():
        predictor, meta, post = load_predictor(folder, backend, "cpu", top_k)
        data = dataset or Path(meta["dataset"])
        infos = {s.scene_id: s for s in list_scenes(data)}
        sets = {
            "val": [infos[s].folder for s in a["val_scenes"] if s in infos],
            "heldout": [s.folder for s in infos.values() if set(s.objects) & set(a["heldout_objects"])],
        }
        norm = Normaliser(meta["normalisation"]["mode"], meta["normalisation"].get("offset_m", 0.0))
        for name, scene_folders in sets.items():
            out[name][mode] = count_landings(
                predictor,
                scene_folders,
                normaliser=norm,
                width_scale=meta["width_scale_px"],
                post=post,
                heldout_objects=a["heldout_objects"],
                top_k=top_k,
            )
    return out, {"heldout_objects": a["heldout_objects"]}


def distinct_names(folders) -> list[str]:
    """The shortest trailing parts of each folder's path that tell them apart (``a/model``, ``b/model``)."""
    if len({Path(f).resolve() for f in folders}) < len(folders):
        raise SystemExit(f"error: a model folder is given twice: {', '.join(map(str, folders))}")
    parts = [Path(f).absolute().parts for f in folders]  # as given: a link keeps the name it was given by
    for k in range(1, max(map(len, parts)) + 1):
        names = ["/".join(p[-k:]) for p in parts]
        if len(set(names)) == len(names):
            return names
    raise AssertionError("distinct paths have distinct names")


def share_text(land, which: str) -> str:
    parts = []
    for cls in SHORT:
        c, n, p, lo, hi = land.share(which, cls)
        parts.append(f"{SHORT[cls]} {c}/{n} {100 * p:.1f} [{100 * lo:.1f}, {100 * hi:.1f}]")
    return ", ".join(parts)


def set_lines(name: str, by_mode: dict, top_k: int) -> list[str]:
    """The printed figures of one scene set: each network's shares, the chance level and the distractor difference."""
    from bingrasp.common.intervals import difference_interval

    modes = list(by_mode)
    neg = by_mode[modes[0]]
    lines = [
        f"{name}: {neg.images} images; pixels (chance level): "
        + ", ".join(f"{SHORT[c]} {100 * s / max(neg.images, 1):.1f} %" for c, s in neg.pixels.items())
    ]
    for mode in modes:
        land = by_mode[mode]
        lines.append(f"  {mode:8s} top-1 %: {share_text(land, 'top1')}; on held-out objects {land.heldout_top1}")
        lines.append(
            f"  {mode:8s} top-{top_k} %: {share_text(land, 'topk')}; on held-out objects {land.heldout_topk}; not proposed {land.not_proposed}"
        )
    for other in modes[1:]:
        for which, label in (("top1", "top-1"), ("topk", f"top-{top_k}")):
            (a, n), (b, m) = by_mode[other].share(which, "distractor")[:2], neg.share(which, "distractor")[:2]
            d, lo, hi = difference_interval(a, n, b, m)
            lines.append(f"  on a distractor, {label}: {other} - {modes[0]} {100 * d:+.1f} points [{100 * lo:+.1f}, {100 * hi:+.1f}]")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", type=Path, help="dataset with distractors (default with --models: the one each model was trained on)")
    ap.add_argument("--work", type=Path, default=Path("runs/distractors"), help="folder of the trainings ({mode}_s{seed})")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0], help="training seeds, one pair of networks each")
    ap.add_argument("--preset", default="quick", help="training preset (model/config.py)")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="further [train] settings, the same for both networks")
    ap.add_argument("--modes", nargs="+", default=list(MODES), help="train.distractors modes to train and compare, the reference first")
    ap.add_argument("--models", type=Path, nargs="+", help="trained model folders instead of training (the reference first)")
    ap.add_argument("--top-k", type=int, default=5)
    ap.add_argument("--backend", default="fused", help="inference backend (model/engine.py)")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--label", default="", help="name of this run in the output and RESULTS.md")
    ap.add_argument("--record", action="store_true", help="write the figures into benchmarks/RESULTS.md")
    ap.add_argument("--json", type=Path, help="write the counts as JSON")
    args = ap.parse_args(argv)
    if not args.models and args.dataset is None:
        ap.error("give --dataset to train on, or --models NEGATIVE IGNORE")
    if len(args.models or args.modes) < 2:
        ap.error("compare at least two: --modes A B [C ...] or --models A B [C ...]")

    import torch  # noqa: F401  (loaded first, so the ISA line names torch's capability)
    from results_md import isa

    from bingrasp.model.engine import cpu_description, set_threads

    set_threads(args.threads)
    extra = dict(kv.split("=", 1) for kv in args.set)
    pairs, lines = [], [f"{cpu_description()}; CPU flags {isa()}; backend {args.backend}"]
    if args.models:
        pairs.append(
            {
                f"{json.loads((m / 'model.json').read_text())['train'].get('distractors', 'negative')} ({name})": m
                for m, name in zip(args.models, distinct_names(args.models))
            }
        )
    else:
        lines.append(f"dataset {args.dataset}, preset {args.preset}{', ' + ' '.join(args.set) if args.set else ''}, seeds {args.seeds}")
        for seed in args.seeds:
            folders, trained = train_pair(args.dataset, args.work, args.preset, seed, extra, args.modes)
            pairs.append(folders)
            lines += trained
    pooled, record = {}, []
    for folders in pairs:
        counts, info = count_pair(folders, args.dataset, args.top_k, args.backend)
        lines += [describe(f) for f in folders.values()]
        lines.append(f"held-out objects {info['heldout_objects']}")
        for name, label in (("val", "validation scenes"), ("heldout", "held-out-object scenes")):
            lines += set_lines(label, counts[name], args.top_k)
            for mode, land in counts[name].items():
                pooled[(name, mode)] = pooled[(name, mode)].merged(land) if (name, mode) in pooled else land
        record.append(
            {"models": {m: str(f) for m, f in folders.items()}, **{n: {m: c.to_dict() for m, c in v.items()} for n, v in counts.items()}}
        )
    if len(pairs) > 1:
        lines.append(f"all {len(pairs)} seeds pooled:")
        for name, label in (("val", "validation scenes"), ("heldout", "held-out-object scenes")):
            lines += set_lines(label, {m: pooled[(name, m)] for m in pairs[0]}, args.top_k)
    for line in lines:
        print(line)
    if args.json:
        from bingrasp.common.atomic import write_json_atomic

        write_json_atomic(args.json, {"top_k": args.top_k, "pairs": record})
    if args.record:
        from results_md import record as write_results

        write_results(f"distractors{': ' + args.label if args.label else ''}", lines)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
