"""``python -m bingrasp.picking bench``: closed-loop picking with GG-CNN and two baselines.

Every planner faces the same scenes (fixed by ``--seed``): for each mode ("pile",
"packed") and round, the carrier is filled with held-out objects (pybullet_data's
random_urdfs ending in 0 and primitives of new sizes) and emptied by the planner.
``--bins scene`` (default) draws the carrier, the layout and the camera height with the
scene sampler, as the training bins are drawn (sim/picking/plan_view.py); ``--bins
classic`` keeps the benchmark's own carrier, heap and packed rows (sim/picking/world.py).
In scene bins ``--clutter plan`` (default) also builds the plan's packaging material and
the distractors inside the carrier (not scored; a grasp that carries one out is a failure,
"picked clutter"); ``--clutter none`` leaves them out, as the scene bins were before.
Depth comes from PyBullet's renderer with the intrinsics of the training dataset
(``--dataset``) or ``--intrinsics fx,fy,cx,cy,width,height``. Every planner's grasp is
executed by the same hand (force-guarded descent, close, lift); a planner named with
``+clearance`` first checks its proposals against the depth image for room for the hand.
results.md also counts what happened to the attempts (picked, hand hit the carrier,
landed on an object, closed on nothing, slipped on lift, picked clutter, closed on clutter, ...) and why rounds ended.
"""

from __future__ import annotations

import argparse
import os
import time
from collections import Counter
from dataclasses import replace
from pathlib import Path

from tqdm import tqdm

from ..common.camera import Intrinsics
from ..common.dataset_layout import load_annotation, scene_dirs
from ..common.seeding import derive_rng
from ..scene.hand_room import TopDownExecution
from ..scene.sensor_presets import SENSOR_NAMES
from .figures import RoundResult, markdown_table, paired_table, summarise
from .planners import HighestPointPlanner, RandomForegroundPlanner
from .planning import CameraPlanner
from .report import (
    EXACT_DEPTH,
    attempts_picture,
    choose_panels,
    example_attempts,
    outcome_table,
    write_results,
)
from .rounds import RoundJob, RoundSpec, run_rounds


def intrinsics_from_dataset(dataset: Path) -> dict:
    """fx, fy, cx, cy, width, height of the first scene of a bingrasp dataset."""
    dirs = scene_dirs(dataset)
    if not dirs:
        raise SystemExit(f"{dataset}: no complete scene to read the camera intrinsics from")
    return Intrinsics.from_camera(load_annotation(dirs[0])["camera"]).as_dict()


def parse_intrinsics(text: str) -> dict:
    """--intrinsics fx,fy,cx,cy,width,height (pixels) or a JSON file with K, width and height."""
    try:
        return Intrinsics.parse(text, need_size=True).as_dict()
    except ValueError as exc:
        raise SystemExit(f"--intrinsics: {exc}") from None


CLEARANCE = "+clearance"


def build_planners(names, checkpoint, offset_m, flips: bool = True):
    """Camera planners by name: ggcnn, random, highest, each optionally with ``+clearance``.

    ``+clearance`` (picking/planning.py, picking/clearance.py): the planner's proposals are
    checked against the depth image for room for the Panda hand, the first that fits is
    executed, and the pads go only as deep as the fingertips stay clear; a GG-CNN with a room head
    then proposes by quality alone (the check decides the room).
    """
    from ..sim.gripper import PANDA
    from .clearance import HandShape

    planners = {}
    for name in names:
        base, _, suffix = name.partition("+")
        if suffix not in ("", CLEARANCE[1:]):
            raise SystemExit(f"planner {name!r}: the only suffix is {CLEARANCE!r}")
        hand = HandShape.from_gripper(PANDA) if suffix else None
        if base == "ggcnn":
            if not checkpoint:
                raise SystemExit("planner 'ggcnn' needs --checkpoint (a model trained with python -m bingrasp.model train)")
            from .ggcnn_planner import GGCNNPlanner

            pixel = GGCNNPlanner(checkpoint, flips=flips, hand_checked=hand is not None)  # the check, not the room head, ranks the room
        elif base == "random":
            pixel = RandomForegroundPlanner()
        elif base == "highest":
            pixel = HighestPointPlanner()
        else:
            raise SystemExit(f"unknown planner {name!r}; choose from ggcnn, random, highest (each may end in {CLEARANCE})")
        planners[name] = CameraPlanner(pixel, TopDownExecution(grasp_depth_m=offset_m), name, hand=hand)
    return planners


def scene_bins(args):
    """The --bins choice: None for the classic world, else the scene sampler's bins (plan_view.SceneBins).

    The bins are drawn from ``--scene-config``, else the training dataset's resolved config
    (``--dataset``/config.toml), else the "shallow" scene preset (what the demo renders for training).
    """
    if args.bins == "classic":
        return None
    from ..common.config_fields import ConfigError
    from ..sim.picking.plan_bins import DEFAULT_SCENE_PRESET, load_scene_config
    from ..sim.picking.plan_view import SceneBins

    path = args.scene_config or (
        Path(args.dataset) / "config.toml" if args.dataset and (Path(args.dataset) / "config.toml").is_file() else None
    )
    try:
        config = load_scene_config(path)
    except ConfigError as exc:
        raise SystemExit(f"--bins scene: {exc}") from None
    if config.carrier.source != "procedural":
        raise SystemExit(
            f"--bins scene: {path}: only the procedural carrier is built in PyBullet; use --bins classic or [carrier] source = 'procedural'"
        )
    return SceneBins(config, source=str(path) if path else f"scene preset {DEFAULT_SCENE_PRESET}", clutter=args.clutter)


def bench(args) -> int:
    from ..sim.picking.world import PickingConfig

    config = PickingConfig(depth_noise_m=args.depth_noise, dropout=args.dropout, sensor=args.sensor or "")
    if args.dataset:
        config = replace(config, **intrinsics_from_dataset(Path(args.dataset)))
    elif args.intrinsics:
        config = replace(config, **parse_intrinsics(args.intrinsics))
    planners = build_planners(args.planners, args.checkpoint, args.grasp_depth, args.ggcnn_flips)
    bins = scene_bins(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results, examples = {}, {}
    start = time.monotonic()
    spec = RoundSpec(config, bins, tuple(planners), args.checkpoint, args.grasp_depth, args.ggcnn_flips, args.seed, args.objects)
    jobs = [RoundJob(pname, mode, i) for pname in planners for mode in args.modes for i in range(args.rounds)]
    total = len(jobs)
    group_rounds, reasons, group_start = [], Counter(), time.monotonic()
    with tqdm(total=total, desc="picking rounds", unit="round") as bar:
        for job, log in zip(jobs, run_rounds(spec, jobs, args.workers, planners)):
            group_rounds.append(RoundResult(log.placed, len(log.attempts), log.successes, log.removed))
            reasons.update(a.reason for a in log.attempts)
            reasons.update([f"round ended: {log.end_reason}"])
            example_attempts(examples, f"{job.planner} {job.mode}", log.attempts)
            bar.set_postfix_str(f"{job.planner}/{job.mode}: {log.removed}/{log.placed} picked")
            bar.update(1)
            if job.round_index == args.rounds - 1:  # the group's last round: its figures
                key = (job.planner, job.mode)
                results[key] = summarise(group_rounds, derive_rng(args.seed, "bootstrap", *key))
                results[key]["outcomes"] = dict(sorted(reasons.items()))
                results[key]["seconds_per_round"] = (time.monotonic() - group_start) / args.rounds
                group_rounds, reasons, group_start = [], Counter(), time.monotonic()
    meta = {
        "seed": args.seed,
        "rounds": args.rounds,
        "objects_per_round": args.objects,
        "modes": args.modes,
        "checkpoint": str(args.checkpoint) if args.checkpoint else None,
        "ggcnn_flips": args.ggcnn_flips,
        "depth_noise_m": args.depth_noise,
        "sensor": args.sensor or EXACT_DEPTH,
        "intrinsics": {k: getattr(config, k) for k in ("fx", "fy", "cx", "cy", "width", "height")},
        "seconds": time.monotonic() - start,
        "bins": args.bins,
        "clutter": args.clutter,
        "workers": args.workers,
        "scene_bins": bins.describe() if bins is not None else None,
    }
    meta["seconds_per_round"] = meta["seconds"] / total
    paired = paired_table(results, derive_rng(args.seed, "bootstrap", "paired"))
    write_results(out, results, meta, paired)
    attempts_picture(out / "attempts.png", choose_panels(examples), config.K)
    print(markdown_table(results))
    print(paired)
    print(outcome_table(results))
    groups = ", ".join(f"{p}/{m} {s['seconds_per_round']:.1f}" for (p, m), s in results.items())
    print(
        f"bins: {args.bins}, clutter: {args.clutter}, {meta['seconds_per_round']:.2f} s per round, wall clock over {args.workers} "
        f"worker(s) ({total} rounds; per planner and mode: {groups})"
    )
    print(f"results: {out / 'results.md'}  pictures: {out / 'attempts.png'}")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bingrasp.picking", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    b = sub.add_parser("bench", help="run the closed-loop picking benchmark")
    b.add_argument("--checkpoint", help="GG-CNN checkpoint (model.pt from python -m bingrasp.model train)")
    b.add_argument(
        "--planners",
        nargs="+",
        default=["ggcnn" + CLEARANCE, "random", "highest"],
        help=f"ggcnn, random, highest; '{CLEARANCE}' adds the hand clearance check (default: %(default)s)",
    )
    b.add_argument("--modes", nargs="+", default=["pile", "packed"], choices=["pile", "packed"])
    b.add_argument("--rounds", type=int, default=10)
    b.add_argument("--objects", type=int, default=5, help="objects per round")
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--dataset", help="read the camera intrinsics from this bingrasp dataset (the training data)")
    b.add_argument("--intrinsics", help="fx,fy,cx,cy,width,height (pixels) instead of --dataset")
    b.add_argument("--depth-noise", type=float, default=0.0, help="std of depth noise in metres (0: ideal sensor)")
    b.add_argument("--dropout", type=float, default=0.0, help="share of depth pixels lost (0..1)")
    b.add_argument(
        "--sensor",
        choices=SENSOR_NAMES,
        help="read each rendered depth image as this sensor model does (shadows, dropout, noise; scene/sensor_models.py); "
        "default: the exact depth",
    )
    b.add_argument(
        "--grasp-depth",
        type=float,
        default=TopDownExecution().grasp_depth_m,
        help="grasp centre below the seen surface (m); +clearance planners go only as deep as the fingers fit (default: %(default)s)",
    )
    b.add_argument(
        "--ggcnn-flips",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="average the GG-CNN's heads over the depth image and its three mirror images (test-time augmentation; default: on)",
    )
    b.add_argument(
        "--bins",
        choices=["scene", "classic"],
        default="scene",
        help="scene: carriers and layouts drawn by the scene sampler, as the training bins are; classic: the benchmark's own "
        "560 x 360 x 120 mm carrier, heap and packed rows (reproduces earlier figures) (default: %(default)s)",
    )
    b.add_argument(
        "--scene-config",
        help="scene config TOML the scene bins are drawn from (default: the --dataset's config.toml, else the shallow scene preset)",
    )
    b.add_argument(
        "--clutter",
        choices=["plan", "none"],
        help="scene bins: plan builds the plan's packaging and the distractors inside the carrier (not scored; a grasp that "
        "carries one out fails as 'picked clutter'); none leaves them out, as before (default: plan; classic bins: none)",
    )
    b.add_argument(
        "--workers",
        type=int,
        default=1,
        help="processes the rounds are shared by, each with its own PyBullet world and one torch thread; the figures do not "
        f"depend on it (default: %(default)s; this machine has {len(os.sched_getaffinity(0))} usable cores)",
    )
    b.add_argument("--out", default="outputs/picking")
    args = parser.parse_args(argv)
    if args.rounds < 1 or args.objects < 1 or args.workers < 1:
        parser.error("--rounds, --objects and --workers must be at least 1")
    if args.bins == "classic" and args.clutter == "plan":
        parser.error("--clutter plan needs --bins scene: the classic world has no scene plan")
    args.clutter = args.clutter or ("plan" if args.bins == "scene" else "none")
    return bench(args)
