"""Argument parsing of ``python -m bingrasp.sim`` (see sim/__main__.py for the commands)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..common.atomic import write_json_atomic
from ..common.config_layers import set_tables
from .builtins import BUILTINS
from .config import UNITS, ConfigError, build_config, preset_objects


def add_job_arguments(parser: argparse.ArgumentParser, out_help: str) -> None:
    """What a simulation job is made of (meshes, library, unit, seed, config, preset, cache, --force, --set),
    for ``python -m bingrasp.sim run`` and ``python -m bingrasp.farm run sim`` alike."""
    parser.add_argument(
        "meshes",
        nargs="*",
        help="OBJ/STL/PLY/GLB/GLTF/URDF files, builtin:NAME, or procedural:N[@SEED] (N generated objects); none: built-in objects",
    )
    parser.add_argument("--out", required=True, help=out_help)
    parser.add_argument("--unit", choices=sorted(UNITS), default=None, help="unit of the input meshes (default m)")
    parser.add_argument("--seed", type=int, default=0, help="run seed (written into the library)")
    parser.add_argument("--config", default=None, help="sim.toml with [objects] [skeleton] [candidates] [trials] [physics] [gripper]")
    parser.add_argument("--preset", default="full", choices=["quick", "full"], help="quick: 6 built-ins, fewer directions")
    parser.add_argument("--cache", default=None, help="convex decomposition cache (default LIBRARY/cache/convex)")
    parser.add_argument("--force", action="store_true", help="redo objects that are already complete")
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", help="override one config value")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m bingrasp.sim", description="Grasp simulation: meshes in, grasp library out.")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="simulate grasps of meshes (or the built-in objects) into a library")
    add_job_arguments(run, "library folder")
    run.add_argument("--workers", type=int, default=1, help="worker processes for the trials")
    run.add_argument(
        "--strict",
        action="store_true",
        help="exit 1 when the library holds an object file that cannot be read "
        "(by default it is kept, left out of the index and named in a warning)",
    )
    run.add_argument("--progress-json", action="store_true", help="JSON lines on stdout instead of progress bars")
    run.set_defaults(usage_error=run.error)
    rep = sub.add_parser("report", help="plots and a table of a library's success rates")
    rep.add_argument("library")
    rep.add_argument("--out", default=None, help="folder for the PNGs and tables (default LIBRARY/report)")
    sub.add_parser("builtins", help="list the built-in objects")
    return parser


def source_sha256(job) -> str | None:
    """sha256 of a job's mesh file (None for a built-in or a missing file)."""
    from .meshes import file_sha256

    path = Path(job.source)
    return None if job.source.startswith("builtin:") or not path.is_file() else file_sha256(path)


def report_library_state(root: Path, done: list[str], strict: bool | None, json_lines: bool = False) -> tuple[list[dict], dict]:
    """Warn (stderr) about unreadable object files and show the repairs of the objects written; (unreadable, repairs).

    ``strict`` None: a command without --strict (no hint about it). With ``json_lines`` the summary warning is also one ``{"event": "warning", "message": ...}`` line on stdout
    (the add-on shows it as the run's last message).
    """
    from ..common.library import INDEX_NAME

    try:
        unreadable = json.loads((root / INDEX_NAME).read_text(encoding="utf-8")).get("unreadable", [])
    except (OSError, ValueError):
        unreadable = []
    for item in unreadable:
        path = root / item["file"]
        reason = item["reason"].removeprefix(f"{path}: ")
        print(f"warning: {path} cannot be read, kept but left out of the index: {reason}", file=sys.stderr)
    if unreadable:
        text = (
            f"{len(unreadable)} object file(s) of {root} left out of the index ({', '.join(u['file'] for u in unreadable)}); "
            "simulate those objects again (a rerun moves the bad file aside to .json.unreadable) or restore them from a backup"
            + ("; --strict makes this an error" if strict is False else "")
        )
        print(f"warning: {text}", file=sys.stderr)
        if json_lines:
            print(json.dumps({"event": "warning", "message": f"warning: {text}", "files": [u["file"] for u in unreadable]}), flush=True)
    repairs = {}
    for object_id in done:
        try:
            doc = json.loads((root / "objects" / f"{object_id}.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if doc.get("mesh", {}).get("repairs"):
            repairs[object_id] = list(doc["mesh"]["repairs"])
            print(f"mesh repairs of {object_id} ({doc['mesh'].get('source', '')}): {'; '.join(repairs[object_id])}", file=sys.stderr)
    return unreadable, repairs


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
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
        report_library_state(Path(args.library).expanduser().resolve(), [], strict=None)  # names object files the index left out
        return 0
    error = args.usage_error
    root = Path(args.out).expanduser().resolve()
    if root.exists() and not root.is_dir():
        error(f"--out {args.out}: is a file, not a library folder; pass a folder (it is created when missing)")
    if args.workers < 1:
        error(f"--workers {args.workers}: must be at least 1")
    if args.seed < 0:
        error(f"--seed {args.seed}: must be >= 0 (the run seed is written into the library)")
    try:
        overrides = set_tables(args.set)
        if args.unit:
            overrides.setdefault("objects", {})["unit"] = args.unit
        cfg = build_config(args.preset, args.config, overrides)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    from .library_writer import id_clashes
    from .pipeline import make_jobs, run
    from .progress import Progress

    jobs = make_jobs(args.meshes, args.unit, preset_objects(args.preset))
    clashes = id_clashes(root, jobs, source_sha256)
    if clashes:
        for text in clashes:
            print(f"error: {text}", file=sys.stderr)
        return 2
    root.mkdir(parents=True, exist_ok=True)
    write_json_atomic(root / "sim_config.json", {**cfg.to_dict(), "seed": args.seed, "workers": args.workers})
    progress = Progress(len(jobs), json_lines=args.progress_json)
    summary = run(jobs, cfg, root, workers=args.workers, seed=args.seed, cache_dir=args.cache, progress=progress, force=args.force)
    unreadable, repairs = report_library_state(root, summary["done"], args.strict, args.progress_json)
    if not args.progress_json:
        print(
            json.dumps(
                {
                    "library": str(root),
                    "written": summary["done"],
                    "skipped": summary["skipped"],
                    "failed": summary["failed"],
                    "unreadable": [u["file"] for u in unreadable],
                    "repairs": repairs,
                },
                indent=1,
            )
        )
    return 1 if summary["failed"] or (args.strict and unreadable) else 0
