"""Runs independent per-object tasks in parallel: in this process, in a pool of spawned
processes on this machine, or on a Ray cluster.

Each task is a picklable argument to a module-level function; results come back as they
complete (not in submission order), so callers key them by what the task carries. Workers
are separate processes that build their own Drake stations; nothing is shared but the
task and its result. Results come back to the driver: a task returns everything it
produced (records, arrays) and the driver writes every file, since a worker's disk may be
another machine's. A task that raises ends the iteration with its error, and the tasks not
yet started are cancelled.
"""

from __future__ import annotations

import concurrent.futures
import importlib
import multiprocessing
import tempfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import TypeVar

Task = TypeVar("Task")
Result = TypeVar("Result")

PACKAGES = ("hand_models", "object_models", "learned", "diagrams")
RAY_RETRIES = 3


def run_tasks(function: Callable[[Task], Result], tasks: Iterable[Task], workers: int = 1,
              ray_address: str | None = None) -> Iterator[Result]:
    """``function(task)`` for every task, yielded as each completes.

    ``ray_address``: None runs ``workers`` spawned processes (one: in this process); an
    address (``auto``, ``ray://host:10001``, or ``local`` to start a private instance with
    ``workers`` CPUs) submits one Ray task per item, each asking for one CPU, in a job
    started here with `ray_runtime_env` and the workers' output printed here (Ray ships
    local packages only for a whole job: a caller that started Ray itself passes
    ``runtime_env=ray_runtime_env(empty_dir)`` to ``ray.init``). A Ray task lost with its
    worker or node runs again, up to ``RAY_RETRIES`` times, so ``function`` must be
    deterministic and idempotent, as the per-object tasks of evaluation and dataset builds
    are (the result depends only on the task, and the task writes no file); an exception
    that ``function`` raises is not retried.
    """
    tasks = list(tasks)
    if ray_address is not None:
        yield from _ray_results(function, tasks, workers, ray_address)
    elif workers <= 1:
        yield from map(function, tasks)
    else:
        context = multiprocessing.get_context("spawn")
        with concurrent.futures.ProcessPoolExecutor(workers, mp_context=context) as pool:
            futures = [pool.submit(function, task) for task in tasks]
            try:
                for future in concurrent.futures.as_completed(futures):
                    yield future.result()
            finally:
                for future in futures:
                    future.cancel()


def check_workers(workers: int | None) -> None:
    """``--workers`` must be a positive number of processes (None: all cores); runs check it
    before they write anything."""
    if workers is not None and workers < 1:
        raise ValueError(f"--workers {workers}: must be at least 1")


def ray_runtime_env(empty_dir: str) -> dict:
    """The Ray runtime environment of our tasks: this process's copy of our packages
    (``PACKAGES``, with the model weights in ``learned/weights``) shipped as ``py_modules``,
    so every node runs the code the driver records in its manifests; ``empty_dir``, an empty
    directory, is shipped as the workers' working directory, since without one Ray puts the
    driver's working directory ahead of the shipped packages on every worker's path (on
    another node that path may hold other code). Third-party packages (drake, torch, ...)
    are not shipped: every node needs the same Python environment."""
    modules = [str(Path(importlib.import_module(name).__file__).parent) for name in PACKAGES]
    return {"py_modules": modules, "working_dir": empty_dir, "excludes": ["__pycache__", "*.pyc"]}


def _ray_results(function, tasks, workers: int, address: str):
    import ray

    started_here = not ray.is_initialized()
    if started_here:
        options = {"num_cpus": workers} if address == "local" else {}
        with tempfile.TemporaryDirectory() as empty_dir:  # uploaded by ray.init
            ray.init(address=address, include_dashboard=False, log_to_driver=True,
                     runtime_env=ray_runtime_env(empty_dir), **options)
    pending = []
    try:
        remote = ray.remote(num_cpus=1, max_retries=RAY_RETRIES)(function)
        pending = [remote.remote(task) for task in tasks]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])
    finally:
        for reference in pending:
            ray.cancel(reference)
        if started_here:
            ray.shutdown()
