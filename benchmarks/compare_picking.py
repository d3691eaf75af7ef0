"""Finished picking-benchmark runs side by side: one planner's success and cleared %, and each run minus a reference.

    .venv/bin/python benchmarks/compare_picking.py now_s0=runs/classic_now_s0 before_s0=runs/classic_before_s0 --planner ggcnn
    .venv/bin/python benchmarks/compare_picking.py A=runs/a B=runs/b --reference B --record --title 'classic bins'

Each ``NAME=FOLDER`` holds a ``results.json`` of ``python -m bingrasp.picking bench``. Runs of the same bins (the
same ``--bins``, ``--clutter``, ``--seed``, ``--rounds``, ``--objects`` and ``--sensor``: the rounds are then the same
scenes, seen alike) are compared round by round: ``planner`` of each run minus ``--reference-planner`` (default the
same planner) of the ``--reference`` run (default the first), success and cleared points with a paired bootstrap 95 %
interval (picking/figures.py). Runs of other bins are refused. Prints per mode a line per run and, over the runs of each
group named ``PREFIX_s<seed>``, the mean and range. ``--record`` writes benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # a checkout without the editable install
sys.path.insert(0, str(Path(__file__).resolve().parent))

BINS_KEYS = ("bins", "clutter", "seed", "rounds", "objects_per_round", "modes", "sensor")


def bins_value(meta: dict, key: str):
    """``meta[key]`` of a run's results.json; a run written before the benchmark's --sensor saw the exact depth."""
    from bingrasp.picking.report import EXACT_DEPTH

    return meta.get(key, EXACT_DEPTH) if key == "sensor" else meta.get(key)


def read_run(spec: str) -> tuple[str, dict, dict]:
    """``NAME=FOLDER`` to (name, meta, {(planner, mode): RoundResult list}); exits naming a bad argument or file."""
    from bingrasp.picking.report import read_rounds

    name, sep, folder = spec.partition("=")
    if not sep or not name or not folder:
        raise SystemExit(f"error: {spec!r}: give each run as NAME=FOLDER (a picking bench --out folder)")
    path = Path(folder) / "results.json"
    try:
        meta, runs = read_rounds(path)
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise SystemExit(
            f"error: {path}: not a finished picking run ({type(err).__name__}: {err}); run picking bench --out {folder}"
        ) from None
    return name, meta, runs


def group_of(name: str) -> str:
    """The group of a run name: ``before_s1`` -> ``before`` (names without ``_s<seed>`` are their own group)."""
    return re.sub(r"_s\d+$", "", name)


def _rounds(res: dict, name: str, planner: str, mode: str) -> list:
    """Run ``name``'s rounds of ``planner`` in ``mode``; exits naming the planners it has when it has none."""
    if (planner, mode) not in res:
        raise SystemExit(f"error: run {name} has no {planner} {mode} rounds; its planners: {sorted({p for p, _ in res})}")
    return res[(planner, mode)]


def _figures(rounds: list) -> tuple[str, float, float]:
    """'success / cleared (N attempts)' of a run's rounds, and the success and cleared %."""
    import numpy as np

    from bingrasp.picking.figures import summarise

    s = summarise(rounds, np.random.default_rng(0))
    text = f"{s['success'].value:5.1f} / {s['cleared'].value:5.1f} ({s['attempts']} attempts)"
    return text, s["success"].value, s["cleared"].value


def compare(runs: list, planner: str, reference: str, reference_planner: str) -> list[str]:
    """The printed lines: per mode each run's figures and its paired difference to the reference run."""
    import numpy as np

    from bingrasp.picking.figures import difference_text, paired_difference

    by_name = {name: (meta, res) for name, meta, res in runs}
    ref_meta, ref_runs = by_name[reference]
    for name, meta, _ in runs:
        differ = [k for k in BINS_KEYS if bins_value(meta, k) != bins_value(ref_meta, k)]
        if differ:
            raise SystemExit(
                f"error: run {name} has other bins than {reference} ({', '.join(differ)} differ); compare runs of the same bins"
            )
    m = ref_meta
    lines = [
        f"bins {m.get('bins')}, clutter {m.get('clutter')}, seed {m.get('seed')}, {m.get('rounds')} rounds of {m.get('objects_per_round')} "
        f"objects per mode, depth: {bins_value(m, 'sensor')}; {planner} of each run minus {reference_planner} of {reference}, success / cleared points"
    ]
    for mode in m.get("modes", ()):
        lines.append(f"{mode}:")
        ref_rounds = _rounds(ref_runs, reference, reference_planner, mode)
        text, success, cleared = _figures(ref_rounds)
        lines.append(f"  {reference + ' (' + reference_planner + ')':18s} {text}")
        groups: dict[str, list] = {group_of(reference): [(success, cleared)]} if planner == reference_planner else {}
        for name, _meta, res in runs:
            if name == reference and (planner == reference_planner or (planner, mode) not in res):
                continue  # the reference line above
            rounds = _rounds(res, name, planner, mode)
            d = paired_difference(rounds, ref_rounds, np.random.default_rng(0))
            text, success, cleared = _figures(rounds)
            lines.append(f"  {name:18s} {text}; minus reference {difference_text(d['success'])} / {difference_text(d['cleared'])}")
            groups.setdefault(group_of(name), []).append((success, cleared))
        for group, values in groups.items():
            if len(values) > 1:
                succ, clr = zip(*values)
                lines.append(
                    f"  {group} ({len(values)} runs): success mean {np.mean(succ):.1f} (range {min(succ):.1f} to {max(succ):.1f}), "
                    f"cleared mean {np.mean(clr):.1f} ({min(clr):.1f} to {max(clr):.1f})"
                )
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", help="NAME=FOLDER of finished picking bench runs (NAME_s<seed> groups runs)")
    ap.add_argument("--planner", default="ggcnn", help="the planner compared (default: %(default)s)")
    ap.add_argument("--reference", help="the run the others are compared with (default: the first)")
    ap.add_argument("--reference-planner", help="the reference run's planner (default: --planner)")
    ap.add_argument("--record", action="store_true", help="write the figures into benchmarks/RESULTS.md")
    ap.add_argument("--title", default="", help="RESULTS.md section title after 'picking runs compared: '")
    args = ap.parse_args(argv)
    runs = [read_run(s) for s in args.runs]
    names = [n for n, _, _ in runs]
    if len(set(names)) < len(names):
        ap.error(f"each run needs a name of its own, got {names}")
    reference = args.reference or names[0]
    if reference not in names:
        ap.error(f"--reference {reference!r} is not one of the runs {names}")
    lines = compare(runs, args.planner, reference, args.reference_planner or args.planner)
    print("\n".join(lines))
    if args.record:
        from results_md import record

        path = record(
            f"picking runs compared: {args.title or args.planner}", lines, ["python", "benchmarks/compare_picking.py", *sys.argv[1:]]
        )
        print(f"recorded in {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
