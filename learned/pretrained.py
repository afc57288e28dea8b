"""One save/load base for every model: a directory with ``model.safetensors`` and ``config.json``.

config.json is ``{"model": <model_name>, "config": {...}, "weights_sha256": <hex digest of
model.safetensors>, "provenance": {"trained_on": [...], "selected_on": [...], ...} or null}``.
`PretrainedModel.from_pretrained` checks everything and raises one error naming the file and
the problem: a missing file (FileNotFoundError); config.json that is not JSON, not an object,
another model's, with a missing or unknown key (the key named); a digest mismatch (changed or
truncated weights); an unparsable safetensors file; missing, unexpected, misshaped or
non-finite tensors (named). A model subclasses it and sets ``model_name``, ``config_class``
(built strictly by `learned.config_io`) and ``default_weights``; its ``__init__`` takes the config.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import ClassVar

import torch
from safetensors.torch import save_file
from torch import nn

from learned.config_io import config_from_dict, config_to_dict
from learned.provenance import Provenance
from learned.tensor_files import file_sha256, load_state_checked, read_tensors

WEIGHTS_FILE, CONFIG_FILE = "model.safetensors", "config.json"
SHIPPED_WEIGHTS = Path(__file__).with_name("weights")  # one folder per shipped model
CONFIG_KEYS = ("model", "config", "weights_sha256", "provenance")


class PretrainedModel(nn.Module):
    """Base of the saved models; see the module doc."""

    model_name: ClassVar[str]
    config_class: ClassVar[type]
    default_weights: ClassVar[Path | None] = None
    provenance: Provenance | None = None  # set by from_pretrained
    weights_dir: Path | None = None  # the directory from_pretrained read

    def save_pretrained(self, directory, provenance: Provenance | None = None) -> Path:
        """Writes model.safetensors, then config.json with its digest, into ``directory`` (created)."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        state = {k: v.detach().cpu().contiguous() for k, v in self.state_dict().items()}
        tmp = directory / f".{WEIGHTS_FILE}.tmp"
        save_file(state, str(tmp))
        os.replace(tmp, directory / WEIGHTS_FILE)
        write_model_config(directory, self.model_name, self.config, provenance)
        return directory

    @classmethod
    def from_pretrained(cls, directory=None, device: str | torch.device = "cpu"):
        """The model saved by `save_pretrained` (default: ``default_weights``), in eval mode."""
        directory = Path(directory if directory is not None else cls.default_weights)
        config, provenance = read_model_config(directory, cls.model_name, cls.config_class)
        model = cls(config)
        weights = directory / WEIGHTS_FILE
        load_state_checked(model, read_tensors(weights), f"'{weights}'", strict=True)
        model.provenance, model.weights_dir = provenance, directory
        return model.to(device).eval()


def write_model_config(directory: Path, model_name: str, config, provenance: Provenance | None) -> None:
    """config.json of ``directory``, with the digest of the model.safetensors already there."""
    payload = {"model": model_name, "config": config_to_dict(config),
               "weights_sha256": file_sha256(directory / WEIGHTS_FILE),
               "provenance": None if provenance is None else config_to_dict(provenance)}
    (directory / CONFIG_FILE).write_text(json.dumps(payload, indent=1) + "\n")


def read_model_config(directory: Path, model_name: str, config_class: type) -> tuple[object, Provenance | None]:
    """(config, provenance) of a saved model after checking config.json and the weights' digest."""
    for name in (WEIGHTS_FILE, CONFIG_FILE):
        if not (directory / name).is_file():
            raise FileNotFoundError(f"{model_name} weights '{directory}': missing {name}")
    path = directory / CONFIG_FILE
    try:
        found = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"'{path}': not JSON ({e})") from None
    if not isinstance(found, dict):
        raise ValueError(f"'{path}': expected a JSON object, got {type(found).__name__}")
    if found.get("model") != model_name:
        raise ValueError(f"'{path}': describes a '{found.get('model', 'unnamed')}' model, not {model_name}")
    for key in CONFIG_KEYS:
        if key not in found:
            raise ValueError(f"'{path}': key '{key}' is missing")
    unknown = sorted(set(found) - set(CONFIG_KEYS))
    if unknown:
        raise ValueError(f"'{path}': unknown key '{unknown[0]}' (expected {', '.join(CONFIG_KEYS)})")
    digest = file_sha256(directory / WEIGHTS_FILE)
    if found["weights_sha256"] != digest:
        raise ValueError(f"'{directory / WEIGHTS_FILE}': digest mismatch (sha256 {digest}, config.json records "
                         f"{found['weights_sha256']}): the weights were changed or truncated")
    config = config_from_dict(config_class, found["config"], f"'{path}': config", complete=True)
    provenance = (None if found["provenance"] is None else
                  config_from_dict(Provenance, found["provenance"], f"'{path}': provenance"))
    return config, provenance
