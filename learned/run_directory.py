"""A training run's directory, shared by every trainer:

    out_dir/train_config.yaml   every field of the run's config; another config is refused
    out_dir/checkpoint_<n>/     model and optimizer tensors, state.json (`learned.checkpoints`)
    out_dir/history.jsonl       one record per epoch, rewritten after each
    out_dir/model/              the final model (`PretrainedModel.save_pretrained`, with provenance)

`RunDirectory(out_dir, config)` claims the directory; `resume` restores the latest checkpoint's
history and random generators; `save_checkpoint` writes one atomically with them.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import yaml

from learned.checkpoints import latest_checkpoint, load_checkpoint, save_checkpoint
from learned.config_io import config_from_dict, config_to_dict, write_config_file
from learned.pretrained import PretrainedModel
from learned.provenance import Provenance

CONFIG_FILE, HISTORY_FILE, MODEL_DIR = "train_config.yaml", "history.jsonl", "model"


@dataclass
class Resumed:
    """The latest checkpoint: its directory, model and optimizer tensors and the trainer's state."""

    checkpoint: Path
    tensors: dict[str, torch.Tensor]
    optimizer: dict[str, torch.Tensor]
    state: dict


class RunDirectory:
    """One run of one config in ``out_dir`` (created); see the module doc."""

    def __init__(self, out_dir, config):
        self.out_dir = Path(out_dir)
        self.history: list[dict] = []
        path = self.out_dir / CONFIG_FILE
        if path.is_file():
            differ = _differing_keys(_stored_config(path, type(config)), config_to_dict(config))
            if differ:
                raise ValueError(f"'{self.out_dir}' holds a run with a different config ({path}: "
                                 f"{', '.join(differ[:8])} differ); use another out_dir")
        self.out_dir.mkdir(parents=True, exist_ok=True)
        write_config_file(config, path)

    def resume(self, rng: np.random.Generator, generator: torch.Generator) -> Resumed | None:
        """The latest checkpoint (None: a fresh run), with the history and both generators restored."""
        checkpoint = latest_checkpoint(self.out_dir)
        if checkpoint is None:
            return None
        tensors, optimizer, state = load_checkpoint(checkpoint)
        self.history = state.pop("history")
        rng.bit_generator.state = state.pop("np_rng")
        generator.set_state(torch.tensor(state.pop("torch_rng"), dtype=torch.uint8))
        return Resumed(checkpoint, tensors, optimizer, state)

    def log(self, record: dict) -> None:
        """Appends one record to the history and rewrites history.jsonl (strict JSON: a NaN or
        infinite value, such as a diverged loss or a validation metric without objects, is
        written as null and its key listed under ``non_finite``)."""
        bad = [key for key, value in record.items() if isinstance(value, float) and not math.isfinite(value)]
        self.history.append({**record, **dict.fromkeys(bad), **({"non_finite": bad} if bad else {})})
        self._write_history()

    def save_checkpoint(self, index: int, tensors: dict[str, torch.Tensor], opt: torch.optim.Optimizer,
                        rng: np.random.Generator, generator: torch.Generator, **state) -> Path:
        """``checkpoint_<index>/`` with the tensors, the optimizer, the history, both generators and ``state``."""
        state = {**state, "history": self.history, "np_rng": rng.bit_generator.state,
                 "torch_rng": generator.get_state().tolist()}
        return save_checkpoint(self.out_dir, index, tensors, opt, state)

    def save_model(self, model: PretrainedModel, provenance: Provenance) -> Path:
        """The final model in ``out_dir/model/``, with the history written alongside."""
        self._write_history()
        return model.save_pretrained(self.out_dir / MODEL_DIR, provenance)

    def _write_history(self) -> None:
        (self.out_dir / HISTORY_FILE).write_text("".join(json.dumps(r, allow_nan=False) + "\n" for r in self.history))


def _stored_config(path: Path, cls) -> dict:
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise ValueError(f"'{path}': not YAML ({' '.join(str(e).split())})") from None
    return config_to_dict(config_from_dict(cls, data, f"'{path}'", complete=True))


def _differing_keys(a, b, prefix: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        return [k for key in sorted(set(a) | set(b))
                for k in _differing_keys(a.get(key), b.get(key), f"{prefix}{key}.")]
    return [] if a == b else [prefix.rstrip(".")]
