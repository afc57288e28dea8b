"""diagrams/methods/force_closure/optimizer.py: annealing lowers the energy on a real object, results
are fixed by the seed, and the returned grasps are inside the joint limits with their energies."""

import dataclasses

import numpy as np
import pytest
import torch

from diagrams.methods.force_closure import ForceClosureConfig, GraspEnergy, optimize_grasps
from hand_models import HandSpec, grasp_to_transform
from object_models import DEFAULT_OBJECT_ID, ObjectLibrary
from object_models.sdf_torch import TorchSdf

SHORT = dataclasses.replace(ForceClosureConfig(), iterations=60)


@pytest.fixture(scope="module")
def spec():
    return HandSpec.load()


@pytest.fixture(scope="module")
def can():
    return ObjectLibrary.default().load(DEFAULT_OBJECT_ID)


def run(spec, can, config=SHORT, seed=0, num=16):
    return optimize_grasps(spec, TorchSdf.from_grid(can.sdf), can.points_O, can.normals_O, num,
                           torch.Generator().manual_seed(seed), config)


def test_annealing_lowers_the_energy(spec, can):
    start = run(spec, can, dataclasses.replace(SHORT, iterations=0))
    end = run(spec, can)
    assert end.energy.mean() < 0.5 * start.energy.mean()
    assert end.terms["dis"].mean() < start.terms["dis"].mean()


def test_a_seed_fixes_the_result(spec, can):
    a, b, c = run(spec, can, seed=3), run(spec, can, seed=3), run(spec, can, seed=4)
    torch.testing.assert_close(a.q, b.q, rtol=0, atol=0)
    assert not torch.allclose(a.q, c.q)


def test_results_are_inside_the_joint_limits_with_their_own_energies(spec, can):
    result = run(spec, can)
    assert result.q.shape == (16, 29) and result.q.dtype == torch.float32
    theta = result.q[:, 9:].numpy()
    assert (theta >= spec.lower).all() and (theta <= spec.upper).all()
    config = SHORT
    sample = torch.randperm(len(can.points_O), generator=torch.Generator().manual_seed(0))[: config.object_points]
    energy = GraspEnergy(spec, config, TorchSdf.from_grid(can.sdf),
                         torch.tensor(can.points_O, dtype=torch.float32)[sample])
    total, _ = energy(result.q, result.contact_index)
    torch.testing.assert_close(total, result.energy)
    # The palms face the object: the object's SDF falls along z_H from the palm centre.
    X_OH, _ = grasp_to_transform(result.q)
    sdf = TorchSdf.from_grid(can.sdf)
    p_OH = X_OH[:, :3, 3]
    falls = sdf.query((p_OH + 0.01 * X_OH[:, :3, 2])[None]) < sdf.query(p_OH[None])
    assert falls.float().mean() > 0.8


def test_bad_inputs_are_named(spec, can):
    with pytest.raises(ValueError, match="num_candidates must be at least 1"):
        run(spec, can, num=0)
    with pytest.raises(ValueError, match=r"must both have shape \(N, 3\)"):
        optimize_grasps(spec, TorchSdf.from_grid(can.sdf), np.zeros((5, 2)), np.zeros((5, 2)), 4,
                        torch.Generator().manual_seed(0), SHORT)
