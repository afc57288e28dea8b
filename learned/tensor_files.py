"""Named tensors in safetensors files, read and copied into a module with every check.

`read_tensors` turns a truncated, unparsable or (given its digest) damaged file into one
ValueError naming it;
`load_state_checked` refuses missing, unexpected (unless allowed), misshaped and non-finite
tensors, naming them; `file_sha256` is the digest a saved model records of its weights.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import torch
from safetensors import SafetensorError
from safetensors.torch import load
from torch import nn


def file_sha256(path) -> str:
    """The hex sha256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def read_tensors(path, sha256: str | None = None) -> dict[str, torch.Tensor]:
    """The tensors of a safetensors file; a missing file is a FileNotFoundError, a truncated or
    unparsable one, or one whose bytes' digest is not ``sha256`` (when given), a ValueError naming it."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"'{path}': no such file")
    data = path.read_bytes()
    digest = None if sha256 is None else hashlib.sha256(data).hexdigest()
    if digest != sha256:
        raise ValueError(f"'{path}': damaged (its sha256 {digest[:12]}... is not the recorded {sha256[:12]}...)")
    try:
        return load(data)
    except (SafetensorError, ValueError, RuntimeError) as e:
        raise ValueError(f"'{path}': not a readable safetensors file ({e})") from None


def load_state_checked(module: nn.Module, state: dict, source: str, strict: bool,
                       allow_unexpected: bool = False) -> list[str]:
    """Copies ``state`` into ``module``; ValueError listing missing (when strict), unexpected
    (unless allowed), misshaped or non-finite tensors. Returns the missing keys."""
    own = module.state_dict()
    missing = sorted(set(own) - set(state))
    unexpected = sorted(set(state) - set(own))
    misshaped = [f"{k}: checkpoint {tuple(v.shape)}, model {tuple(own[k].shape)}"
                 for k, v in state.items() if k in own and tuple(v.shape) != tuple(own[k].shape)]
    if misshaped:
        raise ValueError(f"checkpoint {source}: {len(misshaped)} misshaped keys: " + "; ".join(misshaped[:5]))
    if strict and missing:
        raise ValueError(f"checkpoint {source}: {len(missing)} missing keys: " + ", ".join(missing[:8]))
    if unexpected and not allow_unexpected:
        raise ValueError(f"checkpoint {source}: {len(unexpected)} unexpected keys: " + ", ".join(unexpected[:8]))
    bad = [f"{k} ({int((~torch.isfinite(v)).sum())} of {v.numel()})" for k, v in state.items()
           if k in own and v.is_floating_point() and not torch.isfinite(v).all()]
    if bad:
        raise ValueError(f"checkpoint {source}: non-finite values in " + ", ".join(bad[:8]))
    module.load_state_dict({k: v for k, v in state.items() if k in own}, strict=False)
    return missing
