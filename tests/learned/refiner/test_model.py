import pytest
import torch

from hand_models import HandSpec
from learned.refiner.model import ActorLossWeights, RefinerConfig, TactileRefiner, refine, refiner_config_for
from learned.refiner.perturbation import STEP
from learned.tactile.encoder import GraphTactileEncoder, MlpTactileEncoder, TactileEncoderConfig

HAND = HandSpec.load()
LOWER, UPPER = torch.tensor(HAND.lower, dtype=torch.float32), torch.tensor(HAND.upper, dtype=torch.float32)


def candidates(n=3):
    q = torch.zeros(n, 29)
    q[:, 3], q[:, 7] = 1.0, 1.0  # R_OH = I
    q[:, 9:] = (LOWER + UPPER) / 2
    return q


class TowardTarget(TactileRefiner):
    """A refiner whose critic is higher the closer q's first joint is to ``target``, and whose
    actor always proposes +0.1 rad on that joint: refine must accept exactly the steps that
    bring it closer."""

    def __init__(self, target: float):
        super().__init__(RefinerConfig(tactile=False, cloud_dim=4, hidden=8, members=1))
        self.target = target

    def q_value(self, q, z_t, cloud):
        return -torch.abs(torch.as_tensor(q)[:, 9] - self.target)

    def propose(self, q, z_t, cloud, phase):
        moved = torch.as_tensor(q).clone()
        moved[:, 9] += 0.1
        return moved


def test_refinement_moves_a_grasp_when_the_critic_prefers_the_move_and_never_when_it_does_not():
    q = candidates()
    start = float(q[0, 9])
    ahead = refine(TowardTarget(start + 0.25), q, None, torch.zeros(4), LOWER, UPPER, joint_steps=3, pose_steps=3)
    # +0.1 and +0.2 get closer to the target (+0.25), +0.3 would not: two joint steps, then the
    # pose phase proposes +0.3 again and is refused.
    assert torch.allclose(ahead.q[:, 9], torch.full((3,), start + 0.2))
    assert ahead.joint_steps.tolist() == [2, 2, 2] and ahead.pose_steps.tolist() == [0, 0, 0]
    assert bool((ahead.value > ahead.initial_value).all()) and not ahead.refused.any()
    behind = refine(TowardTarget(start - 0.5), q, None, torch.zeros(4), LOWER, UPPER)
    assert torch.equal(behind.q, q) and bool(behind.refused.all())
    assert torch.equal(behind.value, behind.initial_value)


def test_a_step_scale_shortens_each_step_and_a_margin_refuses_small_gains():
    q = candidates()
    start = float(q[0, 9])
    half = refine(TowardTarget(start + 0.25), q, None, torch.zeros(4), LOWER, UPPER, joint_steps=3, pose_steps=0,
                  step_scale=0.5)
    assert torch.allclose(half.q[:, 9], torch.full((3,), start + 0.15)) and half.joint_steps.tolist() == [3, 3, 3]
    # Each +0.1 step gains 0.1 of the critic: a margin of 0.11 refuses the first one already.
    strict = refine(TowardTarget(start + 0.25), q, None, torch.zeros(4), LOWER, UPPER, min_gain=0.11)
    assert bool(strict.refused.all()) and torch.equal(strict.q, q)
    with pytest.raises(ValueError, match="step_scale"):
        refine(TowardTarget(0.0), q, None, torch.zeros(4), LOWER, UPPER, step_scale=1.5)


def test_refined_joints_stay_within_their_limits():
    q = candidates()
    q[:, 9] = UPPER[0] - 0.05
    refined = refine(TowardTarget(10.0), q, None, torch.zeros(4), LOWER, UPPER, joint_steps=5, pose_steps=0)
    assert float(refined.q[:, 9].max()) <= float(UPPER[0]) and refined.joint_steps.tolist() == [1, 1, 1]


def test_the_actors_step_is_bounded_by_tau_and_the_joint_phase_keeps_the_palm():
    torch.manual_seed(0)
    refiner = TactileRefiner(RefinerConfig(tactile=False, cloud_dim=4, hidden=16))
    with torch.no_grad():
        for p in refiner.actor.parameters():
            p.mul_(100)  # saturate tanh
    q, cloud = candidates(8), torch.randn(8, 4)
    tau = torch.tensor([STEP.position_m] * 3 + [STEP.rotation_rad] * 6 + [STEP.joint_rad] * 20)
    pose = (refiner.propose(q, None, cloud, "pose") - q).detach()
    assert bool((pose.abs() <= tau + 1e-6).all()) and float((pose.abs() / tau).max()) > 0.99
    joints = (refiner.propose(q, None, cloud, "joints") - q).detach()
    assert bool((joints[:, :9] == 0).all()) and bool((joints[:, 9:] != 0).any())


def test_the_critic_loss_weighs_the_classes_equally():
    refiner = TactileRefiner(RefinerConfig(tactile=False, cloud_dim=4, hidden=8, members=2))
    q, cloud = candidates(4), torch.zeros(4, 4)
    success = torch.tensor([True, False, False, False])
    logits = refiner.critic_logits(q, None, cloud)
    bce = torch.nn.functional.binary_cross_entropy_with_logits(logits, success.float().expand(2, 4), reduction="none")
    weight = torch.tensor([0.5 / 0.25, 0.5 / 0.75, 0.5 / 0.75, 0.5 / 0.75])  # one positive in four
    expected = (weight * bce).sum() / (2 * weight.sum())
    loss = refiner.critic_loss(q, None, cloud, success, torch.ones(2, 4))
    assert loss.item() == pytest.approx(expected.item(), rel=1e-6)


def test_the_actors_proposal_never_reaches_a_backbone_and_its_loss_reaches_the_actor():
    torch.manual_seed(0)
    refiner = TactileRefiner(RefinerConfig(tactile=False, cloud_dim=4, hidden=16))
    q, cloud = candidates(4), torch.randn(4, 4)
    backbone = list(refiner.backbones[0].parameters())
    grads = torch.autograd.grad(refiner.propose(q, None, cloud, "pose").sum(), backbone + refiner.actor_parameters(),
                                allow_unused=True)
    assert all(g is None for g in grads[:len(backbone)])  # the actor read member 0's features detached
    assert all(g is not None and g.abs().sum() > 0 for g in grads[len(backbone):])
    loss, terms = refiner.actor_loss(q, None, cloud, torch.tensor([True, False, True, False]), "pose",
                                     ActorLossWeights())
    assert all(g.abs().sum() > 0 for g in torch.autograd.grad(loss, refiner.actor_parameters()))
    assert 0 < terms["actor_q"] < 1 and terms["step_cost"] > 0


def test_bad_candidates_and_a_foreign_encoder_are_refused(tmp_path):
    refiner = TactileRefiner(RefinerConfig(tactile=False, cloud_dim=4, hidden=8))
    with pytest.raises(ValueError, match=r"candidates q must have shape \(B, 29\), got \(3, 28\)"):
        refiner.q_value(torch.zeros(3, 28), None, torch.zeros(4))
    with pytest.raises(ValueError, match="cloud feature must have 4 values per candidate"):
        refiner.q_value(candidates(), None, torch.zeros(5))
    small = TactileEncoderConfig.for_hand(HAND, token_dim=8, hidden=8, rounds=1, z_dim=4, projector_dim=4)
    GraphTactileEncoder(small).save_pretrained(tmp_path / "graph")
    MlpTactileEncoder(small).save_pretrained(tmp_path / "mlp")
    graph = GraphTactileEncoder.from_pretrained(tmp_path / "graph")
    mlp = MlpTactileEncoder.from_pretrained(tmp_path / "mlp")
    tactile = TactileRefiner(refiner_config_for(graph, cloud_dim=4, hidden=8))
    tactile.check_encoder(graph)
    with pytest.raises(ValueError, match="for encoder 'tactile-graph-encoder'.*given 'tactile-mlp-encoder'"):
        tactile.check_encoder(mlp)
    with pytest.raises(ValueError, match="reads no tactile encoder"):
        refiner.check_encoder(graph)
    with pytest.raises(ValueError, match="z_t is None"):
        tactile.q_value(candidates(), None, torch.zeros(4))
