"""Training the tactile refiner (`learned.refiner.model`) on the tactile corpus (``make tactile-corpus``).

Every simulated generator grasp b of the corpus gives its tactile embedding z_t(b) (the frozen
encoder on b's settled pressures and joint angles) and these rows:
- critic rows: (q_b, z_t(b), y_b), and for each perturbed row p of b, (q_p, z_t(b), y_p): the
  outcome of a small move scored with the signature read before the move, exactly what the
  critic meets at test time (the refined q' is not verified again);
- actor rows: (q_b, z_t(b), y_b).
The cloud feature of each object is the frozen `GraspDiffusion.object_feature` of the shipped
unanchored model. Objects are split as the encoder's trainer splits them (`split_objects`,
same ``val_fraction`` and ``seed``): the refiner trains on the same objects and is selected
on the same held-out seen objects; every object must be in the training pool.

Each step: the critic ensemble's class-weighted BCE on a batch of critic rows (each member
with its own fixed Poisson(1) bootstrap weight per row), and the actor loss (Eq. 4) on a
batch of actor rows in a random phase (joints or pose), whose gradient goes to the actor's
parameters only. `train(config, out_dir)` keeps a `RunDirectory` (checkpoints, resume,
history with the validation AUC of the critic) and writes ``out_dir/model/``.
"""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from learned.classifier_metrics import roc_auc
from learned.diffusion.grasp_diffusion import UNANCHORED_WEIGHTS, GraspDiffusion
from learned.provenance import Provenance
from learned.refiner.model import ActorLossWeights, RefinerConfig, TactileRefiner, refiner_config_for
from learned.refiner.perturbation import KINDS
from learned.refiner.rows import RefinerRows, cloud_features, load_encoder, refiner_rows
from learned.tactile.corpus import DEFAULT_CORPUS, split_objects
from learned.tactile.encoder import ENCODERS
from learned.training.checks import check_config
from learned.training.optim import OptimConfig, make_optimizer
from learned.training.run_directory import RunDirectory, run_trainer, step_options, step_overrides, trainer_parser
from object_models.holdout import training_pool


@dataclass
class RefinerTrainConfig:
    """Every hyper-parameter of a run. ``encoder``: the tactile encoder kind (``graph``,
    ``mlp``) whose shipped weights (or ``encoder_weights``) give z_t, or ``none`` for the
    "without tactile" ablation."""

    corpus: tuple[str, ...] = DEFAULT_CORPUS
    encoder: str = "graph"
    encoder_weights: str = ""
    refiner: RefinerConfig = field(default_factory=RefinerConfig)  # encoder fields filled in by train
    actor_loss: ActorLossWeights = field(default_factory=ActorLossWeights)
    steps: int = 3000
    steps_per_epoch: int = 250
    batch_size: int = 256
    optim: OptimConfig = field(default_factory=OptimConfig)
    val_fraction: float = 0.1
    seed: int = 0
    threads: int = 0
    device: str = "cpu"

    def __post_init__(self):
        check_config(self)
        if self.encoder not in (*ENCODERS, "none"):
            raise ValueError(f"refiner encoder '{self.encoder}': expected one of {[*ENCODERS, 'none']}")


@torch.no_grad()
def validation(refiner: TactileRefiner, rows: RefinerRows) -> dict[str, float]:
    """The critic ensemble's ROC AUC on the held-out rows: the generator's grasps and the
    perturbed ones; the actor's mean change of the ensemble value in one pose step."""
    refiner.eval()
    value = torch.cat([refiner.q_value(*rows.features(chunk)) for chunk in torch.arange(len(rows.q)).split(4096)])
    base = rows.actor
    actor = torch.nonzero(base).flatten()
    q, z, cloud = rows.features(actor)
    moved = refiner.q_value(refiner.propose(q, z, cloud, "pose"), z, cloud)
    refiner.train()
    return {"val_auc": roc_auc(value[base].numpy(), rows.success[base].numpy()),
            "val_auc_perturbed": roc_auc(value[~base].numpy(), rows.success[~base].numpy()),
            "val_actor_gain": float((moved - value[actor]).mean())}


def train(config: RefinerTrainConfig, out_dir, library=None) -> Path:
    """Runs (or resumes) a refiner training run into ``out_dir``; returns the final model's directory."""
    if library is None:
        from object_models import ObjectLibrary
        library = ObjectLibrary.default()
    if config.threads:
        torch.set_num_threads(config.threads)
    encoder = load_encoder(config.encoder, config.encoder_weights)
    diffusion = GraspDiffusion.from_pretrained(UNANCHORED_WEIGHTS)
    rows = refiner_rows(config.corpus, encoder, cloud_features(diffusion, library))
    allowed = set(training_pool(library))
    outside = [oid for oid in rows.object_ids if oid not in allowed]
    if outside:
        raise ValueError(f"train refiner: corpus objects outside the training pool (unseen or seen holdout): "
                         f"{outside[:5]}")
    fit_ids, val_ids = split_objects(rows.object_ids, config.val_fraction, config.seed)
    in_fit = torch.isin(rows.object_index, torch.tensor([rows.object_ids.index(o) for o in fit_ids]))
    fit, val = rows.subset(in_fit), rows.subset(~in_fit)
    if not fit.actor.any():
        raise ValueError(f"tactile corpus {list(config.corpus)}: the {len(fit_ids)} training object(s) have no "
                         f"simulated generator grasps to train on")
    sizes = {k: getattr(config.refiner, k) for k in ("hidden", "members", "step")}
    config = dataclasses.replace(config, refiner=refiner_config_for(encoder, diffusion.config.encoder.feature_dim,
                                                                    **sizes))
    run = RunDirectory(out_dir, config)

    torch.manual_seed(config.seed)
    refiner = TactileRefiner(config.refiner).to(config.device).train()
    opt = make_optimizer(refiner.parameters(), config.optim)
    rng = np.random.default_rng(config.seed)
    generator = torch.Generator().manual_seed(config.seed)
    bootstrap = torch.from_numpy(np.random.default_rng(config.seed + 2).poisson(
        1.0, (config.refiner.members, len(fit.q)))).float()
    actor_rows = torch.nonzero(fit.actor).flatten()

    def step():
        critic_batch = torch.from_numpy(rng.integers(0, len(fit.q), config.batch_size))
        critic = refiner.critic_loss(*fit.features(critic_batch), fit.success[critic_batch],
                                     bootstrap[:, critic_batch])
        actor_batch = actor_rows[torch.from_numpy(rng.integers(0, len(actor_rows), config.batch_size))]
        phase = KINDS[int(rng.integers(len(KINDS)))]
        actor, terms = refiner.actor_loss(*fit.features(actor_batch), fit.success[actor_batch], phase,
                                          config.actor_loss)
        critic.backward(inputs=refiner.critic_parameters())
        for p, g in zip(refiner.actor_parameters(), torch.autograd.grad(actor, refiner.actor_parameters())):
            p.grad = g
        return {"critic_loss": critic.item(), "actor_loss": actor.item(), **terms}

    run.train_steps(refiner, opt, rng, generator, config, step, lambda: validation(refiner, val),
                    f"refiner ({config.encoder})")
    return run.save_model(refiner.eval(), Provenance(trained_on=tuple(fit_ids), selected_on=tuple(val_ids)))


def parser() -> argparse.ArgumentParser:
    """``palmgrasp train refiner``'s options."""
    options = trainer_parser("refiner", __doc__, RefinerTrainConfig)
    options.add_argument("--encoder", choices=[*ENCODERS, "none"], default=None,
                         help="the tactile encoder whose z_t it reads (default graph; none: without tactile)")
    step_options(options, DEFAULT_CORPUS)
    return options


def main(argv=None) -> None:
    args = parser().parse_args(argv)
    run_trainer("refiner", RefinerTrainConfig, args.config,
                {"encoder": args.encoder, **step_overrides(args)}, train, args.out)


if __name__ == "__main__":
    main()
