"""Training the view completion (`learned.completion.model`) on the training pool's cached camera
views (``make training-views``), supervised by each object's true signed distance.

A draw is one object's cloud as the benchmark cameras give it: one of its cached views, or two
fused (``two_view_fraction`` of the draws), ``points`` of their points, in the cloud frame K
behind the views' centroids (`learned.points.free_space.behind_view`, as at inference), turned by
a random yaw about z (a camera above a table sees the object from any side). Its targets are
``queries_per_cloud`` of the object's query points (``query_pool`` fixed per object: its surface
points moved by Gaussian noise of each of ``noise`` (m), and points spread uniformly over its
bounding box grown by ``margin``), with the object's signed distance there (`SdfGrid.query`, the
simulator's truth: a training target, never an input). The loss is the L1 error of the clamped
distance, weighted by 1 + ``surface_weight`` exp(-|phi| / ``surface_scale``): the hand's
contacts lie near the surface. Objects, not draws, are split: ``val_fraction`` of them (a seeded
pick) give the validation loss and the sign accuracy (points farther than 3 mm from the surface)
the run is selected on. Every object must be in the training pool.

`train(config, out_dir)` keeps a `learned.training.run_directory.RunDirectory` (a checkpoint every
``steps_per_epoch`` steps, resumed from the latest) and writes ``out_dir/model/`` with the ids it
trained and was selected on as provenance.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from learned.completion.model import ViewCompletion, ViewCompletionConfig, camera_directions
from learned.datasets.view_shards import ViewShard, read_view_corpus
from learned.points.free_space import VIEW_CENTRE_OFFSET, behind_view
from learned.provenance import Provenance
from learned.training.checks import check_config, each, held_out_split, number, whole
from learned.training.optim import OptimConfig, make_optimizer
from learned.training.run_directory import RunDirectory, run_trainer, step_options, step_overrides, trainer_parser
from object_models.holdout import training_pool

DEFAULT_VIEW_CORPUS = ("runs/training/views",)
SIGN_MARGIN = 0.003  # m: the sign accuracy counts query points at least this far from the surface


@dataclass
class CompletionTrainConfig:
    """Every hyper-parameter of a run (see the module doc)."""

    corpus: tuple[str, ...] = DEFAULT_VIEW_CORPUS
    model: ViewCompletionConfig = field(default_factory=ViewCompletionConfig)
    points: int = 1024
    two_view_fraction: float = 0.5
    view_centre_offset: float = VIEW_CENTRE_OFFSET
    query_pool: int = 4096
    noise: tuple[float, ...] = (0.005, 0.015, 0.03)
    noise_share: tuple[float, ...] = (0.37, 0.32, 0.2)  # of the pool per noise; the rest uniform
    margin: float = 0.06
    queries_per_cloud: int = 512
    surface_weight: float = 4.0
    surface_scale: float = 0.01
    steps: int = 3000
    steps_per_epoch: int = 250
    batch_size: int = 16
    optim: OptimConfig = field(default_factory=lambda: OptimConfig(lr=1e-3, warmup_steps=150))
    val_fraction: float = 0.05
    seed: int = 0
    threads: int = 0
    device: str = "cpu"

    def __post_init__(self):
        check_config(self, {"points": whole(32), "two_view_fraction": number(0.0, 1.0),
                            "view_centre_offset": number(0.0), "query_pool": whole(1),
                            "noise": each(number(0.0, above=True)), "noise_share": each(number(0.0, 1.0)),
                            "margin": number(0.0), "queries_per_cloud": whole(1), "surface_weight": number(0.0),
                            "surface_scale": number(0.0, above=True)})
        if len(self.noise) != len(self.noise_share) or sum(self.noise_share) > 1.0:
            raise ValueError(f"CompletionTrainConfig: noise {self.noise} and noise_share {self.noise_share} must "
                             f"pair up, the shares summing to at most 1")
        if self.queries_per_cloud > self.query_pool:
            raise ValueError(f"CompletionTrainConfig: queries_per_cloud {self.queries_per_cloud} exceeds query_pool "
                             f"{self.query_pool}")


@dataclass(frozen=True)
class ObjectTargets:
    """One object's cached views and its query points (Q, 3) in O with their signed distances (Q,)."""

    views: ViewShard
    queries_O: np.ndarray
    phi: np.ndarray


def object_targets(asset, views: ViewShard, config: CompletionTrainConfig, rng: np.random.Generator) -> ObjectTargets:
    """The query pool of ``asset`` (an `ObjectAsset`) and its true signed distances."""
    surface = asset.points_O
    parts = []
    for sigma, share in zip(config.noise, config.noise_share):
        count = int(round(share * config.query_pool))
        parts.append(surface[rng.integers(len(surface), size=count)] + rng.normal(0.0, sigma, (count, 3)))
    rest = config.query_pool - sum(len(p) for p in parts)
    parts.append(rng.uniform(surface.min(0) - config.margin, surface.max(0) + config.margin, (rest, 3)))
    queries = np.concatenate(parts)
    return ObjectTargets(views, queries.astype(np.float32), asset.sdf.query(queries).astype(np.float32))


def _yaw(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def draw(target: ObjectTargets, config: CompletionTrainConfig, rng: np.random.Generator, turn: bool = True):
    """One draw of an object (see the module doc): (points, normals (N, 3), cameras (2, 3),
    queries (M, 3)) in K, and the queries' signed distances (M,)."""
    a = target.views.arrays
    count = 2 if len(a["points_O"]) > 1 and rng.random() < config.two_view_fraction else 1
    index = sorted(rng.choice(len(a["points_O"]), count, replace=False))
    p_OK = behind_view(a["p_OS"][index], a["p_OC"][index], a["shadow_depth"][index],
                       config.view_centre_offset).mean(axis=0)
    points = np.concatenate([a["points_O"][i] for i in index]).astype(float)
    normals = np.concatenate([a["normals_O"][i] for i in index]).astype(float)
    keep = rng.choice(len(points), config.points, replace=len(points) < config.points)
    rows = rng.choice(len(target.queries_O), config.queries_per_cloud, replace=False)
    R = _yaw(rng.uniform(0.0, 2 * math.pi)) if turn else np.eye(3)
    cameras = camera_directions(a["p_OC"][index] - p_OK)
    return ((points[keep] - p_OK) @ R.T, normals[keep] @ R.T, cameras @ R.T, (target.queries_O[rows] - p_OK) @ R.T,
            target.phi[rows])


def batch(targets: list[ObjectTargets], config: CompletionTrainConfig, rng: np.random.Generator, turn: bool = True):
    """`draw` of each of ``targets``, stacked as float32 tensors on the config's device."""
    draws = [draw(t, config, rng, turn) for t in targets]
    return [torch.tensor(np.stack(column), dtype=torch.float32, device=config.device) for column in zip(*draws)]


def completion_loss(model: ViewCompletion, tensors, config: CompletionTrainConfig):
    """(the weighted L1 loss, the predicted phi, the true phi) of a `batch`."""
    points, normals, cameras, queries, phi = tensors
    predicted = model(points, normals, cameras, queries)
    weight = 1.0 + config.surface_weight * torch.exp(-phi.abs() / config.surface_scale)
    clamp = model.config.clamp
    return (weight * (predicted - phi.clamp(-clamp, clamp)).abs()).mean(), predicted, phi


@torch.no_grad()
def evaluate(model: ViewCompletion, batches, config: CompletionTrainConfig) -> dict[str, float]:
    """The validation loss and sign accuracy over fixed ``batches``."""
    model.eval()
    losses, right, counted = [], 0, 0
    for tensors in batches:
        loss, predicted, phi = completion_loss(model, tensors, config)
        losses.append(loss.item())
        far = phi.abs() > SIGN_MARGIN
        right += int(((predicted > 0) == (phi > 0))[far].sum())
        counted += int(far.sum())
    model.train()
    return {"val_loss": float(np.mean(losses)), "val_sign_accuracy": right / max(counted, 1)}


def train(config: CompletionTrainConfig, out_dir, library=None) -> Path:
    """Runs (or resumes) a training run into ``out_dir``; returns the final model's directory."""
    if library is None:
        from object_models import ObjectLibrary
        library = ObjectLibrary.default()
    corpus = {}
    for root in config.corpus:
        corpus.update(read_view_corpus(Path(root)))
    allowed = set(training_pool(library))
    outside = sorted(oid for oid in corpus if oid not in allowed)
    if outside:
        raise ValueError(f"train completion: view corpus objects outside the training pool (unseen or seen "
                         f"holdout): {outside[:5]}")
    ids = sorted(corpus)
    val_index, fit_index = held_out_split(len(ids), config.val_fraction, config.seed, "train completion")
    rng = np.random.default_rng(config.seed)
    targets = [object_targets(library.load(oid), corpus[oid], config, rng) for oid in ids]
    fit, val = [targets[i] for i in fit_index], [targets[i] for i in val_index]
    val_rng = np.random.default_rng(config.seed + 7)
    val_batches = [batch(val[i:i + config.batch_size], config, val_rng, turn=False)
                   for i in range(0, len(val), config.batch_size)]
    run = RunDirectory(out_dir, config)
    if config.threads:
        torch.set_num_threads(config.threads)

    torch.manual_seed(config.seed)  # the run's entry point: module initialisation
    model = ViewCompletion(config.model).to(config.device).train()
    opt = make_optimizer(model.parameters(), config.optim)
    generator = torch.Generator().manual_seed(config.seed)

    def step():
        picks = rng.choice(len(fit), min(config.batch_size, len(fit)), replace=False)
        loss, _, _ = completion_loss(model, batch([fit[i] for i in picks], config, rng), config)
        loss.backward()
        return {"loss": loss.item()}

    run.train_steps(model, opt, rng, generator, config, step, lambda: evaluate(model, val_batches, config),
                    "view completion")
    return run.save_model(model.eval(), Provenance(trained_on=tuple(ids[i] for i in fit_index),
                                                   selected_on=tuple(ids[i] for i in val_index)))


def parser() -> argparse.ArgumentParser:
    """``palmgrasp train completion``'s options."""
    options = trainer_parser("completion", __doc__, CompletionTrainConfig)
    step_options(options, DEFAULT_VIEW_CORPUS)
    return options


def main(argv=None) -> None:
    args = parser().parse_args(argv)
    run_trainer("completion", CompletionTrainConfig, args.config, step_overrides(args), train, args.out)


if __name__ == "__main__":
    main()
