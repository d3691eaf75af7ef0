"""Training a GG-CNN on a bingrasp dataset (torch).

``train(dataset, out, config)`` writes into ``out``: config.json, split.json,
model.pt + model.json (the best epoch by model/epochs.SELECTION_RULE, the rule and its image count in ``selection``),
checkpoints/last.pt (for resuming), history.json and curves.png. A rerun continues an
interrupted run from last.pt and skips a finished one; ``resume=True`` also continues a
run that stopped at its time limit, up to ``epochs``.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import shutil
import time
from pathlib import Path

import numpy as np
import torch

from ..common.atomic import write_json_atomic
from ..common.dataset_layout import DatasetError
from ..common.seeding import derive_int_seed, derive_rng
from ..common.version import __version__
from .augment import AugmentConfig, make_sample
from .balance import balance_lines, balance_report
from .checkpoint import LAST, SIDECAR, WEIGHTS, load_state, save_model, save_state
from .config import ConfigError, TrainConfig
from .curves import plot_history
from .data import GraspFilter, SceneCache, list_scenes
from .data_stats import jaw_ratio, pixel_density
from .depth_io import Normaliser
from .engine import Predictor, resolve_device, resolve_precision, set_threads
from .epochs import FEW_SELECTION_IMAGES, SELECTION_RULE, epoch_line, epoch_order, score, selection_images
from .evaluate import evaluate_scenes
from .metric import accuracy
from .networks import build, compute_loss, count_parameters
from .postprocess import PostprocessConfig
from .splits import SPLIT_NAME, make_split, read_split, write_split

log = logging.getLogger(__name__)

DEAD_SPREAD = 1e-6  # quality-head spread below which the network is taken as dead
BALANCE_SCENES = 200  # training scenes the crop balance is estimated from

# changing these would make a resumed run a different experiment
RUN_KEYS_FREE = {"epochs", "time_limit_s", "device", "threads", "eval_backend", "top_k"}


def augment_config(cfg: TrainConfig) -> AugmentConfig:
    return AugmentConfig(
        crop_size=cfg.crop_size,
        rotation_rad=math.radians(cfg.rotation_deg),
        zoom_min=cfg.zoom_min,
        zoom_max=cfg.zoom_max,
        noise_std_m=cfg.noise_std_m,
        noise_quadratic=cfg.noise_quadratic,
        holes_max=cfg.holes_max,
        edge_dropout=cfg.edge_dropout,
        positive_weight=cfg.positive_weight,
        focus_grasps=cfg.focus_grasps,
        focus_negatives=cfg.focus_negatives,
        input_scale=cfg.input_scale,
        sensor=cfg.sensor,
        sensor_generic_share=cfg.sensor_generic_share,
        occluders=cfg.occluders,
        balance=cfg.balance,
        label_pixels=cfg.label_pixels,
    )


def room_label(cfg: TrainConfig) -> str:
    """The hand label the room head learns ("": no room head)."""
    return "" if cfg.room_head == "none" else cfg.room_head


def grasp_filter(cfg: TrainConfig, exclude=()) -> GraspFilter:
    return GraspFilter(
        reachable_only=cfg.reachable_only,
        min_quality=cfg.min_quality,
        quality_target=cfg.quality_target,
        objects=cfg.objects,
        exclude_objects=tuple(exclude),
        distractors=cfg.distractors,
        positives=cfg.positives,
        max_approach_deg=cfg.max_approach_deg,
        exec_depth_m=cfg.exec_depth_m,
        graded_factor=cfg.graded_factor,
        graded_by=cfg.graded_by,
        room_label=room_label(cfg),
    )


def _check_same_run(out: Path, cfg: TrainConfig) -> None:
    path = out / "config.json"
    saved = TrainConfig.from_saved(json.loads(path.read_text(encoding="utf-8"))["train"], str(path)).to_dict()  # new keys: defaults
    now = cfg.to_dict()
    diff = sorted(k for k in now if k not in RUN_KEYS_FREE and saved.get(k) != now[k])
    if diff:
        raise ConfigError(
            f"{out}: holds a run with other settings ({', '.join(f'{k}: {saved.get(k)!r} -> {now[k]!r}' for k in diff)}); "
            "use another --out, or --restart to replace it"
        )


def _batch(samples) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    x = torch.from_numpy(np.stack([s.x for s in samples])[:, None])
    y = torch.from_numpy(np.stack([s.y for s in samples]))
    w = torch.from_numpy(np.stack([s.weight for s in samples])[:, None])
    return x, y, w


class Trainer:
    """One training run: data, split, network, optimiser; :meth:`run` trains and saves."""

    def __init__(self, dataset: str | Path, out: str | Path, cfg: TrainConfig, restart: bool = False, progress: bool = True):
        self.dataset = Path(dataset).expanduser().resolve()
        self.out = Path(out).expanduser().resolve()
        self.cfg = cfg
        self.progress = progress
        self.bad_scenes: set[str] = set()
        if restart and self.out.exists():
            for name in (WEIGHTS, SIDECAR, "config.json", SPLIT_NAME, "history.json", "curves.png"):
                (self.out / name).unlink(missing_ok=True)
            shutil.rmtree(self.out / "checkpoints", ignore_errors=True)
        if (self.out / "config.json").is_file():
            _check_same_run(self.out, cfg)
        self.threads = set_threads(cfg.threads)
        self.device = resolve_device(cfg.device)
        self.precision = resolve_precision(cfg.precision, self.device)
        infos = list_scenes(self.dataset, cfg.scenes)
        self.split = (
            read_split(self.out)
            if (self.out / SPLIT_NAME).is_file()
            else make_split(infos, cfg.val_fraction, cfg.heldout_fraction, cfg.seed)
        )
        by_id = {s.scene_id: s for s in infos}
        missing = [s for s in self.split["train_scenes"] + self.split["val_scenes"] if s not in by_id]
        if missing:
            raise ConfigError(f"{self.out / SPLIT_NAME}: scenes {missing[:5]} are not in {self.dataset}; use --restart for a new split")
        self.heldout = tuple(self.split["heldout_objects"])
        self.train_cache = SceneCache([by_id[s] for s in self.split["train_scenes"]], grasp_filter(cfg, exclude=self.heldout))
        self.eval_cache = SceneCache(infos, grasp_filter(cfg))
        self.heldout_scenes = sorted(s.scene_id for s in infos if set(s.objects) & set(self.heldout))
        self.aug = augment_config(cfg)
        self.normaliser = Normaliser(cfg.normalisation, cfg.metric_offset_m)
        torch.manual_seed(derive_int_seed(cfg.seed, "init"))
        self.model = build(cfg.network, room_head=bool(room_label(cfg))).to(self.device)
        if self.precision == "bf16" or self.device.type == "cpu":
            self.model = self.model.to(memory_format=torch.channels_last)
        crops = cfg.scene_crops * len(self.split["train_scenes"]) if cfg.scene_crops else cfg.samples_per_epoch
        self.steps_per_epoch = max(crops // cfg.batch_size, 1)
        # --ema-decay: an exponential moving average of the trained weights, then what is validated, chosen and saved
        self.averaged = (
            torch.optim.swa_utils.AveragedModel(
                self.model, multi_avg_fn=torch.optim.swa_utils.get_ema_multi_avg_fn(cfg.ema_decay), use_buffers=True
            )
            if cfg.ema_decay
            else None
        )
        self.optimizer = torch.optim.Adam(self.model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
        # stepped once a batch; the total is read from cfg at each step, so --resume with more epochs stretches the schedule
        self.scheduler = torch.optim.lr_scheduler.LambdaLR(
            self.optimizer, lambda step: lr_factor(step, cfg.epochs * self.steps_per_epoch, cfg.warmup_steps, cfg.lr_schedule)
        )
        self.post = PostprocessConfig(top_k=cfg.top_k, jaw_ratio=jaw_ratio(self._train_scenes(50)))
        self.pixel_density = pixel_density(self._train_scenes(50))
        self.balance = balance_report(self._train_scenes(BALANCE_SCENES), cfg.balance)

    def _train_scenes(self, limit: int):
        """The first ``limit`` readable training scenes, one at a time through the bounded cache (an unreadable one
        is named and left out of training)."""
        for sid in self.split["train_scenes"][:limit]:
            if sid in self.bad_scenes:
                continue
            try:
                yield self.train_cache.get(sid)
            except DatasetError as err:
                log.warning("leaving scene %s out of training: %s", sid, err)
                self.bad_scenes.add(sid)

    def _network_input(self, x: torch.Tensor) -> torch.Tensor:
        """A batch on the device in the network's memory layout (channels-last on the CPU and for bf16)."""
        mf = torch.channels_last if self.device.type == "cpu" or self.precision == "bf16" else torch.contiguous_format
        return x.to(self.device).contiguous(memory_format=mf)

    def _samples(self, rng: np.random.Generator, n: int, scene_ids: list[str], cache: SceneCache, augment: bool, exclude=(), order=None):
        """``n`` samples, their scenes drawn at random from ``scene_ids``, or taken in turn from ``order`` while it lasts."""
        out = []
        while len(out) < n:
            usable = [s for s in scene_ids if s not in self.bad_scenes]
            if not usable:
                raise DatasetError(f"{self.dataset}: none of the scenes of this split can be read (see the warnings above)")
            sid = next(order, None) if order is not None else None
            if sid is None:
                sid = usable[int(rng.integers(len(usable)))]
            elif sid in self.bad_scenes:
                continue
            try:
                scene = cache.get(sid)
            except DatasetError as err:
                log.warning("leaving scene %s out of training: %s", sid, err)
                self.bad_scenes.add(sid)
                continue
            hidden = scene.hidden_instances(exclude, self.cfg.distractors)
            out.append(make_sample(scene, rng, self.aug, self.normaliser, self.cfg.width_scale_px, hidden, augment))
        return out

    def _autocast(self):
        if self.precision == "bf16":
            return torch.autocast(self.device.type, dtype=torch.bfloat16)
        return torch.autocast(self.device.type, enabled=False)

    @property
    def evaluated(self) -> torch.nn.Module:
        """The network that is validated and saved: the weights' moving average with --ema-decay, else the trained one."""
        return self.model if self.averaged is None else self.averaged.module

    def _forward(self, x, y, w, net: torch.nn.Module | None = None):
        x, y, w = self._network_input(x), y.to(self.device), w.to(self.device)
        with self._autocast():
            outputs = (self.model if net is None else net)(x)
        return compute_loss(outputs, y, w)

    def _val_losses(self, val_batches) -> dict:
        """``val_loss`` (the sum of the heads' losses) over the validation crops, and ``val_room_loss`` with a room head."""
        if not val_batches:
            return {"val_loss": None}
        net = self.evaluated.eval()
        total, room, n = 0.0, 0.0, 0
        with torch.no_grad():
            for x, y, w in val_batches:
                loss, parts = self._forward(x, y, w, net)
                total, room, n = total + float(loss) * len(x), room + parts.get("room", 0.0) * len(x), n + len(x)
        return {"val_loss": total / n, **({"val_room_loss": room / n} if net.room_net is not None else {})}

    def _quality_spread(self, val_batches) -> float | None:
        """Standard deviation of the quality head over the first validation batch: 0 when the network answers the
        same everywhere (its ReLUs died), whatever the input."""
        if not val_batches:
            return None
        net = self.evaluated.eval()
        with torch.no_grad(), self._autocast():
            quality = net(self._network_input(val_batches[0][0]))[0]
        return float(quality.float().std())

    def _accuracy(self) -> dict:
        """Top-1 / top-k on the validation scenes (image-wise) and on held-out objects (all scenes)."""
        import copy

        net = copy.deepcopy(self.evaluated).float().to(memory_format=torch.contiguous_format)
        predictor = Predictor(net, backend=self.cfg.eval_backend, device=self.device, input_scale=self.cfg.input_scale)
        k = self.cfg.top_k
        # grasps found by quality alone: the room reorders them for the hand, it is no part of finding them
        common = dict(normaliser=self.normaliser, width_scale=self.cfg.width_scale_px, post=dataclasses.replace(self.post, use_room=False))
        val = evaluate_scenes(predictor, self.eval_cache, self.split["val_scenes"], **common)
        held = evaluate_scenes(predictor, self.eval_cache, self.heldout_scenes, heldout_objects=self.heldout, image_wise=False, **common)
        nan_none = lambda v: None if v != v else v  # noqa: E731
        return {
            "val_top1": nan_none(accuracy(val.image_wise, 1)),
            "val_topk": nan_none(accuracy(val.image_wise, k)),
            "heldout_top1": nan_none(accuracy(held.object_wise, 1)),
            "heldout_topk": nan_none(accuracy(held.object_wise, k)),
            "val_images": len(val.image_wise),
            "heldout_images": len(held.object_wise),
        }

    def _meta(self, epoch: int, metrics: dict) -> dict:
        return {
            "network": self.cfg.network,
            "input_channels": 1,
            "room_head": room_label(self.cfg) or None,
            "parameters": count_parameters(self.model),
            "normalisation": {"mode": self.cfg.normalisation, "offset_m": self.cfg.metric_offset_m},
            "width_scale_px": self.cfg.width_scale_px,
            "pixel_density": self.pixel_density,
            "balance": self.balance,
            "crop_size": self.cfg.crop_size,
            "input_scale": self.cfg.input_scale,
            "postprocess": dataclasses.asdict(self.post),
            "epoch": epoch,
            "metrics": metrics,
            "selection": {"rule": SELECTION_RULE, "images": selection_images(metrics)},
            "dataset": str(self.dataset),
            "split": SPLIT_NAME,
            "train": self.cfg.to_dict(),
            "versions": {"bingrasp": __version__, "torch": torch.__version__},
        }

    def run(self, resume: bool = False) -> dict:
        """Train to ``epochs`` (or the time limit); returns the best epoch's record."""
        cfg, out = self.cfg, self.out
        out.mkdir(parents=True, exist_ok=True)
        write_split(out, self.split)
        write_json_atomic(
            out / "config.json", {"format": "bingrasp.ggcnn_train_config", "dataset": str(self.dataset), "train": cfg.to_dict()}
        )
        start, best, history, finished = 0, None, [], False
        if (out / LAST).is_file():
            state = load_state(out / LAST, map_location=self.device)
            self.model.load_state_dict(state["model"])
            if self.averaged is not None:
                self.averaged.load_state_dict(state["averaged"])
            self.optimizer.load_state_dict(state["optimizer"])
            self.scheduler.load_state_dict(state["scheduler"])
            start, finished = int(state["epoch"]) + 1, bool(state.get("finished", False))
            history = (
                [h for h in json.loads((out / "history.json").read_text()) if h["epoch"] < start]
                if (out / "history.json").is_file()
                else []
            )
            best = max(history, key=score, default=None)
            if start >= cfg.epochs or (finished and not resume):
                log.info("%s: training already complete (epoch %d); pass --resume with more --epochs to continue", out, start)
                return self._report(best, history, skipped=True)
            log.info("%s: resuming at epoch %d", out, start)
        rng_val = derive_rng(cfg.seed, "val")
        val_ids = self.split["val_scenes"]
        val_samples = (
            self._samples(rng_val, cfg.val_samples, val_ids, self.eval_cache, augment=False) if val_ids and cfg.val_samples else []
        )
        val_batches = [_batch(val_samples[i : i + cfg.batch_size]) for i in range(0, len(val_samples), cfg.batch_size)]
        print(
            f"GG-CNN training: network {cfg.network} ({count_parameters(self.model):,} parameters), {len(self.split['train_scenes'])} train / "
            f"{len(val_ids)} val scenes, held-out objects {list(self.heldout) or 'none'}, device {self.device}, {self.threads} threads, {self.precision}"
            f"{' (auto)' if cfg.precision == 'auto' else ''}, sensor model {cfg.sensor}"
        )
        print("\n".join(balance_lines(self.balance)))
        t0 = time.perf_counter()
        steps = self.steps_per_epoch
        for epoch in range(start, cfg.epochs):
            rng = derive_rng(cfg.seed, "epoch", epoch)
            self.model.train()
            losses, seen = [], 0
            bar = range(steps)
            if self.progress:
                from tqdm import tqdm

                bar = tqdm(bar, desc=f"epoch {epoch + 1}/{cfg.epochs}", unit="batch", leave=False)
            t_epoch = time.perf_counter()
            order = (
                iter(epoch_order(self.split["train_scenes"], cfg.scene_crops, self.train_cache.capacity, rng)) if cfg.scene_crops else None
            )
            for _ in bar:
                x, y, w = _batch(
                    self._samples(rng, cfg.batch_size, self.split["train_scenes"], self.train_cache, True, self.heldout, order)
                )
                loss, _ = self._forward(x, y, w)
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                self.optimizer.step()
                self.scheduler.step()
                if self.averaged is not None:
                    self.averaged.update_parameters(self.model)
                losses.append(float(loss.detach()))
                seen += len(x)
                if self.progress:
                    bar.set_postfix(loss=f"{np.mean(losses[-10:]):.4f}")
                if cfg.time_limit_s and time.perf_counter() - t0 > cfg.time_limit_s:
                    break
            train_s = time.perf_counter() - t_epoch
            record = {
                "epoch": epoch,
                "train_loss": float(np.mean(losses)),
                **self._val_losses(val_batches),
                "val_quality_std": self._quality_spread(val_batches),
                "lr": self.optimizer.param_groups[0]["lr"],
                "train_images_per_s": seen / max(train_s, 1e-9),
                **self._accuracy(),
                "elapsed_s": time.perf_counter() - t0,
            }
            history.append(record)
            if len(history) == 1 and selection_images(record) < FEW_SELECTION_IMAGES:
                print(
                    f"warning: the best epoch is chosen on {selection_images(record)} images (validation and held-out objects), "
                    f"fewer than {FEW_SELECTION_IMAGES}: the choice is close to chance; render more scenes or raise --val-fraction"
                )
            if record["val_quality_std"] is not None and record["val_quality_std"] < DEAD_SPREAD:
                print(
                    f"warning: epoch {epoch + 1}: the network's quality map is the same everywhere (its units died); "
                    f"train again with --restart and a lower --lr (now {cfg.lr:g}) or more --warmup-steps (now {cfg.warmup_steps})"
                )
            if best is None or score(record) > score(best):
                best = record
                save_model(out, self.evaluated, self._meta(epoch, record))
            stop = bool(cfg.time_limit_s and time.perf_counter() - t0 > cfg.time_limit_s)
            finished = stop or epoch + 1 >= cfg.epochs
            save_state(
                out / LAST,
                {
                    "model": self.model.state_dict(),
                    **({"averaged": self.averaged.state_dict()} if self.averaged is not None else {}),
                    "optimizer": self.optimizer.state_dict(),
                    "scheduler": self.scheduler.state_dict(),
                    "epoch": epoch,
                    "finished": finished,
                },
            )
            write_json_atomic(out / "history.json", history)
            plot_history(history, out / "curves.png")
            print(epoch_line(record, cfg.top_k))
            if stop:
                print(f"time limit of {cfg.time_limit_s:.0f} s reached after epoch {epoch + 1}")
                break
        return self._report(best, history)

    def _report(self, best, history, skipped: bool = False) -> dict:
        return {"out": str(self.out), "best": best, "epochs_run": len(history), "skipped": skipped, "heldout_objects": list(self.heldout)}


def lr_factor(step: int, total_steps: int, warmup_steps: int, schedule: str) -> float:
    """Learning rate of optimiser step ``step`` (0-based) as a fraction of ``lr``: a linear warm-up over the first
    ``warmup_steps`` (the early, large Adam steps otherwise switch off most of GG-CNN's ReLUs for good), then
    constant or a cosine from 1 down to 5 % at ``total_steps``."""
    if step < warmup_steps:
        return (step + 1) / warmup_steps
    if schedule == "constant" or total_steps <= warmup_steps:
        return 1.0
    t = min((step - warmup_steps) / (total_steps - warmup_steps), 1.0)
    return 0.05 + 0.95 * 0.5 * (1.0 + math.cos(math.pi * t))


def train(dataset, out, cfg: TrainConfig, resume: bool = False, restart: bool = False, progress: bool = True) -> dict:
    """Train (or continue) a GG-CNN; see the module docstring for what is written."""
    return Trainer(dataset, out, cfg, restart=restart, progress=progress).run(resume=resume)


__all__ = ["train", "Trainer"]
