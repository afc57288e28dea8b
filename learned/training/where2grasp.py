"""Training Where2Grasp: Point-MAE pretraining on the seen objects, then supervised training
on the analytic target (Eq. 1-2) with rigid, scaling and partial-view augmentation.

`train(config, out_dir)` keeps a `learned.training.run_directory.RunDirectory`: a checkpoint after every
epoch, resumed from the latest one, history.jsonl, and finally `out_dir/model/` with the ids it
was trained and validated on as provenance. Only `ObjectLibrary.training_ids()` (the seen split)
is used; validation holds out a few of them. ``--config`` is a YAML file of `TrainConfig` fields,
read strictly (an unknown key is an error naming it).
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from scipy.stats import spearmanr
from tqdm import tqdm

from learned.points.augment import augment
from learned.points.point_mae import MAEHeadConfig, PointMAEPretrainer
from learned.provenance import Provenance
from learned.training.checkpoints import load_optimizer
from learned.training.checks import check_config, each, held_out_split, number, whole
from learned.training.optim import OptimConfig, make_optimizer, optimizer_step
from learned.training.run_directory import RunDirectory, run_trainer, trainer_parser
from learned.where2grasp.losses import where2grasp_loss
from learned.where2grasp.model import Where2Grasp, Where2GraspConfig
from learned.where2grasp.target import AnchorTargetConfig, HandGeometry, analytic_target
from object_models.library import seeded_pick

log = logging.getLogger(__name__)


@dataclass
class TrainConfig:
    """Every hyper-parameter of a run."""

    seed: int = 0
    object_ids: list[str] = field(default_factory=list)  # seen ids to use; empty: a seeded pick
    max_objects: int = 140  # size of the seeded pick when object_ids is empty
    val_fraction: float = 0.1  # held-out seen objects, for the per-epoch Spearman
    scales: list[float] = field(default_factory=lambda: [0.85, 1.0, 1.15])  # scaling augmentation (targets per scale)
    model: Where2GraspConfig = field(default_factory=Where2GraspConfig)
    mae: MAEHeadConfig = field(default_factory=MAEHeadConfig)
    pretrain_epochs: int = 6
    pretrain_lr: float = 1e-3
    epochs: int = 80
    steps_per_epoch: int = 32
    batch_size: int = 16
    optim: OptimConfig = field(default_factory=lambda: OptimConfig(weight_decay=0.05, warmup_steps=20))
    encoder_lr_factor: float = 0.5  # the pretrained encoder's learning rate, relative to optim.lr
    lambda_reg: float = 1.0
    lambda_rank: float = 0.1  # PL gradients on bounded scores are ~10x Huber's per point
    huber_delta: float = 0.1
    rank_temperature: float = 1.0
    partial_probability: float = 0.5
    jitter: float = 0.0005  # m, Gaussian noise on the coordinates
    threads: int | None = None  # torch CPU threads (None: torch's default)
    device: str = "cpu"

    def __post_init__(self):
        check_config(self, {"max_objects": whole(1), "scales": each(number(0.0, above=True)),
                            "pretrain_epochs": whole(0), "pretrain_lr": number(0.0, above=True),
                            "encoder_lr_factor": number(0.0, above=True), "lambda_reg": number(0.0),
                            "lambda_rank": number(0.0), "huber_delta": number(0.0, above=True),
                            "rank_temperature": number(0.0, above=True), "partial_probability": number(0.0, 1.0),
                            "jitter": number(0.0)})


@dataclass
class ObjectTargets:
    id: str
    points_O: np.ndarray  # (N, 3)
    normals_O: np.ndarray
    targets: np.ndarray  # (S, N), one per scale
    masks: np.ndarray  # (S, N) bool


def pick_objects(library, config: TrainConfig) -> list[str]:
    """The run's seen ids: config.object_ids (checked against training_ids), or the first
    `max_objects` of a shuffle of training_ids seeded with config.seed."""
    seen = library.training_ids()
    if config.object_ids:
        foreign = sorted(set(config.object_ids) - set(seen))
        if foreign:
            raise ValueError(f"TrainConfig.object_ids: {len(foreign)} ids are not training ids: {foreign[:5]}")
        return list(config.object_ids)
    return seeded_pick(seen, config.max_objects, config.seed)


def build_targets(ids: list[str], scales: list[float], cache_file: Path, library=None) -> list[ObjectTargets]:
    """Targets of every object at every scale, cached in `cache_file` (npz); failures are logged and skipped."""
    if cache_file.is_file():
        with np.load(cache_file) as data:
            if list(data["scales"]) == list(scales):
                done = {str(i): k for k, i in enumerate(data["ids"])}
                if all(i in done for i in ids):
                    return [ObjectTargets(i, data["points"][done[i]], data["normals"][done[i]],
                                          data["targets"][done[i]], data["masks"][done[i]]) for i in ids]
    if library is None:
        from object_models import ObjectLibrary
        library = ObjectLibrary.default()
    hand = HandGeometry.from_hand()
    out = []
    for object_id in tqdm(ids, desc="targets", unit="obj"):
        try:
            asset = library.load(object_id)
            pairs = [analytic_target(asset.points_O, asset.normals_O, asset.sdf, hand, AnchorTargetConfig(), s)
                     for s in scales]
        except Exception as e:  # one bad object does not stop the run
            log.warning("object '%s' skipped: %s", object_id, e)
            continue
        out.append(ObjectTargets(object_id, asset.points_O.astype(np.float32), asset.normals_O.astype(np.float32),
                                 np.stack([t for t, _ in pairs]).astype(np.float32), np.stack([m for _, m in pairs])))
    cache_file.parent.mkdir(parents=True, exist_ok=True)
    np.savez(cache_file, ids=np.array([o.id for o in out]), scales=np.array(scales),
             points=np.stack([o.points_O for o in out]), normals=np.stack([o.normals_O for o in out]),
             targets=np.stack([o.targets for o in out]), masks=np.stack([o.masks for o in out]))
    return out


def make_batch(objects: list[ObjectTargets], config: TrainConfig, rng: np.random.Generator):
    """Augmented clouds (B, N, 3), targets (B, N) and masks (B, N), as float32 / bool tensors."""
    P, T, M = [], [], []
    for _ in range(config.batch_size):
        o = objects[rng.integers(len(objects))]
        k = rng.integers(len(config.scales))
        p, _, index = augment(o.points_O * config.scales[k], o.normals_O, rng, config.partial_probability,
                              jitter=config.jitter)
        P.append(p)
        T.append(o.targets[k][index])
        M.append(o.masks[k][index])

    def as_t(a, dt):
        return torch.as_tensor(np.stack(a), dtype=dt, device=config.device)

    return as_t(P, torch.float32), as_t(T, torch.float32), as_t(M, torch.bool)


def _optimizer(config: TrainConfig, phase: str, model: Where2Grasp, mae: PointMAEPretrainer):
    if phase == "pretrain":
        groups = [{"params": mae.parameters(), "lr": config.pretrain_lr}]
    else:
        enc = list(model.encoder.parameters())
        ids = {id(p) for p in enc}
        rest = [p for p in model.parameters() if id(p) not in ids]
        groups = [{"params": enc, "lr": config.optim.lr * config.encoder_lr_factor}, {"params": rest}]
    return make_optimizer(groups, config.optim)


def _checkpoint_tensors(model: Where2Grasp, mae: PointMAEPretrainer) -> dict[str, torch.Tensor]:
    tensors = {f"model.{k}": v for k, v in model.state_dict().items()}
    tensors.update({f"mae.{k}": v for k, v in mae.state_dict().items() if not k.startswith("encoder.")})
    return tensors


def validation_spearman(model: Where2Grasp, objects: list[ObjectTargets], scale_index: int) -> float:
    """Mean per-object Spearman of predicted vs analytic scores over the masked points (full clouds, in O)."""
    if not objects:
        return float("nan")
    rhos = []
    for o in objects:
        m = o.masks[scale_index]
        s = model.predict(o.points_O)
        if m.sum() > 2 and np.ptp(o.targets[scale_index][m]) > 0:
            rhos.append(spearmanr(s[m], o.targets[scale_index][m]).statistic)
    return float(np.mean(rhos)) if rhos else float("nan")


def train(config: TrainConfig, out_dir, library=None) -> Path:
    """Runs (or resumes) a training run into `out_dir`; returns the directory of the final model."""
    if library is None:
        from object_models import ObjectLibrary
        library = ObjectLibrary.default()
    ids = pick_objects(library, config)
    held_out_split(len(ids), config.val_fraction, config.seed, "train where2grasp")  # before the claim
    run = RunDirectory(out_dir, config)
    if config.threads:
        torch.set_num_threads(config.threads)
    objects = build_targets(ids, config.scales, run.out_dir / "targets.npz", library)
    val_index, fit_index = held_out_split(len(objects), config.val_fraction, config.seed, "train where2grasp")
    val = [objects[i] for i in val_index]
    fit = [objects[i] for i in fit_index]
    unit_scale = int(np.argmin(np.abs(np.array(config.scales) - 1.0)))

    torch.manual_seed(config.seed)  # the run's entry point: module initialisation
    model = Where2Grasp(config.model).to(config.device)
    mae = PointMAEPretrainer(model.encoder, config.mae).to(config.device)
    rng = np.random.default_rng(config.seed)
    gen = torch.Generator(device=config.device).manual_seed(config.seed)
    total_epochs = config.pretrain_epochs + config.epochs
    start = 0

    def phase_of(epoch: int) -> str:
        return "pretrain" if epoch < config.pretrain_epochs else "supervised"

    opt_phase = phase_of(0)
    opt = _optimizer(config, opt_phase, model, mae)
    resumed = run.resume(rng, gen)
    if resumed is not None:
        tensors, last = resumed.tensors, resumed.state["epoch"]
        model.load_state_dict({k[6:]: v for k, v in tensors.items() if k.startswith("model.")})
        mae.load_state_dict({k[4:]: v for k, v in tensors.items() if k.startswith("mae.")}, strict=False)
        start = last + 1
        opt_phase = phase_of(min(start, total_epochs - 1))
        opt = _optimizer(config, opt_phase, model, mae)
        if opt_phase == phase_of(last):
            load_optimizer(opt, resumed.optimizer)
        print(f"resuming from {resumed.checkpoint.name}: epoch {start} of {total_epochs}")

    for epoch in range(start, total_epochs):
        phase = phase_of(epoch)
        if phase != opt_phase:
            opt_phase, opt = phase, _optimizer(config, phase, model, mae)
        phase_epoch = epoch if phase == "pretrain" else epoch - config.pretrain_epochs
        phase_total = (config.pretrain_epochs if phase == "pretrain" else config.epochs) * config.steps_per_epoch
        model.train()
        mae.train()
        sums: dict[str, float] = {}
        t0 = time.time()
        bar = tqdm(range(config.steps_per_epoch), desc=f"{phase} {phase_epoch + 1}/"
                   f"{config.pretrain_epochs if phase == 'pretrain' else config.epochs}", unit="step")
        def compute() -> dict[str, float]:
            points, target, mask = make_batch(fit, config, rng)
            if phase == "pretrain":
                loss = mae(points, gen)
                terms = {"chamfer": loss.item()}
            else:
                loss, terms = where2grasp_loss(model(points), target, mask, config.lambda_reg, config.lambda_rank,
                                               config.huber_delta, config.rank_temperature)
            loss.backward()
            return {**terms, "loss": loss.item()}

        for step in bar:
            terms = optimizer_step(opt, config.optim, phase_epoch * config.steps_per_epoch + step, phase_total,
                                   compute)
            for k, v in terms.items():
                sums[k] = sums.get(k, 0.0) + v
            bar.set_postfix({k: f"{v / (step + 1):.4f}" for k, v in sums.items()})
        record = {"epoch": epoch, "phase": phase, "seconds": round(time.time() - t0, 2),
                  **{k: v / config.steps_per_epoch for k, v in sums.items()}}
        if phase == "supervised":
            rho = validation_spearman(model, val, unit_scale)
            record["val_spearman"] = rho if np.isfinite(rho) else None
        run.log(record)
        print(json.dumps(record))
        run.save_checkpoint(epoch, _checkpoint_tensors(model, mae), opt, rng, gen, epoch=epoch)
    return run.save_model(model, Provenance(trained_on=tuple(o.id for o in fit), selected_on=tuple(o.id for o in val)))


INT_OPTIONS = ("pretrain_epochs", "epochs", "steps_per_epoch", "batch_size", "max_objects", "threads", "seed")


def parser() -> argparse.ArgumentParser:
    """``palmgrasp train where2grasp``'s options."""
    options = trainer_parser("where2grasp", __doc__, TrainConfig)
    for name in INT_OPTIONS:
        options.add_argument("--" + name.replace("_", "-"), type=int,
                             help=f"TrainConfig.{name} (default: the config's)")
    return options


def main(argv=None) -> None:
    args = parser().parse_args(argv)
    run_trainer("where2grasp", TrainConfig, args.config, {n: getattr(args, n) for n in INT_OPTIONS}, train, args.out)


if __name__ == "__main__":
    main()
