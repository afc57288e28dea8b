"""Session fixtures: a private asset cache; torch on one thread in every test; a loader of
the benchmark scripts."""

import functools
import importlib.util
import os
from pathlib import Path

import pytest

from learned.threads import torch_threads


@pytest.fixture(scope="session", autouse=True)
def asset_cache(tmp_path_factory):
    """Every test session processes objects into its own cache, never the user's."""
    path = tmp_path_factory.mktemp("palmgrasp_cache")
    previous = os.environ.get("PALMGRASP_CACHE")
    os.environ["PALMGRASP_CACHE"] = str(path)
    yield path
    if previous is None:
        os.environ.pop("PALMGRASP_CACHE", None)
    else:
        os.environ["PALMGRASP_CACHE"] = previous


@pytest.fixture(autouse=True)
def one_torch_thread():
    """Small tensors: one thread is faster, gives the same numbers on any machine and leaves
    the other cores to the worker processes some tests start."""
    with torch_threads(1):
        yield


@pytest.fixture(scope="session")
def load_benchmark():
    """``load(name)``: the module of ``benchmarks/<name>`` (scripts, not a package), imported
    once per session; importing runs nothing, since each guards ``main`` by ``__name__``."""

    @functools.cache
    def load(name: str):
        path = Path(__file__).parents[1] / "benchmarks" / name
        spec = importlib.util.spec_from_file_location(f"benchmark_{path.stem}", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    return load
