"""Session fixtures: a private asset cache; torch on one thread in every test; a loader of
the benchmark scripts; the hand, the bundled can and grasps of it that every engine's tests
use. SIGINT is Python's again where the session started with it ignored."""

import functools
import importlib.util
import os
import signal
from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from hand_models import HandSpec, rigid_transform_to_grasp
from learned.threads import torch_threads
from object_models import DEFAULT_OBJECT_ID, ObjectLibrary


def pytest_configure(config):
    """A session started in the background (``make test &``, ``nohup``) inherits SIGINT ignored,
    and so would every process it starts: the Ctrl-C tests would then test the shell's job
    control, not the code. Python's handler is put back, so the processes the tests start get
    SIGINT's default and raise KeyboardInterrupt as under a terminal."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(scope="session", autouse=True)
def asset_cache(tmp_path_factory):
    """Every test session processes objects into its own cache, never the user's; the
    processes of one ``pytest -n`` session share it (each entry is installed by one rename,
    so two workers building the same object at once both end with a whole entry)."""
    base = tmp_path_factory.getbasetemp()
    path = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "palmgrasp_cache"
    path.mkdir(exist_ok=True)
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


@pytest.fixture(scope="session")
def hand():
    return HandSpec.load()


@pytest.fixture(scope="session")
def can(asset_cache):
    return ObjectLibrary.default().load(DEFAULT_OBJECT_ID)


@pytest.fixture(scope="session")
def grasp_at(hand):
    """q(p_HO, R_HO) with the object at X_HO in the palm frame, the hand open
    (default R_HO: the object's z axis along y_H, across the palm)."""
    def make(p_HO, R_HO=RotationMatrix.MakeXRotation(-np.pi / 2)):
        return rigid_transform_to_grasp(RigidTransform(R_HO, p_HO).inverse(), hand.open_pose)
    return make


@pytest.fixture(scope="session")
def can_on_palm(hand, can) -> float:
    """The height above the palm frame at which the can, lying across the palm, touches its
    palmar face (m)."""
    (_, _, palm_size), = hand.collision_primitives()[hand.palm_link]
    return palm_size[2] / 2 + np.ptp(can.trimesh().bounds[:, 0]) / 2


@pytest.fixture(scope="session")
def power_grasp(grasp_at, can_on_palm):
    """The can lying across the palm near the finger bases (4 cm toward them from the palm's
    centre), 7 mm above the palmar face. In protocol v1 it holds with about 5 mm of
    displacement, a quarter of the bound, under every perturbation of `StabilityConfig()`
    (tests/diagrams/protocol/test_stability.py asserts it), so its outcome does not depend on
    the machine. (At 3 cm and 1 cm above the palm it held with 7.8 mm on one CPU and dropped
    with 22.3 mm on another.)"""
    return grasp_at([0.04, 0.0, can_on_palm + 0.007])
