"""Training the tactile refiner (`learned.refiner`) on the tactile corpus (``make tactile-corpus``).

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
from learned.grasp_dataset import GraspDataset
from learned.grasp_diffusion import UNANCHORED_WEIGHTS, GraspDiffusion
from learned.grasp_perturbation import KINDS
from learned.grasp_shards import NO_PERTURBATION
from learned.provenance import Provenance
from learned.refiner import ActorLossWeights, RefinerConfig, TactileRefiner, refiner_config_for
from learned.run_directory import RunDirectory, run_trainer
from learned.tactile.encoder import ENCODERS, TactileEncoder
from learned.train_tactile_encoder import DEFAULT_CORPUS, split_objects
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
    lr: float = 1e-3
    weight_decay: float = 1e-4
    warmup_steps: int = 100
    grad_clip: float = 1.0
    val_fraction: float = 0.1
    seed: int = 0
    threads: int = 0
    device: str = "cpu"

    def __post_init__(self):
        if self.encoder not in (*ENCODERS, "none"):
            raise ValueError(f"refiner encoder '{self.encoder}': expected one of {[*ENCODERS, 'none']}")


@dataclass
class RefinerRows:
    """Critic rows (q, z_t, cloud feature, success, object index) and which of them are actor
    rows (the generator's own grasps); ``object_ids`` index the cloud features."""

    object_ids: list[str]
    q: torch.Tensor
    z_t: torch.Tensor | None
    cloud: torch.Tensor
    object_index: torch.Tensor
    success: torch.Tensor
    actor: torch.Tensor

    def subset(self, rows: torch.Tensor) -> RefinerRows:
        return RefinerRows(self.object_ids, self.q[rows], None if self.z_t is None else self.z_t[rows], self.cloud,
                           self.object_index[rows], self.success[rows], self.actor[rows])

    def features(self, rows: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor]:
        """(q, z_t, cloud feature) of ``rows``."""
        return (self.q[rows], None if self.z_t is None else self.z_t[rows], self.cloud[self.object_index[rows]])


def load_encoder(kind: str, weights: str) -> TactileEncoder | None:
    """The frozen tactile encoder of ``kind`` (its shipped weights unless ``weights``); None for ``none``."""
    if kind == "none":
        return None
    cls = ENCODERS[kind]
    return cls.from_pretrained(weights or cls.default_weights)


@torch.no_grad()
def refiner_rows(corpus, encoder: TactileEncoder | None, object_feature, splits=("seen",)) -> RefinerRows:
    """The rows of the module doc from the dataset directories ``corpus``; ``object_feature``
    maps an object id to its cloud feature."""
    dataset = GraspDataset([Path(p) for p in corpus], splits=splits)
    c = dataset.columns(("q", "grasp_index", "success", "simulated", "pressure", "joint_angles", "object_index"))
    generated = torch.from_numpy(dataset.perturbation == NO_PERTURBATION)
    base = generated & c["simulated"]
    source = {(int(o), int(g)): i for i, (o, g) in enumerate(zip(c["object_index"], c["grasp_index"])) if base[i]}
    source_of = torch.tensor([source.get((int(o), int(g)), -1) for o, g in zip(c["object_index"], c["grasp_index"])])
    keep = source_of >= 0  # a base row with a signature, or a perturbation of one
    rows = source_of[keep]
    z_t = None
    if encoder is not None:
        if torch.isnan(c["joint_angles"][base]).any():
            raise ValueError(f"tactile corpus {list(corpus)}: rows without settled joint angles; rebuild it")
        z_all = torch.zeros(len(base), encoder.config.z_dim)
        index = torch.nonzero(base).flatten()
        for chunk in index.split(2048):
            z_all[chunk] = encoder(c["pressure"][chunk], c["joint_angles"][chunk])
        z_t = z_all[rows]
    cloud = torch.stack([torch.as_tensor(object_feature(oid), dtype=torch.float32) for oid in dataset.object_ids])
    return RefinerRows(dataset.object_ids, c["q"][keep], z_t, cloud, c["object_index"][keep], c["success"][keep],
                       generated[keep])


def cloud_features(diffusion: GraspDiffusion, library):
    """object id -> the shipped unanchored model's cloud feature of the library's object."""
    return lambda object_id: diffusion.object_feature(library.load(object_id).points_O)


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
    sizes = {k: getattr(config.refiner, k) for k in ("hidden", "members", "step")}
    config = dataclasses.replace(config, refiner=refiner_config_for(encoder, diffusion.config.encoder.feature_dim,
                                                                    **sizes))
    run = RunDirectory(out_dir, config)

    torch.manual_seed(config.seed)
    refiner = TactileRefiner(config.refiner).to(config.device).train()
    opt = torch.optim.AdamW(refiner.parameters(), lr=config.lr, weight_decay=config.weight_decay)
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


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="palmgrasp train refiner", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--encoder", choices=[*ENCODERS, "none"], default=None,
                        help="the tactile encoder whose z_t it reads (default graph; none: without tactile)")
    parser.add_argument("--corpus", nargs="+", default=None, help=f"dataset directories (default: {DEFAULT_CORPUS})")
    parser.add_argument("--steps", type=int, default=None)
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--config", type=Path, default=None, help="YAML of RefinerTrainConfig fields, strict")
    args = parser.parse_args(argv)
    run_trainer("refiner", RefinerTrainConfig, args.config,
                {"encoder": args.encoder, "corpus": tuple(args.corpus) if args.corpus else None,
                 "steps": args.steps, "threads": args.threads}, train, args.out)


if __name__ == "__main__":
    main()
