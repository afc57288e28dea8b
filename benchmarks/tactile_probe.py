"""Does the settled tactile signature carry what the pose does not? Freezes each tactile
encoder and fits a small success classifier on its z_t, on held-out seen objects and on
unseen objects, against the same classifier without tactile input; then the force
alignment's R^2 and the encoders' inference time.

    python benchmarks/tactile_probe.py [--corpus runs/tactile/seen] [--unseen runs/tactile/unseen]
        [--graph DIR] [--mlp DIR] [--seeds 3] [--steps 400]

Rows of the probe (every simulated grasp of the corpora, the perturbed ones included):
(a) the graph encoder's z_t, (b) the MLP encoder's z_t, (c) no tactile, (d) the total
pressure per link (16 values, log-scaled); each alone and with q and the object feature (the
frozen cloud feature of the shipped unanchored diffusion model's encoder,
`GraspDiffusion.object_feature`). The classifier (one hidden layer of 64, class-weighted BCE,
``--steps`` of full-batch AdamW, inputs standardised on its training rows) is fitted on the
objects both encoders trained on and scored on the corpus objects neither trained on
(held-out seen) and on the unseen build; ROC AUC and accuracy at 0.5, each the mean over
``--seeds`` initialisations; once on every simulated grasp and once on the grasps in contact
(some taxel pressed), where "the hand touches nothing" no longer gives the answer away.
The unseen objects must be outside every model's provenance.
"""

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from learned.classifier_metrics import roc_auc
from learned.diffusion.grasp_diffusion import UNANCHORED_WEIGHTS, GraspDiffusion
from learned.provenance import check_held_out
from learned.refiner.rows import cloud_features
from learned.tactile.corpus import Signatures, read_signatures
from learned.tactile.encoder import GraphTactileEncoder, MlpTactileEncoder, TactileEncoder
from learned.tactile.pretraining import wrench_r2
from object_models import ObjectLibrary


@torch.no_grad()
def embeddings(encoder: TactileEncoder, data: Signatures) -> tuple[torch.Tensor, torch.Tensor]:
    """(z_t (N, z_dim), predicted wrenches (N, 16, 6)) of every row."""
    z, wrenches = [], []
    for p, j in zip(data.pressure.split(2048), data.joint_angles.split(2048)):
        out = encoder.embed(p, j)
        z.append(out.z)
        wrenches.append(encoder.predict_wrenches(out.links))
    return torch.cat(z), torch.cat(wrenches)


def link_totals(encoder: TactileEncoder, data: Signatures) -> torch.Tensor:
    """log(1 + the summed pressure of each link) (N, 16)."""
    return torch.log1p(torch.stack([g.sum(-1) for g in encoder.link_grids(data.pressure)], dim=-1))


def fit_probe(x: torch.Tensor, y: torch.Tensor, steps: int, seed: int):
    """A one-hidden-layer classifier on standardised x; returns its scoring function."""
    mean, std = x.mean(0), x.std(0).clamp(min=1e-6)
    torch.manual_seed(seed)
    net = torch.nn.Sequential(torch.nn.Linear(x.shape[1], 64), torch.nn.GELU(), torch.nn.Linear(64, 1))
    opt = torch.optim.AdamW(net.parameters(), lr=3e-3, weight_decay=1e-2)
    target = y.float()
    loss_fn = torch.nn.BCEWithLogitsLoss(pos_weight=(1 - target).sum() / target.sum().clamp(min=1))
    xs = (x - mean) / std
    for _ in range(steps):
        opt.zero_grad()
        loss_fn(net(xs)[:, 0], target).backward()
        opt.step()
    return lambda features: torch.sigmoid(net((features - mean) / std)[:, 0]).detach().numpy()


def timing(encoder: TactileEncoder, data: Signatures) -> tuple[float, float]:
    """Median seconds per signature and per batch of 64, on one thread."""
    with torch.no_grad():
        single = []
        for i in range(200):
            t = time.perf_counter()
            encoder(data.pressure[i % len(data.pressure)], data.joint_angles[i % len(data.pressure)])
            single.append(time.perf_counter() - t)
        batch = []
        for i in range(50):
            t = time.perf_counter()
            encoder(data.pressure[:64], data.joint_angles[:64])
            batch.append(time.perf_counter() - t)
    return float(np.median(single)), float(np.median(batch))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--corpus", nargs="+", default=["runs/tactile/seen"])
    parser.add_argument("--unseen", nargs="+", default=["runs/tactile/unseen"])
    parser.add_argument("--graph", type=Path, default=GraphTactileEncoder.default_weights)
    parser.add_argument("--mlp", type=Path, default=MlpTactileEncoder.default_weights)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=400)
    args = parser.parse_args()
    torch.set_num_threads(1)

    encoders = {"graph": GraphTactileEncoder.from_pretrained(args.graph),
                "mlp": MlpTactileEncoder.from_pretrained(args.mlp)}
    diffusion = GraspDiffusion.from_pretrained(UNANCHORED_WEIGHTS)
    provenances = [e.provenance for e in encoders.values()] + [diffusion.provenance]
    seen = read_signatures(args.corpus)
    trained = set.intersection(*(set(e.provenance.trained_on) for e in encoders.values()))
    used = set.union(*(set(e.provenance.trained_on) for e in encoders.values()))
    sets = {"fit": seen.of_objects([o for o in seen.object_ids if o in trained]),
            "held-out seen": seen.of_objects([o for o in seen.object_ids if o not in used]),
            "unseen": read_signatures(args.unseen, splits=("unseen",))}
    check_held_out(sets["unseen"].object_ids, provenances, "the probe's unseen objects")
    object_feature = cloud_features(diffusion, ObjectLibrary.default())
    for name, data in sets.items():
        print(f"{name}: {len(data.object_ids)} objects, {len(data.success)} simulated grasps, "
              f"{float(data.success.float().mean()):.3f} held")

    features = {}
    for name, data in sets.items():
        cloud = torch.stack([object_feature(oid) for oid in data.object_ids])
        pose = torch.cat([data.q, cloud[data.object_index]], dim=-1)
        tactile = {kind: embeddings(encoder, data) for kind, encoder in encoders.items()}
        totals = link_totals(encoders["graph"], data)
        features[name] = {
            "(a) graph z_t": tactile["graph"][0], "(b) MLP z_t": tactile["mlp"][0], "(d) link totals": totals,
            "(a) graph z_t + q + cloud": torch.cat([tactile["graph"][0], pose], -1),
            "(b) MLP z_t + q + cloud": torch.cat([tactile["mlp"][0], pose], -1),
            "(c) q + cloud (no tactile)": pose,
            "(d) link totals + q + cloud": torch.cat([totals, pose], -1)}
        if name != "fit":
            for kind, (_, wrenches) in tactile.items():
                r2 = wrench_r2(wrenches, data.contact_wrenches)
                print(f"force alignment R^2, {kind} encoder, {name}: all {r2['all']:.3f} (force {r2['force']:.3f}, "
                      f"torque {r2['torque']:.3f})")

    contact = {name: data.pressure.amax(dim=1) > 0 for name, data in sets.items()}
    for title, rows in (("every simulated grasp", None), ("grasps with some taxel pressed", contact)):
        counts = ", ".join(f"{name} {len(data.success) if rows is None else int(rows[name].sum())}"
                           for name, data in sets.items())
        print(f"\nsuccess probe on {title} ({counts}):")
        print(f"{'features':<30}{'held-out seen AUC':>18}{'acc':>7}{'unseen AUC':>12}{'acc':>7}")
        for row in features["fit"]:
            pick = {name: slice(None) if rows is None else rows[name] for name in sets}
            scores = {name: [] for name in ("held-out seen", "unseen")}
            for seed in range(args.seeds):
                probe = fit_probe(features["fit"][row][pick["fit"]], sets["fit"].success[pick["fit"]], args.steps,
                                  seed)
                for name in scores:
                    p, y = probe(features[name][row][pick[name]]), sets[name].success[pick[name]].numpy()
                    scores[name].append((roc_auc(p, y), float(((p > 0.5) == y).mean())))
            means = {name: np.mean(values, axis=0) for name, values in scores.items()}  # (AUC, accuracy)
            cells = [f"{means[name][0]:>{width}.3f}{means[name][1]:>7.3f}"
                     for name, width in (("held-out seen", 18), ("unseen", 12))]
            print(f"{row:<30}{''.join(cells)}")

    print("\ninference on one thread (median):")
    for kind, encoder in encoders.items():
        single, batch = timing(encoder, sets["unseen"])
        print(f"  {kind} encoder: {single * 1e3:.2f} ms per signature, {batch * 1e3:.2f} ms per batch of 64")


if __name__ == "__main__":
    main()
