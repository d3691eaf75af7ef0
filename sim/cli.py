"""Argument parsing of ``python -m bingrasp.sim`` (see sim/__main__.py for the commands)."""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from pathlib import Path

from ..common.atomic import write_json_atomic
from .builtins import BUILTINS
from .config import UNITS, ConfigError, build_config, preset_objects


def _parse_set(items: list[str]) -> dict:
    overrides: dict = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        section, dot, name = key.partition(".")
        if not sep or not dot:
            raise ConfigError(f"--set {item!r}: expected SECTION.KEY=VALUE, e.g. --set trials.max_trials=30")
        try:
            parsed = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:
            parsed = value
        overrides.setdefault(section, {})[name] = parsed
    return overrides


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m bingrasp.sim", description="Grasp simulation: meshes in, grasp library out.")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="simulate grasps of meshes (or the built-in objects) into a library")
    run.add_argument("meshes", nargs="*", help="OBJ/STL/PLY/GLB/GLTF/URDF files or builtin:NAME; none: built-in objects")
    run.add_argument("--out", required=True, help="library folder")
    run.add_argument("--unit", choices=sorted(UNITS), default=None, help="unit of the input meshes (default m)")
    run.add_argument("--workers", type=int, default=1, help="worker processes for the trials")
    run.add_argument("--seed", type=int, default=0, help="run seed (written into the library)")
    run.add_argument("--config", default=None, help="sim.toml with [objects] [skeleton] [candidates] [trials] [physics] [gripper]")
    run.add_argument("--preset", default="full", choices=["quick", "full"], help="quick: 6 built-ins, fewer directions")
    run.add_argument("--cache", default=None, help="convex decomposition cache (default LIBRARY/cache/convex)")
    run.add_argument("--force", action="store_true", help="redo objects that are already complete")
    run.add_argument("--progress-json", action="store_true", help="JSON lines on stdout instead of progress bars")
    run.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", help="override one config value")
    rep = sub.add_parser("report", help="plots and a table of a library's success rates")
    rep.add_argument("library")
    rep.add_argument("--out", default=None, help="folder for the PNGs and tables (default LIBRARY/report)")
    sub.add_parser("builtins", help="list the built-in objects")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command == "builtins":
        for name, b in BUILTINS.items():
            print(f"{name:12s} {b.description}")
        return 0
    if args.command == "report":
        from ..common.library import LibraryError
        from .report import write_report

        try:
            out = write_report(args.library, args.out)
        except LibraryError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
        print(out["text"])
        print(f"report written to {out['folder']}")
        return 0
    try:
        if args.workers < 1:
            raise ConfigError(f"--workers {args.workers}: must be at least 1")
        if args.seed < 0:
            raise ConfigError(f"--seed {args.seed}: must be >= 0")
        overrides = _parse_set(args.set)
        if args.unit:
            overrides.setdefault("objects", {})["unit"] = args.unit
        cfg = build_config(args.preset, args.config, overrides)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    from .pipeline import make_jobs, run
    from .progress import Progress

    jobs = make_jobs(args.meshes, args.unit, preset_objects(args.preset))
    root = Path(args.out).expanduser().resolve()
    root.mkdir(parents=True, exist_ok=True)
    write_json_atomic(root / "sim_config.json", {**cfg.to_dict(), "seed": args.seed, "workers": args.workers})
    progress = Progress(len(jobs), json_lines=args.progress_json)
    summary = run(jobs, cfg, root, workers=args.workers, seed=args.seed, cache_dir=args.cache, progress=progress, force=args.force)
    if not args.progress_json:
        print(json.dumps({"library": str(root), "written": summary["done"], "skipped": summary["skipped"],
                          "failed": summary["failed"]}, indent=1))
    return 1 if summary["failed"] else 0
