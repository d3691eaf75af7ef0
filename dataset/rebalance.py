"""The bias report's rebalance config: a scene config whose extra scenes fill what a dataset under-represents.

From the imbalance histograms (dataset/balance.py), each steered quantity gets a value:

- an interval (camera tilt_deg and height_m, light power_w and count, packaging flips_count,
  objects fill_fraction): the contiguous run of under-represented bins with the largest
  shortfall below the even count, from its low edge to its high edge; the whole domain when
  no bin is under-represented (so the extra scenes keep it even);
- a choice list (light types, carrier footprints_m and colors): the under-represented choices;
- objects: ``object_ids`` = the objects with fewer instances than the most frequent one, each
  ``counts = [0, hi]`` with ``hi = max(1, round(2 m d / sum d))`` (d: its shortfall below the
  most frequent object, m: mean objects per scene), so the extra scenes hold about m objects
  shared out by shortfall; ``total_count = [1, sum hi]``.

Every value comes with a comment naming the figure it answers. Every other key is the
dataset's own scene config (its config.toml) when it has one, else left to the defaults.
The text is checked with :func:`bingrasp.scene.config.config_from_dict` before it is written.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from ..common.atomic import write_text_atomic
from ..common.config_fields import ConfigError, dumps_toml
from ..common.dataset_layout import DATASET_META
from ..common.toml_files import read_toml
from ..scene.config import LIGHT_TYPES, SECTIONS, SceneConfig, config_from_dict, load_config
from .balance import BalanceConfig, Histogram

FILE_NAME = "rebalance.toml"
STAMP = "# bingrasp rebalance config, sha256 of the rest: "


@dataclass(frozen=True)
class Suggestion:
    """One scene config value and the comment saying which figure it answers."""

    section: str
    key: str
    value: object
    note: str
    scenes: int | None = None  # extra scenes after which the figure's emptiest bin is even (per-scene figures)


def under_run(h: Histogram, under_share: float) -> tuple[int, int] | None:
    """(first, last) bin of the contiguous run of under-represented bins with the largest shortfall; None when none is."""
    under = set(h.under(under_share))
    even = h.total / len(h.counts)
    best, best_gap, k = None, -1.0, 0
    while k < len(h.counts):
        if k not in under:
            k += 1
            continue
        a = k
        while k + 1 in under:
            k += 1
        gap = sum(even - h.counts[j] for j in range(a, k + 1))
        if gap > best_gap:
            best, best_gap = (a, k), gap
        k += 1
    return best


def scenes_to_even(h: Histogram, run: tuple[int, int]) -> int | None:
    """Extra scenes, drawn evenly over ``run``, after which its emptiest bin holds the even share (per-scene figures)."""
    k, r = len(h.counts), run[1] - run[0] + 1
    if not h.per_scene or r >= k:
        return None
    c_min = min(h.counts[run[0] : run[1] + 1])
    return max(0, math.ceil((h.total / k - c_min) / (1.0 / r - 1.0 / k) - 1e-9))


def _figure(h: Histogram) -> str:
    r = h.row()
    ratio = "inf" if r["ratio"] is None else f"{r['ratio']:.2f}"
    return f"answers '{h.name}': distance from even {r['distance']:.3f}, largest/smallest share {ratio}, {r['empty_bins']} of {r['bins']} bins empty"


def _limits(section: str, key: str) -> tuple:
    meta = {f.name: f.metadata for f in dataclasses.fields(SECTIONS[section])}[key]
    return meta.get("lo"), meta.get("hi")


def _clamp(section, key, pair, digits):
    lo, hi = _limits(section, key)
    out = []
    for x in pair:
        x = x if lo is None else max(lo, x)
        x = x if hi is None else min(hi, x)
        out.append(int(round(x)) if digits is None else round(float(x), digits))
    return [min(out), max(out)]


def interval_suggestion(h: Histogram, section: str, key: str, cfg: BalanceConfig, digits: int | None) -> Suggestion:
    """The interval for ``[section] key`` with its note (``digits`` None: whole numbers)."""
    run = under_run(h, cfg.under_share)
    if run is None:
        value = _clamp(section, key, (h.bins[0][0], h.bins[-1][1]), digits)
        return Suggestion(section, key, value, f"{_figure(h)}; no bin under-represented: the whole range keeps it even")
    value = _clamp(section, key, (h.bins[run[0]][0], h.bins[run[1]][1]), digits)
    need = scenes_to_even(h, run)
    more = f"; about {need} extra scenes make it even" if need else ""
    return Suggestion(section, key, value, f"{_figure(h)}; under-represented: {', '.join(h.labels[run[0] : run[1] + 1])}{more}", need)


def choice_suggestion(h: Histogram, cfg: BalanceConfig, allowed=None) -> tuple[list | None, str]:
    """The under-represented choices (all when none is), or None when none of them is a valid config value."""
    idx = h.under(cfg.under_share)
    picked = [h.choices[k] for k in (idx or range(len(h.counts))) if allowed is None or h.choices[k] in allowed]
    if not picked:
        return None, f"{_figure(h)}; no under-represented choice is a valid value"
    what = f"under-represented: {', '.join(h.labels[k] for k in idx)}" if idx else "no choice under-represented: all of them"
    return [list(c) if isinstance(c, tuple) else c for c in picked], f"{_figure(h)}; {what}"


def object_suggestions(h: Histogram, mean_objects: float, cfg: BalanceConfig) -> list[Suggestion]:
    """``[objects]`` object_ids, counts and total_count that share about ``mean_objects`` per scene out by shortfall."""
    counts = dict(zip(h.labels, h.counts))
    if not counts or not h.under(cfg.under_share):
        return []
    top = max(counts.values())
    short = {oid: top - c for oid, c in counts.items() if c < top}
    total = sum(short.values())
    highs = {oid: max(1, round(2 * max(mean_objects, 1.0) * d / total)) for oid, d in sorted(short.items())}
    note = _figure(h)
    return [
        Suggestion("objects", "object_ids", sorted(highs), f"{note}; the objects below the most frequent one ({top} instances)"),
        Suggestion("objects", "counts", {k: [0, v] for k, v in highs.items()}, "instances per scene shared out by shortfall"),
        Suggestion("objects", "total_count", [1, max(1, sum(highs.values()))], f"about {mean_objects:.1f} objects per scene, as now"),
    ]


def suggestions(s: dict, hists: list[Histogram], base: SceneConfig | None, cfg: BalanceConfig = BalanceConfig()) -> list[Suggestion]:
    """Every steered key's value for the extra scenes, from collected statistics ``s`` and their histograms."""
    by_key = {h.key: h for h in hists if h.key}
    out: list[Suggestion] = []
    objects = s["objects_per_scene"]
    if "[objects] counts" in by_key:
        out += object_suggestions(by_key["[objects] counts"], float(objects.mean()) if len(objects) else 1.0, cfg)
    for key, digits in (
        ("[camera] tilt_deg", 1),
        ("[camera] height_m", 3),
        ("[lights] power_w", 1),
        ("[lights] count", None),
        ("[objects] fill_fraction", 3),
    ):
        if key in by_key:
            section, name = key[1:].split("] ")
            out.append(interval_suggestion(by_key[key], section, name, cfg, digits))
    pc = (base or SceneConfig()).packaging
    if "[packaging] flips_count" in by_key and "flips" in pc.kinds:
        sg = interval_suggestion(by_key["[packaging] flips_count"], "packaging", "flips_count", cfg, None)
        crumpled = pc.crumpled_count[1] if "crumpled" in pc.kinds else 0
        lo, hi = sg.value
        out.append(
            dataclasses.replace(
                sg, value=[lo, max(lo, hi - crumpled)], note=sg.note + (f" (pieces, less up to {crumpled} crumpled)" if crumpled else "")
            )
        )
    for key, allowed in (("[lights] types", set(LIGHT_TYPES)), ("[carrier] footprints_m", None), ("[carrier] colors", None)):
        if key in by_key:
            value, note = choice_suggestion(by_key[key], cfg, allowed)
            if value is not None:
                section, name = key[1:].split("] ")
                out.append(Suggestion(section, name, value, note))
    return out


def dataset_scene_config(root: Path) -> tuple[SceneConfig | None, str]:
    """The dataset's own scene config (its config.toml; a synthetic dataset's ``[scene.*]`` tables) and where it came from."""
    path = Path(root) / "config.toml"
    if not path.is_file():
        return None, "the scene config defaults (the dataset has no config.toml)"
    try:
        doc = read_toml(path, ConfigError)
        if "synthetic" in doc:
            if not isinstance(doc.get("scene"), dict):
                return None, "the scene config defaults (a synthetic dataset without a scene config)"
            return config_from_dict(doc["scene"], f"{path} [scene.*]"), f"{path} ([scene.*] tables)"
        return load_config(path), str(path)
    except ConfigError as err:
        return None, f"the scene config defaults ({path} does not load as a scene config: {err})"


def rebalance_toml(sugs: list[Suggestion], base: SceneConfig | None, header: str) -> str:
    """TOML text (common/config_fields.dumps_toml) of ``base`` (or only the suggested keys) with the suggestions and their comments."""
    sections = base.to_dict() if base is not None else {}
    notes = {}
    for sg in sugs:
        sections.setdefault(sg.section, {})[sg.key] = sg.value
        notes[(sg.section, sg.key)] = sg.note
    lines, section = [], None
    for line in dumps_toml(sections, header).splitlines():
        if line.startswith("[") and line.endswith("]"):
            section = line[1:-1]
        elif section is not None and " = " in line:
            note = notes.get((section, line.split(" = ", 1)[0].strip('"')))
            if note:
                lines.append(f"# {note}")
        lines.append(line)
    text = "\n".join(lines) + "\n"
    config_from_dict(tomllib.loads(text), "rebalance config")  # only keys the scene config knows, valid values
    return text


def _ours(path: Path) -> bool:
    """True when ``path`` is a rebalance config the report wrote and nobody edited since (its stamp matches)."""
    try:
        first, _, rest = path.read_text(encoding="utf-8").partition("\n")
    except (OSError, UnicodeDecodeError):
        return False
    return first.startswith(STAMP) and first[len(STAMP) :] == hashlib.sha256(rest.encode("utf-8")).hexdigest()


def write_rebalance(folder: Path, text: str) -> tuple[Path, str | None]:
    """Write ``text`` as FOLDER/rebalance.toml, atomically; an edited or foreign file of that name is kept and the next free
    rebalance-<k>.toml is written instead. Returns the path and a note (None when rebalance.toml was written)."""
    stamped = f"{STAMP}{hashlib.sha256(text.encode('utf-8')).hexdigest()}\n{text}"
    path, k = Path(folder) / FILE_NAME, 1
    while path.exists() and not _ours(path):
        k += 1
        path = Path(folder) / f"rebalance-{k}.toml"
    write_text_atomic(path, stamped)
    note = None if k == 1 else f"{Path(folder) / FILE_NAME} was edited or is not the report's: kept it and wrote {path.name}"
    return path, note


def _header(dataset, s: dict, sugs: list[Suggestion], base_source: str) -> str:
    root = dataset.root
    meta = json.loads((root / DATASET_META).read_text(encoding="utf-8")) if (root / DATASET_META).is_file() else {}
    start = int(meta.get("scene_count", s["n_scenes"]))
    more = max([s["n_scenes"], *(sg.scenes for sg in sugs if sg.scenes)])
    lib = dataset.library_path()
    lib_arg = f" --library {lib}" if lib else ""
    return "\n".join(
        [
            f"scene config for extra scenes that fill what {root} under-represents ({s['n_scenes']} scenes);",
            "written by `python -m bingrasp.dataset report` (dataset/rebalance.py); a comment above each steered key names its figure.",
            f"every other key: {base_source}.",
            f"generate: blender -b -P headless/generate.py -- --config THIS_FILE{lib_arg} --out EXTRA --start {start} --scenes {more} --seed {meta.get('seed', 0)}",
            f"(no Blender: python -m bingrasp.dataset synthetic EXTRA --scene-config THIS_FILE --start {start} --scenes {more} --seed {meta.get('seed', 0)})",
            f"then: python -m bingrasp.dataset merge EXTRA {root} && python -m bingrasp.dataset report {root}",
        ]
    )


def write_for_report(
    dataset, out: Path, s: dict, hists: list[Histogram], base, base_source: str, cfg: BalanceConfig = BalanceConfig()
) -> dict:
    """Build, check and write the rebalance config into the report folder ``out`` (``base``, ``base_source``: from
    :func:`dataset_scene_config`); returns its path, a note (None, or which file was kept) and the suggested values."""
    sugs = suggestions(s, hists, base, cfg)
    text = rebalance_toml(sugs, base, _header(dataset, s, sugs, base_source))
    path, note = write_rebalance(Path(out), text)
    return {"path": str(path), "note": note, "suggestions": [dataclasses.asdict(sg) for sg in sugs]}


__all__ = [
    "FILE_NAME",
    "Suggestion",
    "dataset_scene_config",
    "rebalance_toml",
    "scenes_to_even",
    "suggestions",
    "under_run",
    "write_for_report",
    "write_rebalance",
]
