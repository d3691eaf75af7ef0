"""The command line of headless/generate.py: options, shards, the scene loop with a progress bar."""

from __future__ import annotations

import argparse
import os
import sys
import time
import traceback
from pathlib import Path

from ..common.config_fields import ConfigError
from ..common.library import LibraryError
from ..scene.builtin_library import ensure_builtin_library
from ..scene.config import RENDER_PRESETS, SCENE_PRESETS, load_config


def parse_shard(text: str) -> tuple[int, int]:
    """``I/K`` -> (I, K) with 0 <= I < K."""
    try:
        i, k = (int(p) for p in text.split("/"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--shard {text!r}: write I/K, e.g. 0/4 for the first of four machines") from None
    if k < 1 or not 0 <= i < k:
        raise argparse.ArgumentTypeError(f"--shard {text!r}: need 0 <= I < K")
    return i, k


def shard_indices(scenes: int, shard: tuple[int, int], start: int = 0) -> list[int]:
    """Scene indices of shard I of K: every K-th scene starting at I (so shards balance)."""
    i, k = shard
    return [s for s in range(start, start + scenes) if s % k == i]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="generate.py", description="Render annotated bin-picking scenes into a bingrasp dataset.")
    p.add_argument("--out", required=True, type=Path, help="dataset folder (created; a rerun continues it)")
    p.add_argument("--config", type=Path, help="scene config TOML (default: the built-in defaults)")
    p.add_argument("--library", type=Path, help="grasp library folder (default: a built-in library of primitive shapes in OUT/library)")
    p.add_argument("--scenes", type=int, default=10, help="scenes in the whole dataset (all shards together); default 10")
    p.add_argument("--start", type=int, default=0, help="index of the first scene (default 0)")
    p.add_argument("--seed", type=int, default=0, help="run seed (default 0); scene i gets its own stream from it")
    p.add_argument("--shard", type=parse_shard, default=(0, 1), help="I/K: make every K-th scene starting at I (default 0/1)")
    p.add_argument("--preset", choices=sorted(RENDER_PRESETS), help="render preset (quick, final, eevee, preview, labels)")
    p.add_argument(
        "--scene-preset",
        choices=sorted(SCENE_PRESETS),
        action="append",
        help="scene preset under --config and --set (shallow: Euro containers 100-160 mm high, as in the picking benchmark; "
        "topdown: the camera nearly straight down over the whole carrier, no table or distractors); repeatable, "
        "applied in order, a later one winning key by key",
    )
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", help="override a config value (repeatable)")
    p.add_argument("--force", action="store_true", help="redo scenes that are already complete")
    p.add_argument(
        "--reset",
        choices=("factory_once", "factory", "purge"),
        default="factory_once",
        help="how Blender is cleared: factory_once (default: empty factory settings at the start, then only what bingrasp "
        "made is removed between scenes, ~4 ms), factory (before every scene, ~45 ms) or purge (never a factory reset: "
        "keeps what the opened .blend holds)",
    )
    p.add_argument("--no-progress", action="store_true", help="plain log lines instead of a progress bar")
    p.add_argument(
        "--strict",
        action="store_true",
        help="refuse to render when a library object cannot be read "
        "(by default it is skipped, named in the summary and in dataset.json's skipped_objects)",
    )
    return p


def check_args(parser: argparse.ArgumentParser, args) -> None:
    """Refuse implausible numbers with a usage error naming the option (argparse exits with status 2)."""
    if args.scenes < 1:
        parser.error(f"--scenes {args.scenes}: must be at least 1 (the number of scenes of the whole dataset)")
    if args.start < 0:
        parser.error(f"--start {args.start}: must be >= 0 (the index of the first scene)")
    if args.seed < 0:
        parser.error(f"--seed {args.seed}: must be >= 0 (seeds are non-negative integers)")
    out = args.out.expanduser()
    if out.exists() and not out.is_dir():
        parser.error(f"--out {args.out}: is a file, not a dataset folder; pass a folder (it is created when missing)")


class _Progress:
    """tqdm when it is installed (Blender's Python has none), else one line per scene."""

    def __init__(self, total: int, plain: bool):
        self.total, self.done, self.bar = total, 0, None
        if not plain:
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, unit="scene", dynamic_ncols=True)
            except ImportError:
                pass

    def update(self, label: str, text: str):
        self.done += 1
        if self.bar is not None:
            self.bar.set_postfix_str(text, refresh=False)
            self.bar.update(1)
        else:
            print(f"[{self.done}/{self.total}] {label} {text}", flush=True)

    def write(self, text: str):
        (self.bar.write if self.bar is not None else print)(text)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def resident_mb() -> float:
    """Resident memory of this process in MB (Linux /proc; 0 where unavailable)."""
    try:
        with open("/proc/self/statm") as handle:
            return int(handle.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (OSError, ValueError):
        return 0.0


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    check_args(parser, args)
    try:
        config = load_config(args.config, args.set, args.preset, args.scene_preset)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    out = args.out.expanduser().resolve()
    library = args.library
    if library is None:
        library = ensure_builtin_library(out / "library")
        print(f"no --library given: using the built-in primitive shapes at {library} (analytic grasps, NOT simulated)")
    from ..addon.generator import SceneRejected, generate_scene, prepare_run  # imports bpy

    try:
        ctx = prepare_run(
            config,
            library,
            out,
            args.seed,
            scene_count=args.start + args.scenes,
            reset_mode=args.reset,
            strict=args.strict,
            warn=lambda text: print(f"warning: {text}", file=sys.stderr),
        )
    except (LibraryError, ConfigError, OSError, RuntimeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    indices = shard_indices(args.scenes, args.shard, args.start)
    added = ctx.store.sync_index()
    if added:
        print(f"indexed {added} scene(s) a previous run wrote but did not index")
    progress = _Progress(len(indices), args.no_progress)
    failed, rejected, made, skipped = [], [], 0, 0
    start = time.perf_counter()
    for index in indices:
        try:
            result = generate_scene(ctx, index, force=args.force)
        except SceneRejected as err:
            rejected.append(index)
            progress.write(str(err))  # the sampler's message names the scene and the broken rules
            progress.update(f"scene {index}", "FAILED")
            continue
        except Exception as err:  # a broken scene must not stop the batch
            failed.append(index)
            progress.write(f"scene {index} failed: {type(err).__name__}: {err}\n{traceback.format_exc(limit=3)}")
            progress.update(f"scene {index}", "FAILED")
            continue
        if result.skipped:
            skipped += 1
            progress.update(result.scene_id, "complete, skipped")
            continue
        made += 1
        t = result.timings
        total = sum(t.values())
        progress.update(
            result.scene_id,
            f"{total:.1f}s/scene (compose {t['compose']:.2f} physics {t['physics']:.2f} depth {t['depth_masks']:.2f} "
            f"reach {t['reachability']:.2f} render {t['render']:.2f} write {t['write']:.2f}) "
            f"grasps {result.n_reachable}/{result.n_grasps} reachable, RSS {resident_mb():.0f} MB",
        )
    progress.close()
    elapsed = time.perf_counter() - start
    print(
        f"{made} scene(s) written, {skipped} already complete, {len(rejected)} rejected, {len(failed)} failed in {elapsed:.1f} s -> {out}"
    )
    if ctx.skipped_objects:
        print(
            f"warning: {len(ctx.skipped_objects)} library object(s) skipped, not in any scene: "
            f"{', '.join(o['object_id'] for o in ctx.skipped_objects)} (reasons above and in {out / 'dataset.json'} skipped_objects); "
            "fix or resimulate them and render again; --strict makes this an error",
            file=sys.stderr,
        )
    if rejected:
        print(
            f"rejected scenes (no layout kept the rules): {', '.join(map(str, rejected))}; the same seed draws the same scene, "
            "so a rerun gives the same result: change the config as the message says, or go on without them",
            file=sys.stderr,
        )
    if failed:
        print(f"failed scenes: {', '.join(map(str, failed))}; rerun the same command to retry them", file=sys.stderr)
    return 1 if rejected or failed else 0
