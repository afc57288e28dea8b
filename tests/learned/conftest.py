"""Fixtures of the trainer tests."""

import shutil

import pytest
import torch
from safetensors.torch import load_file


@pytest.fixture
def assert_resumes_exactly(tmp_path):
    """``check(train, config, run_dir)``: a copy of the finished 8-step run ``run_dir``,
    interrupted after its checkpoint at step 4 (the later checkpoints, the model and the
    history removed), resumed with ``train(config, copy)``, ends with the same weights."""
    def check(train, config, run_dir):
        resumed = tmp_path / "resumed"
        shutil.copytree(run_dir, resumed)
        for name in ("checkpoint_0006", "checkpoint_0008", "model", "history.jsonl"):
            shutil.rmtree(resumed / name) if (resumed / name).is_dir() else (resumed / name).unlink()
        train(config, resumed)
        a = load_file(str(run_dir / "model" / "model.safetensors"))
        b = load_file(str(resumed / "model" / "model.safetensors"))
        assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    return check
