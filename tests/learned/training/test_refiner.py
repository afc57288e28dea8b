import dataclasses
import json
import shutil
from pathlib import Path

import pytest
import torch

from diagrams.runs.dataset_build import BuildSettings, build_dataset
from hand_models import HandSpec
from learned.refiner.model import TactileRefiner
from learned.refiner.rows import refiner_rows
from learned.tactile.encoder import GraphTactileEncoder, TactileEncoderConfig
from learned.training.optim import OptimConfig
from learned.training.refiner import RefinerTrainConfig, train
from object_models import ObjectLibrary

SAMPLE = Path(__file__).parents[2] / "data" / "grasp_sample"
CORPUS = (str(SAMPLE / "heuristic"), str(SAMPLE / "force-closure"))


@pytest.fixture(scope="module")
def encoder_dir(tmp_path_factory):
    torch.manual_seed(0)
    config = TactileEncoderConfig.for_hand(HandSpec.load(), token_dim=8, hidden=16, rounds=1, z_dim=4,
                                           projector_dim=4)
    return GraphTactileEncoder(config).save_pretrained(tmp_path_factory.mktemp("encoder"))


def tiny(encoder_dir, **overrides) -> RefinerTrainConfig:
    config = RefinerTrainConfig(corpus=CORPUS, encoder_weights=str(encoder_dir), steps=8, steps_per_epoch=2,
                                batch_size=32, val_fraction=0.34, optim=OptimConfig(warmup_steps=1))
    config = dataclasses.replace(config, refiner=dataclasses.replace(config.refiner, hidden=16, members=2))
    return dataclasses.replace(config, **overrides)


@pytest.fixture(scope="module")
def perturbed_corpus(tmp_path_factory):
    out = tmp_path_factory.mktemp("perturbed")
    settings = BuildSettings("heuristic", "seen", objects=1, grasps_per_object=3, candidates=4,
                             object_ids=("procedural/bottle_02",), perturbed_grasps=2)
    build_dataset(settings, out, workers=1, progress=False)
    return out


def test_a_perturbed_row_is_scored_with_the_signature_read_before_the_move(perturbed_corpus, encoder_dir):
    encoder = GraphTactileEncoder.from_pretrained(encoder_dir)
    rows = refiner_rows([perturbed_corpus], encoder, lambda object_id: torch.zeros(3))
    base = torch.nonzero(rows.actor).flatten()
    assert len(base) >= 1 and len(rows.q) > len(base)  # the sample's simulated grasps and their moves
    for i in torch.nonzero(~rows.actor).flatten():
        # its source: the base row whose q differs from it by at most the step bound
        distances = (rows.q[base] - rows.q[i]).abs().amax(dim=1)
        source = base[int(distances.argmin())]
        assert torch.equal(rows.z_t[i], rows.z_t[source]) and not torch.equal(rows.q[i], rows.q[source])


@pytest.mark.parametrize("encoder", ["graph", "none"])
def test_refiner_training_resumes_exactly_and_records_its_encoder(tmp_path, assert_resumes_exactly, encoder_dir,
                                                                  encoder):
    config = tiny(encoder_dir, encoder=encoder)
    complete = train(config, tmp_path / "complete")
    history = [json.loads(line) for line in (tmp_path / "complete" / "history.jsonl").read_text().splitlines()]
    assert len(history) == 4 and all(0 <= h["val_auc"] <= 1 for h in history)
    assert_resumes_exactly(train, config, tmp_path / "complete")
    refiner = TactileRefiner.from_pretrained(complete)
    assert refiner.config.tactile == (encoder == "graph") and len(refiner.heads) == 2
    if encoder == "graph":
        refiner.check_encoder(GraphTactileEncoder.from_pretrained(encoder_dir))
        assert refiner.config.encoder_model == "tactile-graph-encoder" and refiner.config.z_dim == 4
    trained, selected = set(refiner.provenance.trained_on), set(refiner.provenance.selected_on)
    assert trained and selected and not trained & selected
    assert all(ObjectLibrary.default().info(o).split == "seen" for o in trained | selected)


def test_a_corpus_of_one_object_is_refused_before_the_run_directory(encoder_dir, tmp_path):
    one = tmp_path / "one"
    shutil.copytree(SAMPLE / "heuristic", one)
    for shard in sorted((one / "shards").glob("*.h5"))[1:]:
        shard.unlink()
    with pytest.raises(ValueError, match="1 object.*at least 2 are needed.*make tactile-corpus"):
        train(tiny(encoder_dir, corpus=(str(one),)), tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_a_missing_corpus_names_the_command_that_builds_it(encoder_dir, tmp_path):
    with pytest.raises(ValueError, match="no shards under .*make tactile-corpus"):
        train(tiny(encoder_dir, corpus=(str(tmp_path / "absent"),)), tmp_path / "run")
