"""Pretraining a tactile encoder (`learned.tactile.encoder`) on the tactile corpus
(``make tactile-corpus``), self-supervised (`learned.tactile.pretraining`), then frozen.

Every simulated row of the corpus (the generator's grasps and their perturbations) is a
signature: pressures, settled joint angles and, as the force-alignment target only, the
link wrenches. Objects, not rows, are split: ``val_fraction`` of the corpus's objects (a
seeded pick) are held out and give the validation loss and the force-alignment R^2 the run
is selected on; the rest train. Every object must be in the training pool (seen, outside the
frozen holdout). The wrench scale of the force head is each component's standard deviation
over the training rows, fixed before the first step.

`train(config, out_dir)` keeps a `learned.training.run_directory.RunDirectory` (a checkpoint every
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
from learned.provenance import Provenance
from learned.tactile.corpus import DEFAULT_CORPUS, Signatures, read_signatures, split_objects
from learned.tactile.encoder import ENCODERS, TactileEncoder, TactileEncoderConfig
from learned.tactile.pretraining import AugmentConfig, PretrainingWeights, pretraining_loss, wrench_r2
from learned.training.checks import check_config
from learned.training.optim import OptimConfig, make_optimizer
from learned.training.run_directory import RunDirectory, run_trainer, step_options, step_overrides, trainer_parser
from object_models.holdout import training_pool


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
    optim: OptimConfig = field(default_factory=OptimConfig)
    val_fraction: float = 0.1
    seed: int = 0
    threads: int = 0  # torch threads (0: torch's default)
    device: str = "cpu"

    def __post_init__(self):
        check_config(self)
        if self.kind not in ENCODERS:
            raise ValueError(f"tactile encoder kind '{self.kind}': expected one of {sorted(ENCODERS)}")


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
    opt = make_optimizer(encoder.parameters(), config.optim)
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


def parser() -> argparse.ArgumentParser:
    """``palmgrasp train tactile-encoder``'s options."""
    options = trainer_parser("tactile-encoder", __doc__, TactileTrainConfig)
    options.add_argument("--kind", choices=sorted(ENCODERS), default=None, help="graph (default) or mlp")
    step_options(options, DEFAULT_CORPUS)
    return options


def main(argv=None) -> None:
    args = parser().parse_args(argv)
    run_trainer("tactile-encoder", TactileTrainConfig, args.config,
                {"kind": args.kind, **step_overrides(args)}, train, args.out)


if __name__ == "__main__":
    main()
