"""Does each planner's best grasp leave the top-down Panda hand room in the carrier? (rendered scenes, no physics)

    .venv/bin/python benchmarks/bench_hand_room.py --dataset outputs/demo/dataset --models outputs/demo/model
    .venv/bin/python benchmarks/bench_hand_room.py --dataset D --models RUN_A RUN_B --scenes 200 --record

The closed-loop benchmark's commonest failure in bins is the hand meeting the carrier on the way down,
and its rounds are few and noisy. This counts that failure on hundreds of rendered scenes in a minute:
for the highest-point baseline and each trained model (the picking benchmark's ``ggcnn`` planner, mirror
images averaged) the top-1 grasp of every scene, planned on the exact depth with the carrier's contents as
the workspace, is checked with the labels' hand model (picking/hand_room_in_scenes.py): the share whose
hand touches no carrier pixel (``clear_of_carrier``), touches nothing seen (``executable``), and lies on a
target. Wilson 95 % intervals over scenes. Use scenes the models did not train on (another dataset, or
the validation scenes) for a fair figure; ``--record`` writes RESULTS.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))


def share_cell(count: int, of: int) -> str:
    from bingrasp.common.intervals import wilson_interval

    if of == 0:
        return "-"
    lo, hi = wilson_interval(count, of)
    return f"{100 * count / of:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--dataset", type=Path, required=True, help="a rendered dataset (its scenes/ folder is read)")
    ap.add_argument("--models", type=Path, nargs="*", default=[], help="trained model folders (model.json, model.pt)")
    ap.add_argument("--names", nargs="*", default=[], help="a name per model for the table (default: its folder)")
    ap.add_argument("--scenes", type=int, default=0, help="the first N scenes (0: all)")
    ap.add_argument("--record", action="store_true", help="write the table into benchmarks/RESULTS.md")
    ap.add_argument("--title", default="", help="what the RESULTS.md section compares (its name: 'hand room of the top-1 grasp: TITLE')")
    args = ap.parse_args(argv)
    if args.scenes < 0:
        ap.error(f"--scenes {args.scenes}: give a count of scenes, or 0 for all")

    from bingrasp.common.dataset_layout import DatasetError, scene_dirs
    from bingrasp.model.engine import set_threads
    from bingrasp.picking.ggcnn_planner import GGCNNPlanner
    from bingrasp.picking.hand_room_in_scenes import count_room
    from bingrasp.picking.planners import HighestPointPlanner

    try:
        folders = list(scene_dirs(args.dataset))
    except DatasetError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    folders = folders[: args.scenes or None]
    if not folders:
        print(f"error: {args.dataset} holds no scenes; give a dataset written by headless/generate.py", file=sys.stderr)
        return 2
    missing = [m for m in args.models if not (m / "model.json").is_file()]
    if missing:
        print(
            f"error: no trained model in {', '.join(map(str, missing))} (model.json missing); train one with bingrasp.model train",
            file=sys.stderr,
        )
        return 2
    if args.names and len(args.names) != len(args.models):
        print(f"error: --names gives {len(args.names)} names for {len(args.models)} models; give one per model or none", file=sys.stderr)
        return 2
    names = args.names or [str(m) for m in args.models]
    set_threads(2)
    planners = [("highest", HighestPointPlanner())] + [(n, GGCNNPlanner(m, margin_m=None)) for n, m in zip(names, args.models)]
    lines = [
        f"dataset {args.dataset}, {len(folders)} scenes; top-1 grasp per scene, exact depth, the carrier's contents as workspace",
        "",
        "| planner | proposed | clear of the carrier | executable (touches nothing) | on a target |",
        "|---|---|---|---|---|",
    ]
    print("\n".join(lines), flush=True)
    for name, planner in planners:
        c = count_room(planner, folders)
        cells = [share_cell(x, c.proposed) for x in (c.clear_of_carrier, c.executable, c.on_target)]
        lines.append(f"| {name} | {c.proposed} of {c.images} | " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
    for folder, reason in c.unreadable:  # the same scenes for every planner
        print(f"warning: skipped {folder}: {reason}", file=sys.stderr)
    if args.record:
        from results_md import record

        name = "hand room of the top-1 grasp" + (f": {args.title}" if args.title else "")
        print(f"written: {record(name, lines, command=sys.argv)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
