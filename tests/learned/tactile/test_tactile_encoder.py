import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch

from hand_models import HandSpec
from hand_models.spec import DEFAULT_YAML
from learned.datasets.grasp_dataset import GraspDataset
from learned.tactile.encoder import GraphTactileEncoder, MlpTactileEncoder, TactileEncoderConfig, tactile_tree_edges

SAMPLE = Path(__file__).parents[2] / "data" / "grasp_sample"
KINDS = [GraphTactileEncoder, MlpTactileEncoder]


@pytest.fixture(scope="module")
def hand():
    return HandSpec.load()


@pytest.fixture(scope="module")
def config(hand):
    return TactileEncoderConfig.for_hand(hand, token_dim=16, hidden=32, rounds=2, z_dim=8, projector_dim=8)


@pytest.fixture(scope="module")
def signatures():
    """Stored signatures of the committed sample whose hand touched something."""
    dataset = GraspDataset(sorted(SAMPLE.iterdir()))
    items = [dataset[i] for i in range(len(dataset))]
    return [item for item in items if bool(item["simulated"]) and float(item["pressure"].max()) > 0]


def test_the_tree_edges_are_the_hand_models_parent_links(hand):
    edges = tactile_tree_edges(hand)
    links = hand.tactile_links
    named = {(links[p], links[c]) for p, c in edges}
    fingers = ("thumb", "index", "middle", "ring", "little")
    expected = {pair for f in fingers for pair in [("palm", f"{f}_proximal"), (f"{f}_proximal", f"{f}_middle"),
                                                   (f"{f}_middle", f"{f}_distal")]}
    assert named == expected
    for parent, child in named:  # each edge follows the URDF's parents through sensorless links only
        link = hand.parent_of(child)
        while link != parent:
            assert link not in links
            link = hand.parent_of(link)


@pytest.mark.parametrize("kind", KINDS)
def test_z_never_depends_on_what_only_a_simulator_knows(kind, config, signatures):
    torch.manual_seed(0)
    encoder = kind(config).eval()
    item = signatures[0]
    z = encoder.encode(item)
    assert z.shape == (1, config.z_dim)
    changed = {**item, "n_O": torch.randn_like(item["n_O"]), "contact_wrenches": 1e3 * torch.randn(16, 6),
               "q": torch.zeros(29)}
    assert torch.equal(encoder.encode(changed), z)
    # ... while what a real hand reports does change it.
    assert not torch.allclose(encoder.encode({**item, "pressure": item["pressure"] * 2}), z)
    assert not torch.allclose(encoder.encode({**item, "joint_angles": item["joint_angles"] + 0.2}), z)


@pytest.mark.parametrize("kind", KINDS)
def test_a_batch_gives_the_rows_own_embeddings(kind, config, signatures):
    torch.manual_seed(0)
    encoder = kind(config).eval()
    pressure = torch.stack([s["pressure"] for s in signatures[:4]])
    joints = torch.stack([s["joint_angles"] for s in signatures[:4]])
    batch = encoder(pressure, joints)
    for i in range(4):
        torch.testing.assert_close(batch[i], encoder(pressure[i], joints[i])[0], atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize("kind", KINDS)
def test_a_masked_links_pressures_are_hidden_from_the_encoder(kind, config, signatures):
    torch.manual_seed(0)
    encoder = kind(config).eval()
    item = signatures[0]
    masked = torch.zeros(1, 16, dtype=torch.bool)
    masked[0, 0] = True  # the palm
    other = item["pressure"].clone()
    other[:64] = 5.0  # the palm's 8 x 8 taxels
    a = encoder.embed(item["pressure"], item["joint_angles"], masked).z
    b = encoder.embed(other, item["joint_angles"], masked).z
    assert torch.equal(a, b)
    assert not torch.equal(encoder.embed(other, item["joint_angles"]).z, encoder.embed(item["pressure"],
                                                                                          item["joint_angles"]).z)


@pytest.mark.parametrize("pressure, joints, message", [
    (torch.zeros(423), torch.zeros(20), r"pressure must have 424 taxels per signature .*got shape \(1, 423\)"),
    (torch.full((424,), float("nan")), torch.zeros(20), "pressure has 424 NaN or infinite values"),
    (-torch.ones(424), torch.zeros(20), "pressure has 424 negative values"),
    (torch.zeros(424), torch.zeros(19), r"joint_angles must have shape \(1, 20\)"),
    (torch.zeros(424), torch.tensor([float("inf")] * 20), "joint_angles has 20 NaN or infinite values"),
])
def test_bad_signatures_are_refused_naming_the_problem(config, pressure, joints, message):
    with pytest.raises(ValueError, match=message):
        GraphTactileEncoder(config)(pressure, joints)


def test_a_signature_without_pressure_is_refused(config):
    with pytest.raises(ValueError, match=r"missing \['pressure'\]"):
        GraphTactileEncoder(config).encode({"joint_angles": torch.zeros(20), "n_O": torch.zeros(424, 3)})


def test_a_hand_whose_link_names_differ_is_refused(tmp_path, config, hand):
    # The packaged hand with its little finger's links (and joints) called pinky_*.
    for path in (hand.model_path, DEFAULT_YAML):
        (tmp_path / path.name).write_text(path.read_text().replace("little", "pinky"))
    renamed = HandSpec.load(tmp_path / DEFAULT_YAML.name)
    with pytest.raises(ValueError, match="hand 'palmhand' differs in its tactile link names, joint names"):
        GraphTactileEncoder(config, renamed)
    with pytest.raises(ValueError, match="differs in its tactile link names"):
        GraphTactileEncoder(dataclasses.replace(config, tactile_links=renamed.tactile_links))


def test_weights_round_trip_and_are_refused_by_the_other_kind(tmp_path, config, signatures):
    torch.manual_seed(0)
    encoder = GraphTactileEncoder(config).eval()
    encoder.save_pretrained(tmp_path / "graph")
    loaded = GraphTactileEncoder.from_pretrained(tmp_path / "graph")
    assert torch.equal(loaded.encode(signatures[0]), encoder.encode(signatures[0]))
    with pytest.raises(ValueError, match="describes a 'tactile-graph-encoder' model, not tactile-mlp-encoder"):
        MlpTactileEncoder.from_pretrained(tmp_path / "graph")


def test_the_encoder_reads_its_sample_in_the_hands_units(config, signatures):
    encoder = GraphTactileEncoder(config)
    pressure = torch.stack([s["pressure"] for s in signatures])
    # log(p + 1): 0 where unpressed, increasing, finite on every stored signature
    scaled = encoder.log_pressure(pressure)
    assert torch.equal(scaled == 0, pressure == 0) and torch.isfinite(scaled).all()
    assert np.all(np.diff(encoder.log_pressure(torch.tensor([0.0, 0.5, 2.0, 10.0])).numpy()) > 0)
