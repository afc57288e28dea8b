"""Runs independent per-object tasks in parallel: in this process, in a pool of spawned
processes on this machine, or on a Ray cluster.

Each task is a picklable argument to a module-level function; results come back as they
complete (not in submission order), so callers key them by what the task carries. Workers
are separate processes that build their own Drake stations; nothing is shared but the
task and its result.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
from collections.abc import Callable, Iterable, Iterator
from typing import TypeVar

Task = TypeVar("Task")
Result = TypeVar("Result")


def run_tasks(function: Callable[[Task], Result], tasks: Iterable[Task], workers: int = 1,
              ray_address: str | None = None) -> Iterator[Result]:
    """``function(task)`` for every task, yielded as each completes.

    ``ray_address``: None runs ``workers`` spawned processes (one: in this process); an
    address (``auto``, ``ray://host:10001``, or ``local`` to start a private instance with
    ``workers`` CPUs) submits one Ray task per item, each asking for one CPU.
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
            for future in concurrent.futures.as_completed(futures):
                yield future.result()


def _ray_results(function, tasks, workers: int, address: str):
    import ray

    started_here = not ray.is_initialized()
    if started_here:
        options = {"num_cpus": workers} if address == "local" else {}
        ray.init(address=address, include_dashboard=False, log_to_driver=False, **options)
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(function)
        pending = [remote.remote(task) for task in tasks]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])
    finally:
        if started_here:
            ray.shutdown()
