import dataclasses
import json
import shutil
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file

from diagrams.cli import main as cli
from learned.datasets.grasp_dataset import shard_paths
from learned.datasets.grasp_shards import read_shard, shard_name, write_shard
from learned.tactile.corpus import read_signatures
from learned.tactile.encoder import GraphTactileEncoder, MlpTactileEncoder
from learned.training.optim import OptimConfig
from learned.training.tactile_encoder import TactileTrainConfig, train
from object_models import ObjectLibrary
from object_models.holdout import seen_holdout

SAMPLE = Path(__file__).parents[2] / "data" / "grasp_sample"
CORPUS = (str(SAMPLE / "heuristic"), str(SAMPLE / "force-closure"))


def tiny(**overrides) -> TactileTrainConfig:
    settings = dict(corpus=CORPUS, steps=8, steps_per_epoch=2, batch_size=32, val_fraction=0.34,
                    optim=OptimConfig(lr=3e-3, warmup_steps=1))
    config = TactileTrainConfig(**{**settings, **overrides})
    small = dataclasses.replace(config.encoder, token_dim=16, hidden=32, rounds=2, z_dim=8, projector_dim=8)
    return dataclasses.replace(config, encoder=small)


@pytest.mark.parametrize("kind, model", [("graph", GraphTactileEncoder), ("mlp", MlpTactileEncoder)])
def test_pretraining_lowers_the_loss_resumes_exactly_and_records_its_objects(tmp_path, assert_resumes_exactly, kind,
                                                                             model):
    config = tiny(kind=kind)
    complete = train(config, tmp_path / "complete")
    history = [json.loads(line) for line in (tmp_path / "complete" / "history.jsonl").read_text().splitlines()]
    assert history[-1]["loss"] < history[0]["loss"]
    assert all(-1 < h["val_r2_all"] <= 1 for h in history)
    assert_resumes_exactly(train, config, tmp_path / "complete")
    encoder = model.from_pretrained(complete)
    signatures = read_signatures(CORPUS)
    trained, selected = set(encoder.provenance.trained_on), set(encoder.provenance.selected_on)
    assert trained and selected and not trained & selected and trained | selected == set(signatures.object_ids)
    # The force head's units: each wrench component's spread over the training rows.
    scale = torch.tensor(encoder.config.wrench_scale)
    assert scale.shape == (6,) and bool((scale > 0).all()) and scale[3:].min() > scale[:3].max()


@pytest.mark.parametrize("foreign", ["unseen", "report"])
def test_unseen_and_holdout_objects_never_enter_pretraining(tmp_path, foreign):
    object_id = ObjectLibrary.default().ids(split="unseen")[0] if foreign == "unseen" else seen_holdout(foreign)[0]
    shard = read_shard(shard_paths(SAMPLE / "heuristic")[0])
    shard.attrs.update(object_id=object_id, split="seen")  # a mislabelled shard must not slip through
    write_shard(tmp_path / "corpus" / "shards" / shard_name(object_id), shard)
    with pytest.raises(ValueError, match="outside the training pool"):
        train(tiny(corpus=(str(tmp_path / "corpus"),)), tmp_path / "out")


def test_a_corpus_without_settled_joint_angles_is_refused(tmp_path):
    (tmp_path / "old" / "shards").mkdir(parents=True)
    shutil.copy(Path(__file__).parents[2] / "data" / "grasp_shard_v2.h5", tmp_path / "old" / "shards" / "a.h5")
    with pytest.raises(ValueError, match="without settled joint angles .* rebuild it"):
        read_signatures((str(tmp_path / "old"),))


def test_the_cli_trains_and_a_wrong_kind_is_refused(tmp_path, capsys):
    config = tmp_path / "tiny.yaml"
    config.write_text("steps: 2\nsteps_per_epoch: 2\nbatch_size: 16\nval_fraction: 0.34\n"
                      "encoder: {token_dim: 8, hidden: 16, rounds: 1, z_dim: 4, projector_dim: 4}\n")
    assert cli(["train", "tactile-encoder", "--out", str(tmp_path / "run"), "--kind", "mlp", "--config", str(config),
                "--corpus", *CORPUS]) == 0
    assert MlpTactileEncoder.from_pretrained(tmp_path / "run" / "model").config.z_dim == 4
    config.write_text("kind: transformer\n")
    capsys.readouterr()
    with pytest.raises(SystemExit) as stopped:  # exit 2 with one line, as palmgrasp's own errors
        cli(["train", "tactile-encoder", "--out", str(tmp_path / "other"), "--config", str(config)])
    err = capsys.readouterr().err.strip()
    assert stopped.value.code == 2 and len(err.splitlines()) == 1
    assert err.startswith("palmgrasp train tactile-encoder: error: ") and "kind 'transformer': expected one of" in err
    assert not (tmp_path / "other").exists()


def test_a_flipped_byte_in_the_latest_checkpoint_is_refused_and_the_run_ends_the_same(tmp_path, capsys):
    config = tiny(kind="mlp")
    train(config, tmp_path / "complete")
    copy = tmp_path / "copy"
    shutil.copytree(tmp_path / "complete", copy)
    shutil.rmtree(copy / "model")
    weights = copy / "checkpoint_0008" / "model.safetensors"
    data = bytearray(weights.read_bytes())
    data[-1] ^= 0x01  # the high byte of the last float: the loaded model would differ
    weights.write_bytes(bytes(data))
    capsys.readouterr()
    train(config, copy)
    err = capsys.readouterr().err
    assert "checkpoint_0008 refused:" in err and "falling back to checkpoint_0006" in err
    a = load_file(str(tmp_path / "complete" / "model" / "model.safetensors"))
    b = load_file(str(copy / "model" / "model.safetensors"))
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
