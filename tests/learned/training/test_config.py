"""Training configs are YAML files read strictly: a typo is one error naming the key."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from diagrams.cli import main as cli
from learned.config_io import load_config_file
from learned.training.diffusion import DiffusionTrainConfig
from learned.training.where2grasp import TrainConfig


def test_overrides_keep_the_defaults(tmp_path):
    path = tmp_path / "w.yaml"
    path.write_text("epochs: 3\nscales: [1, 1.1]\nmodel:\n  encoder: {depth: 2}\n  head_hidden: [32]\n")
    config = load_config_file(TrainConfig, path)
    assert config.epochs == 3 and config.scales == [1.0, 1.1] and config.model.head_hidden == (32,)
    assert config.model.encoder.depth == 2 and config.model.encoder.width == TrainConfig().model.encoder.width
    assert config.optim == TrainConfig().optim
    path.write_text('{"steps": 10, "corpus": ["a", "b"], "model": {"anchored": false}}')  # JSON is YAML
    config = load_config_file(DiffusionTrainConfig, path)
    assert config.steps == 10 and config.corpus == ("a", "b") and not config.model.anchored


@pytest.mark.parametrize("cls, text, problem", [
    (TrainConfig, "epochss: 3\n", "key 'epochss' is not a field of TrainConfig"),
    (TrainConfig, "model: {encoder: {widht: 3}}\n", "key 'model.encoder.widht' is not a field of PointMAEConfig"),
    (TrainConfig, "epochs: three\n", "key 'epochs' expected int, got str 'three'"),
    (DiffusionTrainConfig, "model: {schedule: {num_stepz: 3}}\n",
     "key 'model.schedule.num_stepz' is not a field of ScheduleConfig"),
    (DiffusionTrainConfig, "model: {schedule: {num_steps: 0}}\n", "key 'model.schedule' ScheduleConfig: num_steps"),
    (DiffusionTrainConfig, "steps: [1\n", "not YAML"),
    (DiffusionTrainConfig, "- 1\n", "expected a mapping of DiffusionTrainConfig fields, got list"),
])
def test_bad_config_names_the_file_and_key(tmp_path, cls, text, problem):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match=f"config '{path}':.*" + problem.replace("[", r"\[").replace("(", r"\(")):
        load_config_file(cls, path)


@pytest.mark.parametrize("module", ["learned.training.where2grasp", "learned.training.diffusion"])
def test_cli_typo_is_one_line_and_writes_nothing(tmp_path, module):
    bad = tmp_path / "bad.yaml"
    bad.write_text("lrr: 0.1\n")
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", module, "--config", str(bad), "--out", str(out)],
                            capture_output=True, text=True, timeout=120, check=False)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [result.stderr.strip()] and "Traceback" not in result.stderr
    assert "key 'lrr' is not a field of" in result.stderr and str(bad) in result.stderr
    assert not out.exists()


SAMPLE = Path(__file__).parents[2] / "data" / "grasp_sample"
CORPUS = [str(SAMPLE / "heuristic"), str(SAMPLE / "force-closure")]


def train_cli(capsys, model: str, out: Path, config: str, options: list[str]) -> tuple[int, str]:
    """(exit status, stderr) of ``palmgrasp train MODEL --out OUT [--config F] OPTIONS``."""
    argv = ["train", model, "--out", str(out), *options]
    if config:
        (out.parent / "config.yaml").write_text(config)
        argv += ["--config", str(out.parent / "config.yaml")]
    capsys.readouterr()
    try:
        status = cli(argv)
    except SystemExit as stopped:
        status = stopped.code
    return status, capsys.readouterr().err.strip()


@pytest.mark.parametrize("model, config, options, problem", [
    ("diffusion", "", ["--steps", "0"], "DiffusionTrainConfig: steps must be an integer >= 1, got 0"),
    ("diffusion", "", ["--steps", "-5"], "DiffusionTrainConfig: steps must be an integer >= 1, got -5"),
    ("tactile-encoder", "batch_size: 0\n", [], "TactileTrainConfig: batch_size must be an integer >= 1, got 0"),
    ("refiner", "val_fraction: 1.5\n", [], r"RefinerTrainConfig: val_fraction must be a number in \[0, 1\), got 1.5"),
    ("where2grasp", "pretrain_lr: -0.001\n", [], "TrainConfig: pretrain_lr must be a number > 0, got -0.001"),
    ("where2grasp", "", ["--epochs", "0"], "TrainConfig: epochs must be an integer >= 1, got 0"),
    ("where2grasp", "", ["--batch-size", "0"], "TrainConfig: batch_size must be an integer >= 1, got 0"),
    ("diffusion", "optim: {lr: .nan}\n", [], "optim.lr: must be a positive number, got nan"),
    ("diffusion", "", ["--corpus", "ABSENT"], "grasp dataset 'ABSENT': no shards under .*make training-data"),
    ("tactile-encoder", "", ["--corpus", "ABSENT"], "grasp dataset 'ABSENT': no shards under .*make tactile-corpus"),
    ("refiner", "", ["--corpus", "ABSENT"], "grasp dataset 'ABSENT': no shards under .*make tactile-corpus"),
    ("diffusion", "val_fraction: 0.9\n", ["--corpus", *CORPUS], "val_fraction 0.9 of 3 objects holds out 3, leaving"),
    ("tactile-encoder", "val_fraction: 0.9\n", ["--corpus", *CORPUS], "val_fraction 0.9 of 3 objects holds out 3"),
])
def test_a_bad_value_or_corpus_exits_2_with_one_line_and_claims_nothing(tmp_path, capsys, model, config, options,
                                                                       problem):
    absent = str(tmp_path / "absent")
    out = tmp_path / "out"
    status, err = train_cli(capsys, model, out, config, [absent if o == "ABSENT" else o for o in options])
    assert status == 2 and len(err.splitlines()) == 1 and "Traceback" not in err
    assert err.startswith(f"palmgrasp train {model}: error: ")
    assert re.search(problem.replace("ABSENT", re.escape(absent)), err), err
    assert not out.exists()  # nothing claimed: the corrected command is not refused


def test_the_corrected_command_trains_into_the_same_out(tmp_path, capsys):
    out = tmp_path / "out"
    tiny = "steps: 2\nsteps_per_epoch: 2\nbatch_size: 16\nkind: mlp\nencoder: {token_dim: 8, hidden: 16, rounds: 1, " \
           "z_dim: 4, projector_dim: 4}\n"
    for bad, options in (("val_fraction: 1.5\n", []), ("val_fraction: 0.34\noptim: {lr: -1}\n", []),
                         ("val_fraction: 0.34\n", ["--steps", "-5"]),
                         ("val_fraction: 0.34\n", ["--corpus", str(tmp_path / "absent")])):
        status, err = train_cli(capsys, "tactile-encoder", out, tiny + bad, options or ["--corpus", *CORPUS])
        assert status == 2 and "error: " in err and "differ" not in err and not out.exists()
    status, err = train_cli(capsys, "tactile-encoder", out, tiny + "val_fraction: 0.34\n", ["--corpus", *CORPUS])
    assert status == 0 and (out / "model" / "model.safetensors").is_file()
