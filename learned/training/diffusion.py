"""Training the grasp diffusion model (`learned.diffusion.grasp_diffusion`) on the successful grasps of
the training pool's objects in built grasp datasets (``make training-data``).

Each step draws ``objects_per_batch`` objects, balanced (``balance``): every source has the
same share of the draws, and within a source every category, so random_urdfs shapes do not
outweigh the household families. Of each object it takes ``grasps_per_object`` successful
grasps and augments object and grasps together:
- a rotation about z of O by a random angle, then a tilt of at most ``tilt_max`` about a
  random horizontal axis (the hold's gravity stays within ``tilt_max`` of -z of O, which the
  six-direction test covers; eval clouds are upright, so larger tilts would spend the model on
  poses it is never shown);
- a uniform scaling about O by s, log-uniform in ``scale_range``: the cloud and every grasp's
  palm position p_OH scale by s, its rotation and joint angles do not (a hand grasps a
  slightly larger or smaller object with the same shape of hand);
then keeps a random subset of the cloud's points and takes the x0 loss of every stage. A
grasp's anchor is the cloud point nearest its palm anchor point A (`hand_models.palm_anchor`);
the hand stage is re-centred at p_OH plus Gaussian jitter. Where2Grasp scores come from the
shipped model, once per cloud (on the unscaled cloud).

With a ``view_corpus`` (``palmgrasp dataset views``, `learned.datasets.view_shards`), a draw is
with Pr ``view_fraction`` what a camera above a table saw of the object instead of its whole
surface: one cached view or two fused, in the cloud frame K behind the views' centroids that
inference uses (``view_centre_offset``), with the grasps whose palm anchor the view saw
(`learned.training.view_clouds`). ``init_from`` starts from saved weights (a fine-tune) instead
of a fresh initialisation (the config's model must be theirs), and their provenance is kept.

`train(config, out_dir)` keeps a `learned.training.run_directory.RunDirectory`: a checkpoint every
``steps_per_epoch`` steps, resumed from the latest one, history.jsonl, and finally
``out_dir/model/`` with the ids it was trained and validated on as provenance. ``--config`` is a
YAML file of `DiffusionTrainConfig` fields, read strictly (an unknown key is an error naming it).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from hand_models import HandSpec, grasp_to_transform, transform_to_grasp
from hand_models.palm_anchor import palm_anchor_H
from learned.datasets.grasp_dataset import GraspDataset
from learned.datasets.view_shards import read_view_corpus
from learned.diffusion.grasp_diffusion import GraspDiffusion, GraspDiffusionConfig
from learned.points.free_space import VIEW_CENTRE_OFFSET
from learned.pretrained import WEIGHTS_FILE
from learned.provenance import Provenance
from learned.tensor_files import file_sha256
from learned.training.checks import check_config, each, held_out_split, number, optional, text, whole
from learned.training.optim import OptimConfig, make_optimizer
from learned.training.run_directory import RunDirectory, run_trainer, step_options, step_overrides, trainer_parser
from learned.training.view_clouds import TrainingCloud, drawn_cloud, palm_anchors_O, view_clouds, whole_cloud
from learned.where2grasp.model import DEFAULT_WEIGHTS, Where2Grasp
from object_models.holdout import training_pool

# Force-closure grasps only (on 40 held-out seen objects, palm-diffusion trained on force-closure
# grasps held 81.6%, against 70.6% with the heuristic's open-hand grasps added).
DEFAULT_CORPUS = ("runs/training/household", "runs/training/shapes")


@dataclass
class DiffusionTrainConfig:
    """Every hyper-parameter of a run."""

    corpus: tuple[str, ...] = DEFAULT_CORPUS
    model: GraspDiffusionConfig = field(default_factory=GraspDiffusionConfig)  # joint limits from the hand
    steps: int = 3000
    steps_per_epoch: int = 100  # a checkpoint every this many steps
    objects_per_batch: int = 16
    grasps_per_object: int = 8
    optim: OptimConfig = field(default_factory=OptimConfig)
    palm_jitter: float = 0.005  # m, std of the noise on the hand stage's re-centring point
    rotate_about_z: bool = True
    tilt_max: float = 0.26  # rad (15 degrees)
    scale_range: tuple[float, float] = (0.85, 1.15)
    balance: bool = True  # draw objects with equal shares per source, then per category
    val_fraction: float = 0.05  # of the objects, held out for the validation loss
    where2grasp: str = str(DEFAULT_WEIGHTS)
    view_corpus: str | None = None  # a view cache (`palmgrasp dataset views`); None: whole clouds only
    view_fraction: float = 0.5  # of the draws, from views (with a view_corpus)
    view_centre_offset: float = VIEW_CENTRE_OFFSET  # K behind a view's centroid, as at inference
    seen_radius: float = 0.005  # m: a view saw a grasp's palm anchor when a cloud point is this near it
    init_from: str | None = None  # saved weights to start from (a fine-tune); None: a fresh model
    seed: int = 0
    threads: int = 0  # torch threads (0: torch's default)
    device: str = "cpu"

    def __post_init__(self):
        check_config(self, {"objects_per_batch": whole(1), "grasps_per_object": whole(1), "palm_jitter": number(0.0),
                            "tilt_max": number(0.0, math.pi), "scale_range": _scale_range, "where2grasp": text,
                            "view_corpus": optional(text), "view_fraction": number(0.0, 1.0),
                            "view_centre_offset": number(0.0), "seen_radius": number(0.0, above=True),
                            "init_from": optional(text)})


def _scale_range(value) -> str | None:
    problem = each(number(0.0, above=True))(value)
    return problem or (None if value[0] <= value[1] else "must be (low, high) with low <= high")


@dataclass
class TrainingObject:
    """One object's id, source and category, its successful grasps q (G, 29) in O, its whole
    surface cloud and (with a view corpus) its one-view and two-view clouds
    (`learned.training.view_clouds.TrainingCloud`)."""

    id: str
    source: str
    category: str
    q: np.ndarray
    whole: TrainingCloud
    views: tuple[tuple[TrainingCloud, ...], tuple[TrainingCloud, ...]] = ((), ())


def training_objects(config: DiffusionTrainConfig, hand: HandSpec, library=None) -> list[TrainingObject]:
    """The corpus's objects with at least one successful grasp; an object outside the training
    pool (an unseen one, or one of the seen holdout) is a ValueError, in the grasp corpus or
    the view corpus."""
    if library is None:
        from object_models import ObjectLibrary
        library = ObjectLibrary.default()
    dataset = GraspDataset([Path(p) for p in config.corpus], success_only=True,
                           build_hint="the default corpus is built by `make training-data`")
    allowed = set(training_pool(library))
    shards = {} if config.view_corpus is None else read_view_corpus(Path(config.view_corpus))
    for what, ids in (("corpus", dataset.object_ids), ("view corpus", shards)):
        outside = [oid for oid in ids if oid not in allowed]
        if outside:
            raise ValueError(f"train diffusion: {what} objects outside the training pool (unseen or seen holdout): "
                             f"{outside[:5]}")
    where2grasp = Where2Grasp.from_pretrained(config.where2grasp)
    q_all, index = dataset.column("q").double().numpy(), dataset.column("object_index").numpy()
    p_HA = palm_anchor_H(hand)
    objects = []
    for i, oid in enumerate(dataset.object_ids):
        q = q_all[index == i]
        if not len(q):
            continue
        asset, info = library.load(oid), library.info(oid)
        p_OA = palm_anchors_O(q, p_HA)
        whole = whole_cloud(asset.points_O, asset.normals_O, where2grasp.predict(asset.points_O), p_OA)
        views = ((), ()) if oid not in shards else view_clouds(shards[oid], p_OA, where2grasp.predict,
                                                              config.view_centre_offset, config.seen_radius)
        objects.append(TrainingObject(oid, info.source, info.category, q, whole, views))
    return objects


def draw_weights(objects: list[TrainingObject], balance: bool) -> np.ndarray:
    """Pr of drawing each object: uniform, or (``balance``) an equal share per source, split
    equally among the source's categories, then among the category's objects."""
    if not balance:
        return np.full(len(objects), 1.0 / len(objects))
    sources = Counter(o.source for o in objects)
    categories = Counter((o.source, o.category) for o in objects)
    per_source_categories = Counter(source for source, _ in categories)
    weights = np.array([1.0 / (len(sources) * per_source_categories[o.source] * categories[o.source, o.category])
                        for o in objects])
    return weights / weights.sum()


def augmentation(config: DiffusionTrainConfig, rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """(R (3, 3), s): the rotation (about z, then a tilt) and the scale of one object's draw."""
    angle = rng.uniform(-np.pi, np.pi) if config.rotate_about_z else 0.0
    c, s = np.cos(angle), np.sin(angle)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    if config.tilt_max > 0:
        axis_angle = rng.uniform(-np.pi, np.pi)
        axis = np.array([np.cos(axis_angle), np.sin(axis_angle), 0.0])
        K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        tilt = rng.uniform(0.0, config.tilt_max)
        R = (np.eye(3) + np.sin(tilt) * K + (1 - np.cos(tilt)) * K @ K) @ R
    low, high = config.scale_range
    return R, float(np.exp(rng.uniform(np.log(low), np.log(high))))


def make_batch(objects: list[TrainingObject], config: DiffusionTrainConfig, rng: np.random.Generator,
               device, weights: np.ndarray | None = None) -> dict[str, torch.Tensor]:
    """One training batch (see the module doc) as tensors for `GraspDiffusion.loss`; objects
    drawn with Pr ``weights`` (default `draw_weights`)."""
    c = config
    weights = draw_weights(objects, c.balance) if weights is None else weights
    chosen = rng.choice(len(objects), size=c.objects_per_batch, replace=True, p=weights)
    points, scores, q, anchor_p, anchor_n, object_index = [], [], [], [], [], []
    for slot, k in enumerate(chosen):
        o = objects[k]
        cloud = drawn_cloud(o.whole, o.views, c.view_fraction, rng)
        R, scale = augmentation(c, rng)
        keep = rng.choice(len(cloud.points_K), size=c.model.num_points, replace=False)
        points.append(scale * cloud.points_K[keep] @ R.T)
        scores.append(cloud.scores[keep])
        pick = rng.integers(0, len(cloud.rows), size=c.grasps_per_object)
        X_KH, theta = grasp_to_transform(torch.from_numpy(o.q[cloud.rows[pick]]))
        X_KH[:, :3, 3] -= torch.from_numpy(cloud.p_OK)
        X_KH[:, :3, :3] = torch.from_numpy(R) @ X_KH[:, :3, :3]
        X_KH[:, :3, 3] = scale * X_KH[:, :3, 3] @ torch.from_numpy(R).T
        q.append(transform_to_grasp(X_KH, theta).numpy())
        anchor_p.append(scale * cloud.points_K[cloud.anchors[pick]] @ R.T)
        anchor_n.append(cloud.normals_K[cloud.anchors[pick]] @ R.T)
        object_index.append(np.full(c.grasps_per_object, slot))
    q = np.concatenate(q)
    palm = q[:, :3] + rng.normal(scale=c.palm_jitter, size=(len(q), 3))

    def as_tensor(a, dtype=torch.float32):
        return torch.as_tensor(np.asarray(a), dtype=dtype, device=device)

    return {"points": as_tensor(np.stack(points)), "scores": as_tensor(np.stack(scores)),
            "object_index": as_tensor(np.concatenate(object_index), torch.long), "q": as_tensor(q),
            "anchor_p": as_tensor(np.concatenate(anchor_p)), "anchor_n": as_tensor(np.concatenate(anchor_n)),
            "palm_O": as_tensor(palm)}


def _loss(model: GraspDiffusion, batch: dict, generator: torch.Generator):
    anchored = model.config.anchored
    return model.loss(batch["points"], batch["scores"] if anchored else None, batch["object_index"], batch["q"],
                      batch["anchor_p"], batch["anchor_n"], batch["palm_O"], generator)


@torch.no_grad()
def validation_loss(model: GraspDiffusion, objects: list[TrainingObject], config: DiffusionTrainConfig,
                    batches: int = 4) -> float:
    """Mean loss on held-out objects with fixed randomness (comparable across epochs)."""
    if not objects:
        return float("nan")
    model.eval()
    rng, generator = np.random.default_rng(12345), torch.Generator(device=config.device).manual_seed(12345)
    total = sum(_loss(model, make_batch(objects, config, rng, config.device), generator)[0].item()
                for _ in range(batches))
    model.train()
    return total / batches


def train(config: DiffusionTrainConfig, out_dir, library=None) -> Path:
    """Runs (or resumes) a training run into ``out_dir``; returns the directory of the final model."""
    hand = HandSpec.load()
    if not config.model.joint_lower:
        config = dataclasses.replace(config, model=dataclasses.replace(
            config.model, joint_lower=tuple(map(float, hand.lower)), joint_upper=tuple(map(float, hand.upper))))
    initial = None if config.init_from is None else GraspDiffusion.from_pretrained(config.init_from)
    if initial is not None and initial.config != config.model:
        differ = [f.name for f in dataclasses.fields(config.model)
                  if getattr(initial.config, f.name) != getattr(config.model, f.name)]
        raise ValueError(f"train diffusion: init_from '{config.init_from}' is a model with other settings than the "
                         f"config's model (differs in: {', '.join(differ)})")
    if config.threads:
        torch.set_num_threads(config.threads)
    objects = training_objects(config, hand, library)  # the corpus and the weights read before the claim
    val_index, fit_index = held_out_split(len(objects), config.val_fraction, config.seed,
                                          f"train diffusion: objects with successful grasps in {list(config.corpus)}")
    val, fit = [objects[i] for i in val_index], [objects[i] for i in fit_index]
    run = RunDirectory(out_dir, config)
    weights = draw_weights(fit, config.balance)

    torch.manual_seed(config.seed)  # the run's entry point: module initialisation
    model = GraspDiffusion(config.model).to(config.device).train()
    if initial is not None:
        model.load_state_dict(initial.state_dict())
    opt = make_optimizer(model.parameters(), config.optim)
    rng = np.random.default_rng(config.seed)
    generator = torch.Generator(device=config.device).manual_seed(config.seed)

    def step():
        loss, terms = _loss(model, make_batch(fit, config, rng, config.device, weights), generator)
        loss.backward()
        return {"loss": loss.item(), **terms}

    kind = "palm-anchored" if config.model.anchored else "unanchored"
    run.train_steps(model, opt, rng, generator, config, step,
                    lambda: {"val_loss": validation_loss(model, val, config)}, f"diffusion ({kind})")
    provenance = _provenance(config, fit, val, initial)
    return run.save_model(model.eval(), provenance)


def _provenance(config: DiffusionTrainConfig, fit: list[TrainingObject], val: list[TrainingObject],
                initial: GraspDiffusion | None) -> Provenance:
    """The objects the weights were fitted and validated on, those of ``initial`` (the weights a
    fine-tune started from) included."""
    trained, selected = {o.id for o in fit}, {o.id for o in val}
    if initial is None:
        return Provenance(trained_on=tuple(trained), selected_on=tuple(selected))
    if initial.provenance is None:
        raise ValueError(f"train diffusion: init_from '{config.init_from}' records no provenance (which objects "
                         f"did it see?)")
    note = f"fine-tuned from weights sha256 {file_sha256(Path(config.init_from) / WEIGHTS_FILE)}"
    return Provenance(trained_on=tuple(trained | set(initial.provenance.trained_on)),
                      selected_on=tuple(selected | set(initial.provenance.selected_on)),
                      reconstructed=initial.provenance.reconstructed,
                      note="; ".join(filter(None, [note, initial.provenance.note])))


def parser() -> argparse.ArgumentParser:
    """``palmgrasp train diffusion``'s options."""
    options = trainer_parser("diffusion", __doc__, DiffusionTrainConfig)
    options.add_argument("--unanchored", action="store_true",
                         help="the single-stage baseline (no anchor, no hierarchy)")
    step_options(options, DEFAULT_CORPUS)
    return options


def main(argv=None) -> None:
    args = parser().parse_args(argv)

    def adjust(config):
        if not args.unanchored:
            return config
        return dataclasses.replace(config, model=dataclasses.replace(config.model, anchored=False))

    run_trainer("diffusion", DiffusionTrainConfig, args.config,
                step_overrides(args), train, args.out, adjust)


if __name__ == "__main__":
    main()
