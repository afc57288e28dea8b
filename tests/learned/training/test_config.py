"""Training configs are YAML files read strictly: a typo is one error naming the key."""

import subprocess
import sys

import pytest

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
    assert result.returncode != 0
    assert result.stderr.strip().splitlines() == [result.stderr.strip()] and "Traceback" not in result.stderr
    assert "key 'lrr' is not a field of" in result.stderr and str(bad) in result.stderr
    assert not out.exists()
