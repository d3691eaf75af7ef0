"""``python -m bingrasp.dataset``: export, stats, pictures, report, index, check, synthetic, rescore, merge.

``stats`` and ``report`` also write the rebalance config (dataset/rebalance.py; options in the
``[balance]`` section of ``--config``) and print its path; ``merge SRC DST`` copies SRC's scenes into DST.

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

from ..common.config_layers import add_section_arguments, given_arguments
from ..common.dataset_layout import DatasetError
from ..common.library import LibraryError
from ..scene.synthetic import SyntheticConfig
from .config import ConfigError, ExportConfig, PicturesConfig, StatsConfig, build


def _progress(desc):
    try:
        from tqdm import tqdm
    except ImportError:  # progress is optional
        return lambda it: it
    return lambda it: tqdm(it, desc=desc, unit="scene", leave=False, disable=not sys.stderr.isatty())


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m bingrasp.dataset", description="Exports, statistics and pictures of a bingrasp dataset.")
    sub = p.add_subparsers(dest="command", required=True)

    e = sub.add_parser("export", help="export to COCO, BOP, Jacquard or Cornell")
    e.add_argument("dataset")
    e.add_argument("out")
    add_section_arguments(e, ExportConfig, "export options (override --config)")
    e.add_argument(
        "--strict",
        action="store_true",
        help="refuse to export when a library object cannot be read (by default it is left out and named in the summary, exit status 2)",
    )

    s = sub.add_parser("stats", help="bias report from the SQLite index (plots + report.md/html)")
    s.add_argument("dataset")
    s.add_argument("--out", default=None, help="report folder (DATASET/report)")
    add_section_arguments(s, StatsConfig, "report options (override --config)")

    for name, help_text in (
        ("pictures", "grasp overlays per scene and a contact sheet"),
        ("report", "stats and pictures, then print both paths"),
    ):
        q = sub.add_parser(name, help=help_text)
        q.add_argument("dataset")
        q.add_argument("--out", default=None, help="output folder (DATASET/pictures or DATASET/report)")
        add_section_arguments(q, PicturesConfig, "picture options (override --config)")
        if name == "report":
            add_section_arguments(q, StatsConfig, "report options (override --config)")

    i = sub.add_parser("index", help="rebuild DATASET/index.sqlite from the annotations")
    i.add_argument("dataset")
    c = sub.add_parser("check", help="validate every annotation against the schema and its files")
    c.add_argument("dataset")
    y = sub.add_parser("synthetic", help="write a synthetic dataset (numpy ray casting, boxes in a tray; scene/synthetic.py)")
    y.add_argument("out")
    add_section_arguments(y, SyntheticConfig, "synthetic options (override --config)")
    y.add_argument(
        "--scene-config",
        default=None,
        help="scene config TOML (e.g. a report's rebalance.toml) whose object, camera, light, carrier and packaging keys "
        "steer the draws (scene/synthetic_scene.py)",
    )
    m = sub.add_parser("merge", help="copy the complete scenes of dataset SRC into dataset DST and index them (dataset/merge.py)")
    m.add_argument("src")
    m.add_argument("dst")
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


def _build(cls, section: str, args):
    """``cls`` from ``[section]`` of ``--config`` and the command line's flags."""
    return build(cls, section, args.config, given_arguments(args, cls))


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
        from ..scene.synthetic import make_dataset

        try:
            cfg = _build(SyntheticConfig, "synthetic", args)
            out = make_dataset(args.out, cfg, progress=_progress("synthetic"), scene=_scene_config(args.scene_config))
        except (ValueError, DatasetStoreError) as err:
            raise ConfigError(str(err)) from None
        print(f"synthetic dataset: {out} ({cfg.scenes} scenes from scene {cfg.start})")
        return 0
    if args.command == "merge":
        from .merge import merge_datasets

        result = merge_datasets(args.src, args.dst)
        print(
            f"merge: {result['copied']} scene(s) copied, {result['skipped']} already there -> {args.dst} ({result['scene_count']} scenes)"
        )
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

        cfg = _build(ExportConfig, "export", args)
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

        cfg = _build(StatsConfig, "stats", args)
        result = write_report(dataset, Path(args.out) if args.out else dataset.root / "report", cfg, balance=_balance(args.config))
        _print_report(result)
        return _report_errors(dataset.errors)
    pcfg = _build(PicturesConfig, "pictures", args)
    from .pictures import write_pictures

    if args.command == "pictures":
        result = write_pictures(dataset, Path(args.out) if args.out else dataset.root / "pictures", pcfg, progress=_progress("pictures"))
        print(f"pictures: {result['folder']} ({result['scenes']} scenes)")
        print(f"contact sheet: {result['contact_sheet']}")
        return _report_errors(dataset.errors + result["errors"])
    from .stats import write_report

    scfg = _build(StatsConfig, "stats", args)
    folder = Path(args.out) if args.out else dataset.root / "report"
    pictures = write_pictures(dataset, folder / "pictures", pcfg, progress=_progress("pictures"))
    result = write_report(dataset, folder, scfg, contact_sheet=pictures["contact_sheet"], balance=_balance(args.config))
    _print_report(result)
    print(f"contact sheet: {pictures['contact_sheet']}")
    return _report_errors(dataset.errors + pictures["errors"])


def _scene_config(path):
    """The scene config at ``path`` (scene/config.py load_config), None without one."""
    from ..scene.config import load_config

    return load_config(path) if path else None


def _balance(path):
    """The ``[balance]`` section of the TOML file at ``path`` (dataset/balance.py BalanceConfig; defaults without one)."""
    from ..common.config_layers import file_layer, merge_layers
    from .balance import BalanceConfig

    return BalanceConfig(**merge_layers({"balance": BalanceConfig}, file_layer(path, only=("balance",)))["balance"])


def _print_report(result: dict) -> None:
    for warning in result["warnings"]:
        print(f"bias warning: {warning}")
    for row in result["imbalance"]:
        ratio = "inf" if row["ratio"] is None else f"{row['ratio']:.2f}"
        print(f"imbalance: {row['name']}: distance from even {row['distance']:.3f}, largest/smallest share {ratio}")
    print(f"report: {result['markdown']}")
    if result["rebalance_note"]:
        print(f"note: {result['rebalance_note']}")
    print(f"rebalance config: {result['rebalance']} (extra scenes that fill what is under-represented; see its header)")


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
