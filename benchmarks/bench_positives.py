"""How many positives each label choice leaves in a dataset, and what the "executable" hand check costs.

    .venv/bin/python benchmarks/bench_positives.py DATASET [DATASET ...]

Prints, per dataset, the grasps that pass ``--positives`` reachable, top_down and
executable (model/data.py), the share of reachable grasps a top-down hand can execute,
and the seconds per scene that reading with the executable check takes against plain
reading (ratio). A few seconds for 72 scenes on 2 cores.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT.parent))

from bingrasp.common.dataset_layout import DatasetError  # noqa: E402
from bingrasp.model.data import GraspFilter, list_scenes, load_scene  # noqa: E402
from bingrasp.scene.hand_room import executable_top_down  # noqa: E402


def count(dataset: Path) -> None:
    infos = list_scenes(dataset)
    totals, seconds = {"reachable": 0, "top_down": 0, "executable": 0, "reachable and executable": 0}, {}
    for mode in ("reachable", "top_down", "executable"):
        start = time.perf_counter()
        for info in infos:
            scene = load_scene(info.folder, GraspFilter(positives=mode), with_mask=False)
            totals[mode] += len(scene.rects)
            if mode == "reachable":
                totals["reachable and executable"] += sum(executable_top_down(scene.depth, scene.K, *r[:4]) for r in scene.rects)
        seconds[mode] = (time.perf_counter() - start) / len(infos)
    print(f"{dataset}: {len(infos)} scenes")
    for name, n in totals.items():
        print(f"  {name:<26} {n:6d} grasps ({n / len(infos):5.1f} per scene)")
    share = totals["reachable and executable"] / max(totals["reachable"], 1)
    print(f"  reachable grasps a top-down hand can execute: {100 * share:.0f} %")
    print(
        f"  reading: {1000 * seconds['top_down']:.0f} ms/scene plain, {1000 * seconds['executable']:.0f} ms/scene with the hand check "
        f"(ratio {seconds['executable'] / max(seconds['top_down'], 1e-9):.2f})"
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("datasets", nargs="+", type=Path, metavar="DATASET", help="dataset folders written by headless/generate.py")
    args = parser.parse_args(argv)
    failed = []
    for dataset in args.datasets:
        try:
            count(dataset)
        except DatasetError as exc:
            print(f"skipped: {exc}", file=sys.stderr)
            failed.append(dataset)
    if failed:
        sys.exit(f"{len(failed)} of {len(args.datasets)} datasets could not be read: {', '.join(map(str, failed))}")


if __name__ == "__main__":
    main()
