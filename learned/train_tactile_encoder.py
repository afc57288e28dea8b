"""Pretraining a tactile encoder (`learned.tactile.encoder`) on the tactile corpus
(``make tactile-corpus``), self-supervised (`learned.tactile.pretraining`), then frozen.

Every simulated row of the corpus (the generator's grasps and their perturbations) is a
signature: pressures, settled joint angles and, as the force-alignment target only, the
link wrenches. Objects, not rows, are split: ``val_fraction`` of the corpus's objects (a
seeded pick) are held out and give the validation loss and the force-alignment R^2 the run
is selected on; the rest train. Every object must be in the training pool (seen, outside the
frozen holdout). The wrench scale of the force head is each component's standard deviation
over the training rows, fixed before the first step.

`train(config, out_dir)` keeps a `learned.run_directory.RunDirectory` (a checkpoint every
``steps_per_epoch`` steps, resumed from the latest) and writes ``out_dir/model/`` with the ids
it trained and was selected on as provenance.
"""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from hand_models import HandSpec
from learned.grasp_dataset import GraspDataset
from learned.provenance import Provenance
from learned.run_directory import RunDirectory, run_trainer
from learned.tactile.encoder import ENCODERS, TactileEncoder, TactileEncoderConfig
from learned.tactile.pretraining import AugmentConfig, PretrainingWeights, pretraining_loss, wrench_r2
from object_models.holdout import training_pool

DEFAULT_CORPUS = ("runs/tactile/seen",)
SIGNATURE_FIELDS = ("pressure", "joint_angles", "contact_wrenches")


@dataclass
class TactileTrainConfig:
    """Every hyper-parameter of a run; ``encoder``'s hand fields and wrench scale are filled in
    by `train` (from the hand and the training rows)."""

    kind: str = "graph"  # a key of ENCODERS
    corpus: tuple[str, ...] = DEFAULT_CORPUS
    encoder: TactileEncoderConfig = field(default_factory=TactileEncoderConfig)
    augmentation: AugmentConfig = field(default_factory=AugmentConfig)
    weights: PretrainingWeights = field(default_factory=PretrainingWeights)
    steps: int = 3000
    steps_per_epoch: int = 250
    batch_size: int = 256
    lr: float = 1e-3
    weight_decay: float = 1e-4
    warmup_steps: int = 100
    grad_clip: float = 1.0
    val_fraction: float = 0.1
    seed: int = 0
    threads: int = 0  # torch threads (0: torch's default)
    device: str = "cpu"

    def __post_init__(self):
        if self.kind not in ENCODERS:
            raise ValueError(f"tactile encoder kind '{self.kind}': expected one of {sorted(ENCODERS)}")


@dataclass
class Signatures:
    """Signatures of some objects' simulated rows: pressure (N, T), joint_angles (N, 20),
    contact_wrenches (N, 16, 6), and the rows' grasps q (N, 29), success (N,) and
    object_index (N,) into ``object_ids``."""

    object_ids: list[str]
    pressure: torch.Tensor
    joint_angles: torch.Tensor
    contact_wrenches: torch.Tensor
    q: torch.Tensor
    success: torch.Tensor
    object_index: torch.Tensor

    def of_objects(self, ids) -> Signatures:
        """The rows of the objects ``ids`` (re-indexed)."""
        keep_ids = [oid for oid in self.object_ids if oid in set(ids)]
        old = torch.tensor([self.object_ids.index(oid) for oid in keep_ids], dtype=torch.long)
        rows = torch.isin(self.object_index, old)
        new_index = torch.full((len(self.object_ids),), -1, dtype=torch.long)
        new_index[old] = torch.arange(len(old))
        return Signatures(keep_ids, self.pressure[rows], self.joint_angles[rows], self.contact_wrenches[rows],
                          self.q[rows], self.success[rows], new_index[self.object_index[rows]])


def read_signatures(corpus, splits=("seen",)) -> Signatures:
    """The simulated rows of the dataset directories ``corpus`` (objects of ``splits``)."""
    dataset = GraspDataset([Path(p) for p in corpus], splits=splits)
    columns = dataset.columns((*SIGNATURE_FIELDS, "q", "success", "simulated", "object_index"))
    rows = columns["simulated"]
    if not rows.any():
        raise ValueError(f"tactile corpus {list(corpus)}: no simulated rows (every grasp failed the pre-check)")
    if torch.isnan(columns["joint_angles"][rows]).any():
        raise ValueError(f"tactile corpus {list(corpus)}: rows without settled joint angles (a schema v2 build); "
                         f"rebuild it with `make tactile-corpus`")
    return Signatures(dataset.object_ids, *(columns[k][rows] for k in (*SIGNATURE_FIELDS, "q", "success",
                                                                       "object_index")))


def split_objects(object_ids: list[str], val_fraction: float, seed: int) -> tuple[list[str], list[str]]:
    """(training ids, validation ids): a seeded pick of ``val_fraction`` of the objects, at least one."""
    order = np.random.default_rng(seed + 1).permutation(len(object_ids))
    n_val = max(1, int(round(val_fraction * len(object_ids))))
    return sorted(object_ids[i] for i in order[n_val:]), sorted(object_ids[i] for i in order[:n_val])


def wrench_scale(wrenches: torch.Tensor) -> tuple[float, ...]:
    """Per component of [tau, f], the standard deviation over every link and row (floored)."""
    return tuple(float(v) for v in wrenches.reshape(-1, 6).double().std(0).clamp(min=1e-6))


@torch.no_grad()
def evaluate(encoder: TactileEncoder, data: Signatures, config: TactileTrainConfig,
             batches: int = 4) -> dict[str, float]:
    """Validation loss with fixed randomness (comparable across epochs) and the force
    alignment's R^2 on every row of ``data``."""
    encoder.eval()
    generator = torch.Generator(device=config.device).manual_seed(12345)
    picks = torch.randint(len(data.pressure), (batches, config.batch_size), generator=torch.Generator().manual_seed(1))
    loss = np.mean([pretraining_loss(encoder, *_batch(data, pick, config.device), config.augmentation,
                                     config.weights, generator)[0].item() for pick in picks])
    predicted = torch.cat([encoder.predict_wrenches(encoder.embed(p, j).links)
                           for p, j in zip(data.pressure.split(1024), data.joint_angles.split(1024))])
    r2 = wrench_r2(predicted.cpu(), data.contact_wrenches)
    encoder.train()
    return {"val_loss": float(loss), **{f"val_r2_{k}": v for k, v in r2.items()}}


def _batch(data: Signatures, rows: torch.Tensor, device) -> tuple[torch.Tensor, ...]:
    return tuple(t[rows].to(device) for t in (data.pressure, data.joint_angles, data.contact_wrenches))


def train(config: TactileTrainConfig, out_dir, library=None) -> Path:
    """Runs (or resumes) a pretraining run into ``out_dir``; returns the final model's directory."""
    hand = HandSpec.load()
    signatures = read_signatures(config.corpus)
    if library is None:
        from object_models import ObjectLibrary
        library = ObjectLibrary.default()
    allowed = set(training_pool(library))
    outside = [oid for oid in signatures.object_ids if oid not in allowed]
    if outside:
        raise ValueError(f"train tactile-encoder: corpus objects outside the training pool (unseen or seen "
                         f"holdout): {outside[:5]}")
    fit_ids, val_ids = split_objects(signatures.object_ids, config.val_fraction, config.seed)
    fit, val = signatures.of_objects(fit_ids), signatures.of_objects(val_ids)
    config = dataclasses.replace(config, encoder=dataclasses.replace(
        config.encoder.with_hand(hand), wrench_scale=wrench_scale(fit.contact_wrenches)))
    run = RunDirectory(out_dir, config)
    if config.threads:
        torch.set_num_threads(config.threads)

    torch.manual_seed(config.seed)  # the run's entry point: module initialisation
    encoder = ENCODERS[config.kind](config.encoder, hand).to(config.device).train()
    opt = torch.optim.AdamW(encoder.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    rng = np.random.default_rng(config.seed)
    generator = torch.Generator(device=config.device).manual_seed(config.seed)

    def step():
        rows = torch.from_numpy(rng.integers(0, len(fit.pressure), config.batch_size))
        loss, terms = pretraining_loss(encoder, *_batch(fit, rows, config.device), config.augmentation,
                                       config.weights, generator)
        loss.backward()
        return {"loss": loss.item(), **terms}

    run.train_steps(encoder, opt, rng, generator, config, step, lambda: evaluate(encoder, val, config),
                    f"tactile encoder ({config.kind})")
    return run.save_model(encoder.eval(), Provenance(trained_on=tuple(fit_ids), selected_on=tuple(val_ids)))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="palmgrasp train tactile-encoder", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--kind", choices=sorted(ENCODERS), default=None, help="graph (default) or mlp")
    parser.add_argument("--corpus", nargs="+", default=None, help=f"dataset directories (default: {DEFAULT_CORPUS})")
    parser.add_argument("--steps", type=int, default=None)
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--config", type=Path, default=None, help="YAML of TactileTrainConfig fields, strict")
    args = parser.parse_args(argv)
    run_trainer("tactile-encoder", TactileTrainConfig, args.config,
                {"kind": args.kind, "corpus": tuple(args.corpus) if args.corpus else None, "steps": args.steps,
                 "threads": args.threads}, train, args.out)


if __name__ == "__main__":
    main()
