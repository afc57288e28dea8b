"""A training run's directory, shared by every trainer:

    out_dir/train_config.yaml   every field of the run's config; another config is refused
    out_dir/checkpoint_<n>/     model and optimizer tensors, state.json, their digests (`learned.training.checkpoints`)
    out_dir/history.jsonl       one record per epoch, rewritten after each
    out_dir/model/              the final model (`PretrainedModel.save_pretrained`, with provenance)

`RunDirectory(out_dir, config)` claims the directory: a trainer builds it only after its config
(valid by construction, `learned.training.checks`) and its inputs (corpus, weights, objects,
split) have been read, so a bad config or input writes nothing. `resume` restores the latest
undamaged checkpoint's history and random generators (a damaged one is named and the one before
it taken); `save_checkpoint` writes one atomically with them; `save_model` refuses a model with
non-finite weights; `train_steps` is the step-based trainers' loop around them, and
`run_trainer` their command line's config and error handling (one line on stderr, exit 2).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import yaml
from tqdm import tqdm

from learned.config_io import config_from_dict, config_to_dict, load_config_file, write_config_file
from learned.pretrained import PretrainedModel
from learned.provenance import Provenance
from learned.training.checkpoints import DIGESTS, checkpoints, load_checkpoint, load_optimizer, save_checkpoint
from learned.training.optim import optimizer_step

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
        """The latest undamaged checkpoint (None: a fresh run), with the history and both
        generators restored. A damaged checkpoint (a file that fails its digest or does not
        parse) is named on stderr and the one before it is taken; with none left the run starts
        afresh, saying so. The damaged files are left for the run to overwrite."""
        damaged = []
        for checkpoint in reversed(checkpoints(self.out_dir)):
            try:
                tensors, optimizer, state = load_checkpoint(checkpoint)
            except (ValueError, OSError) as e:
                print(f"{checkpoint.name} refused: {e}", file=sys.stderr)
                damaged.append(checkpoint.name)
                continue
            if damaged:
                print(f"falling back to {checkpoint.name}, the latest undamaged checkpoint", file=sys.stderr)
            if not (checkpoint / DIGESTS).is_file():
                print(f"{checkpoint.name}: no {DIGESTS} (written before checkpoints recorded digests); "
                      f"resumed unchecked", file=sys.stderr)
            self.history = state.pop("history")
            rng.bit_generator.state = state.pop("np_rng")
            generator.set_state(torch.tensor(state.pop("torch_rng"), dtype=torch.uint8))
            return Resumed(checkpoint, tensors, optimizer, state)
        if damaged:
            print(f"no undamaged checkpoint in '{self.out_dir}' ({', '.join(damaged)} refused): starting afresh",
                  file=sys.stderr)
        return None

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
        """The final model in ``out_dir/model/``, with the history written alongside; a model
        with non-finite weights (a diverged run) is a ValueError and no model is written."""
        self._write_history()
        bad = [name for name, value in model.state_dict().items()
               if value.is_floating_point() and not torch.isfinite(value).all()]
        if bad:
            raise ValueError(f"'{self.out_dir}': training diverged: non-finite weights in {len(bad)} tensor(s) "
                             f"({', '.join(bad[:4])}); no model written (see the losses in {HISTORY_FILE})")
        return model.save_pretrained(self.out_dir / MODEL_DIR, provenance)

    def train_steps(self, model: torch.nn.Module, opt: torch.optim.Optimizer, rng: np.random.Generator,
                    generator: torch.Generator, config, step: Callable[[], dict[str, float]],
                    validate: Callable[[], dict[str, float]], desc: str) -> None:
        """Resumes from the latest checkpoint, then runs up to ``config.steps`` optimiser steps,
        each `optimizer_step` with ``config.optim`` and ``step()`` (it computes the losses, fills
        the gradients and returns each term's value). Every ``config.steps_per_epoch`` steps and
        at the end it logs the terms' means with ``validate()`` and writes a checkpoint."""
        done = 0
        resumed = self.resume(rng, generator)
        if resumed is not None:
            model.load_state_dict(resumed.tensors)
            load_optimizer(opt, resumed.optimizer)
            done = resumed.state["step"]
            print(f"resuming from {resumed.checkpoint.name}: step {done} of {config.steps}")
        bar = tqdm(total=config.steps, initial=done, unit="step", desc=desc)
        sums, t0 = {}, time.time()
        while done < config.steps:
            terms = optimizer_step(opt, config.optim, done, config.steps, step)
            done += 1
            for k, v in terms.items():
                sums[k] = sums.get(k, 0.0) + v
            count = 1 + (done - 1) % config.steps_per_epoch
            bar.update(1)
            bar.set_postfix({k: f"{v / count:.4f}" for k, v in sums.items()})
            if done % config.steps_per_epoch == 0 or done == config.steps:
                record = {"step": done, "seconds": round(time.time() - t0, 2),
                          **{k: v / count for k, v in sums.items()}, **validate()}
                self.log(record)
                bar.write(json.dumps(record))
                self.save_checkpoint(done, model.state_dict(), opt, rng, generator, step=done)
                sums, t0 = {}, time.time()
        bar.close()

    def _write_history(self) -> None:
        (self.out_dir / HISTORY_FILE).write_text("".join(json.dumps(r, allow_nan=False) + "\n" for r in self.history))


def trainer_parser(name: str, doc: str, config_class) -> argparse.ArgumentParser:
    """The command line every trainer starts from: ``palmgrasp train <name>``, described by the
    first paragraph of the trainer's module ``doc``, with ``--out`` and ``--config``."""
    summary = " ".join(doc.strip().split("\n\n")[0].split())
    parser = argparse.ArgumentParser(prog=f"palmgrasp train {name}", description=summary)
    parser.add_argument("--out", type=Path, required=True,
                        help="the run's directory (created; a run in it with the same config resumes)")
    parser.add_argument("--config", type=Path, default=None,
                        help=f"YAML of {config_class.__name__} fields (nested ones allowed), read strictly")
    return parser


def step_options(parser: argparse.ArgumentParser, default_corpus: tuple[str, ...]) -> None:
    """``--corpus``, ``--steps`` and ``--threads``, the options of the step-based trainers."""
    parser.add_argument("--corpus", nargs="+", default=None, help=f"dataset directories (default: {default_corpus})")
    parser.add_argument("--steps", type=int, default=None, help="optimiser steps in all (default: the config's)")
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's own)")


def step_overrides(args: argparse.Namespace) -> dict:
    """The config fields that `step_options` set (None: not given)."""
    return {"corpus": tuple(args.corpus) if args.corpus else None, "steps": args.steps, "threads": args.threads}


def run_trainer(name: str, config_class, config_path, overrides: dict, train: Callable, out_dir,
                adjust: Callable = lambda config: config) -> None:
    """A trainer's command: its config (``config_path``, a strict YAML of ``config_class``
    fields, or the defaults) with the ``overrides`` that are not None, then ``adjust``, trained
    into ``out_dir``; a bad config, input or output directory ends the command with one line
    on stderr naming it and exit status 2 (as ``palmgrasp``'s own errors and argparse's)."""
    try:
        config = load_config_file(config_class, config_path) if config_path else config_class()
        config = adjust(dataclasses.replace(config, **{k: v for k, v in overrides.items() if v is not None}))
        directory = train(config, out_dir)
    except (ValueError, OSError) as e:
        print(f"palmgrasp train {name}: error: {e}", file=sys.stderr)
        raise SystemExit(2) from None
    print(f"model written to {directory}")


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
