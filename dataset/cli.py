"""``python -m bingrasp.dataset``: export, stats, pictures, report, index, check, synthetic, rescore.

Every command takes ``--config FILE.toml`` (sections [export], [stats], [pictures],
[synthetic]); flags override the file. A scene or library object that cannot be read
is reported (file and field) and skipped; the exit status is 2 when any was skipped, 1 on
a bad argument or dataset. ``export --strict`` refuses, before writing anything, a
dataset whose library has an object that cannot be read. OUT must not be a file, the
dataset folder or inside its scenes/. ``rescore`` (dataset/rescore.py) exits 2 when it left
a grasp or a scene unchanged, 1 (nothing written) on a bad index or function.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..common.dataset_layout import DatasetError
from ..common.library import LibraryError
from .config import FORMATS, ConfigError, ExportConfig, PicturesConfig, StatsConfig, build, read_section


def _progress(desc):
    try:
        from tqdm import tqdm
    except ImportError:  # progress is optional
        return lambda it: it
    return lambda it: tqdm(it, desc=desc, unit="scene", leave=False, disable=not sys.stderr.isatty())


def _flag(parser, name, kind, help_text):
    dest = name.lstrip("-").replace("-", "_")
    if kind is bool:
        parser.add_argument(name, dest=dest, action=argparse.BooleanOptionalAction, default=None, help=help_text)
    else:
        parser.add_argument(name, dest=dest, type=kind, default=None, help=help_text)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m bingrasp.dataset", description="Exports, statistics and pictures of a bingrasp dataset.")
    sub = p.add_subparsers(dest="command", required=True)

    e = sub.add_parser("export", help="export to COCO, BOP, Jacquard or Cornell")
    e.add_argument("dataset")
    e.add_argument("--format", dest="format", choices=FORMATS, default=None)
    e.add_argument("out")
    _flag(e, "--include-packaging", bool, "COCO: add a 'packaging' category")
    _flag(e, "--min-visible-px", int, "COCO: leave out instances with fewer visible pixels")
    _flag(e, "--link-images", bool, "hard-link RGB files instead of copying")
    _flag(e, "--bop-split", str, "BOP split folder name (train_pbr)")
    _flag(e, "--bop-images-per-scene", int, "BOP: bingrasp scenes per BOP scene (1000)")
    _flag(e, "--depth-scale", float, "BOP: millimetres per depth PNG count (0.1)")
    _flag(e, "--positive-min-quality", float, "Jacquard/Cornell: minimum quality of a positive grasp")
    _flag(e, "--negative-max-quality", float, "Cornell: quality below which a grasp is negative")
    _flag(e, "--decimals", int, "decimals in grasp text files")
    e.add_argument(
        "--strict",
        action="store_true",
        help="refuse to export when a library object cannot be read (by default it is left out and named in the summary, exit status 2)",
    )

    s = sub.add_parser("stats", help="bias report from the SQLite index (plots + report.md/html)")
    s.add_argument("dataset")
    s.add_argument("--out", default=None, help="report folder (DATASET/report)")
    _flag(s, "--object-dominance", float, "warn when one object holds more of the reachable grasps")
    _flag(s, "--overrepresentation", float, "warn when an object's grasp share exceeds this times its instance share")
    _flag(s, "--parallel-face-share", float, "warn when more reachable grasps close on parallel faces")
    _flag(s, "--parallel-face-deg", float, "tolerance of 'parallel faces' in degrees")
    _flag(s, "--rebuild-index", bool, "rebuild index.sqlite from the annotations first")

    for name, help_text in (
        ("pictures", "grasp overlays per scene and a contact sheet"),
        ("report", "stats and pictures, then print both paths"),
    ):
        q = sub.add_parser(name, help=help_text)
        q.add_argument("dataset")
        q.add_argument("--out", default=None, help="output folder (DATASET/pictures or DATASET/report)")
        _flag(q, "--max-scenes", int, "overlays for at most this many scenes (0 = all)")
        _flag(q, "--sheet-scenes", int, "scenes on the contact sheet")
        _flag(q, "--sheet-columns", int, "contact sheet columns")
        _flag(q, "--thumb-width", int, "contact sheet thumbnail width in pixels")
        _flag(q, "--show-rejected", bool, "draw rejected grasps (faint, with their reason)")
        _flag(q, "--max-grasps", int, "grasps drawn per scene, best first")
        if name == "report":
            _flag(q, "--rebuild-index", bool, "rebuild index.sqlite from the annotations first")

    i = sub.add_parser("index", help="rebuild DATASET/index.sqlite from the annotations")
    i.add_argument("dataset")
    c = sub.add_parser("check", help="validate every annotation against the schema and its files")
    c.add_argument("dataset")
    y = sub.add_parser("synthetic", help="write a synthetic dataset (numpy ray casting, boxes in a tray; scene/synthetic.py)")
    y.add_argument("out")
    _flag(y, "--scenes", int, "number of scenes (8)")
    _flag(y, "--seed", int, "run seed (0)")
    _flag(y, "--width", int, "image width (320)")
    _flag(y, "--height", int, "image height (240)")
    _flag(y, "--carrier", str, "tray (default) or plane")
    _flag(y, "--object-set", str, "boxes (default), cylinders or mixed")
    r = sub.add_parser("rescore", help="score every scene grasp again from the library's trials with another quality index")
    r.add_argument("dataset")
    r.add_argument("--library", default=None, help="grasp library folder (default: the one the dataset names)")
    r.add_argument(
        "--index", dest="index", required=True, help="robust, wilson, success_rate or module:function (f(trials, stats) -> [0, 1])"
    )
    r.add_argument("--out-field", dest="out_field", default="quality", help="grasp field to write: quality (default) or quality_<name>")
    for sp in (e, s, i, c, y) + tuple(sub.choices[n] for n in ("pictures", "report")):
        sp.add_argument("--config", default=None, help="TOML file with [export]/[stats]/[pictures]/[synthetic] sections")
        if sp is not y:
            sp.add_argument("--library", default=None, help="grasp library folder (default: the one the dataset names)")
    return p


def _values(args, cls) -> dict:
    from dataclasses import fields

    return {f.name: getattr(args, f.name) for f in fields(cls) if hasattr(args, f.name)}


def _build(cls, toml_values: dict, cli_values: dict, source: str):
    """``config.build`` whose every error names where the bad value came from (the TOML file or the command line)."""
    try:
        return build(cls, toml_values, cli_values, source)
    except ValueError as err:
        text = str(err)
        raise ConfigError(text if text.startswith(source) else f"{source}: {text}; correct the value there") from None


def _report_errors(errors) -> int:
    for scene_id, message in errors:
        print(f"warning: {scene_id}: {message}", file=sys.stderr)
    return 2 if errors else 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        return _run(args)
    except (ConfigError, DatasetError, LibraryError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1


def _run(args) -> int:
    from .reader import Dataset

    if args.command == "synthetic":
        from ..scene.dataset_writer import DatasetStoreError
        from ..scene.synthetic import SyntheticConfig, make_dataset

        try:
            cfg = _build(
                SyntheticConfig, read_section(args.config, "synthetic"), _values(args, SyntheticConfig), args.config or "command line"
            )
            out = make_dataset(args.out, cfg, progress=_progress("synthetic"))
        except (ValueError, DatasetStoreError) as err:
            raise ConfigError(str(err)) from None
        print(f"synthetic dataset: {out} ({cfg.scenes} scenes)")
        return 0
    if args.command == "index":
        from ..common.dataset_index import rebuild_index

        summary = rebuild_index(args.dataset, progress=_progress("index"))
        print(f"index: {summary['path']} ({summary['scenes']} scenes)")
        return _report_errors(summary["skipped"])
    if args.command == "rescore":
        return _rescore(args)
    dataset = Dataset(Path(args.dataset), library_override=args.library)
    if args.command == "check":
        from .check import check_dataset

        problems = check_dataset(dataset, progress=_progress("check"))
        print(f"checked {len(dataset.scene_dirs())} scenes: {len(problems)} problem(s)")
        return _report_errors(problems)
    if args.command == "export":
        from .export import export

        cfg = _build(ExportConfig, read_section(args.config, "export"), _values(args, ExportConfig), args.config or "command line")
        summary = export(dataset, args.out, cfg, progress=_progress(f"export {cfg.format}"), strict=args.strict)
        print(f"{cfg.format}: " + ", ".join(f"{k} {v}" for k, v in summary.items() if k not in ("errors", "skipped_objects")))
        if summary["skipped_objects"]:
            print(
                f"warning: {len(summary['skipped_objects'])} library object(s) left out of the export: {', '.join(summary['skipped_objects'])} "
                "(reasons below); fix or resimulate them and export again; --strict makes this an error",
                file=sys.stderr,
            )
        return _report_errors(summary["errors"])
    if args.command == "stats":
        from .stats import write_report

        cfg = _build(StatsConfig, read_section(args.config, "stats"), _values(args, StatsConfig), args.config or "command line")
        result = write_report(dataset, Path(args.out) if args.out else dataset.root / "report", cfg)
        for warning in result["warnings"]:
            print(f"bias warning: {warning}")
        print(f"report: {result['markdown']}")
        return _report_errors(dataset.errors)
    pcfg = _build(PicturesConfig, read_section(args.config, "pictures"), _values(args, PicturesConfig), args.config or "command line")
    from .pictures import write_pictures

    if args.command == "pictures":
        result = write_pictures(dataset, Path(args.out) if args.out else dataset.root / "pictures", pcfg, progress=_progress("pictures"))
        print(f"pictures: {result['folder']} ({result['scenes']} scenes)")
        print(f"contact sheet: {result['contact_sheet']}")
        return _report_errors(dataset.errors + result["errors"])
    from .stats import write_report

    scfg = _build(StatsConfig, read_section(args.config, "stats"), {"rebuild_index": args.rebuild_index}, args.config or "command line")
    folder = Path(args.out) if args.out else dataset.root / "report"
    pictures = write_pictures(dataset, folder / "pictures", pcfg, progress=_progress("pictures"))
    result = write_report(dataset, folder, scfg, contact_sheet=pictures["contact_sheet"])
    for warning in result["warnings"]:
        print(f"bias warning: {warning}")
    print(f"report: {result['markdown']}")
    print(f"contact sheet: {pictures['contact_sheet']}")
    return _report_errors(dataset.errors + pictures["errors"])


def _rescore(args) -> int:
    from ..common.quality_indices import QualityIndexError
    from .rescore import RescoreError, rescore_dataset

    try:
        result = rescore_dataset(args.dataset, args.index, library=args.library, out_field=args.out_field, progress=_progress("rescore"))
    except (QualityIndexError, RescoreError) as err:
        print(f"error: {err}; nothing was written", file=sys.stderr)
        return 1
    print(result.summary())
    if result.left:
        first = ", ".join(f"{sid} {oid}/{gid}" for sid, oid, gid, _ in result.left[:5])
        reasons = sorted({reason for *_, reason in result.left})
        print(f"warning: {len(result.left)} grasp(s) left unchanged (first: {first}): {'; '.join(reasons[:3])}", file=sys.stderr)
    if result.index_problem:
        print(f"warning: {result.index_problem}", file=sys.stderr)
    return max(_report_errors(result.failed), 0 if result.complete else 2)
