"""Configs as dataclasses, read strictly from plain dicts (JSON, YAML) and written back.

`config_from_dict(Config, data, source)` builds nested dataclasses from dicts: lists become the
annotated tuples or lists, ints pass for floats, and an unknown key, a value of the wrong type,
or a missing key (any, with ``complete=True``; else one without a default) is one ValueError
naming the source, the dotted key and the dataclass. Missing keys otherwise keep the
dataclass's defaults, so a YAML file of overrides is a partial dict. `config_to_dict` is the
inverse (tuples as lists).
"""

from __future__ import annotations

import dataclasses
import types
import typing
from pathlib import Path

import yaml


def config_to_dict(config) -> dict:
    """The dataclass as nested dicts, lists and scalars (JSON and YAML safe)."""
    return _plain(config)


def config_from_dict(cls, data, source: str, complete: bool = False):
    """``cls`` built from ``data``; ValueError naming ``source`` and the key (see the module doc)."""
    return _convert(cls, data, source, "", complete)


def load_config_file(cls, path) -> object:
    """``cls`` with the overrides of a YAML (or JSON) file; missing file: FileNotFoundError."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"config '{path}': no such file")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise ValueError(f"config '{path}': not YAML ({' '.join(str(e).split())})") from None
    return config_from_dict(cls, {} if data is None else data, f"config '{path}'")


def write_config_file(config, path) -> None:
    """Writes every field of ``config`` as YAML."""
    Path(path).write_text(yaml.safe_dump(config_to_dict(config), sort_keys=False))


def _plain(value):
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _fail(source: str, key: str, problem: str):
    where = f" key '{key}'" if key else ""
    raise ValueError(f"{source}:{where} {problem}")


def _convert(tp, value, source: str, key: str, complete: bool):
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if dataclasses.is_dataclass(tp):
        return _dataclass(tp, value, source, key, complete)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        rest = [a for a in args if a is not type(None)]
        if len(rest) == 1:
            return _convert(rest[0], value, source, key, complete)
        raise TypeError(f"config_from_dict: unsupported union {tp}")
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            _fail(source, key, f"expected a list, got {type(value).__name__} {value!r}")
        if origin is list:
            return [_convert(args[0], v, source, f"{key}[{i}]", complete) for i, v in enumerate(value)]
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, source, f"{key}[{i}]", complete) for i, v in enumerate(value))
        if len(value) != len(args):
            _fail(source, key, f"expected {len(args)} entries, got {len(value)}")
        return tuple(_convert(a, v, source, f"{key}[{i}]", complete) for i, (a, v) in enumerate(zip(args, value)))
    if tp is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if tp in (int, float, str, bool):
        if type(value) is not tp:
            _fail(source, key, f"expected {tp.__name__}, got {type(value).__name__} {value!r}")
        return value
    if tp is dict or origin is dict:
        if not isinstance(value, dict):
            _fail(source, key, f"expected a mapping, got {type(value).__name__}")
        return dict(value)
    raise TypeError(f"config_from_dict: unsupported field type {tp}")


def _dataclass(cls, value, source: str, key: str, complete: bool):
    if not isinstance(value, dict):
        _fail(source, key, f"expected a mapping of {cls.__name__} fields, got {type(value).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name for f in dataclasses.fields(cls) if f.init}
    prefix = f"{key}." if key else ""
    for name in value:
        if name not in fields:
            _fail(source, prefix + str(name), f"is not a field of {cls.__name__} (fields: {', '.join(sorted(fields))})")
    required = fields if complete else {f.name for f in dataclasses.fields(cls) if f.init and
                                        f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING}
    for name in sorted(required - set(value)):
        _fail(source, prefix + name, f"is missing ({cls.__name__} needs it)")
    kwargs = {name: _convert(hints[name], v, source, prefix + name, complete) for name, v in value.items()}
    try:
        return cls(**kwargs)
    except ValueError as e:  # a dataclass's own check of its values
        _fail(source, key, str(e))
