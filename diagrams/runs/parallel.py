"""Runs independent per-object tasks in parallel: in this process, in a pool of spawned
processes on this machine, or on a Ray cluster.

Each task is a picklable argument to a module-level function; results come back as they
complete (not in submission order), so callers key them by what the task carries. Workers
are separate processes that build their own Drake stations; nothing is shared but the
task and its result. Results come back to the driver: a task returns everything it
produced (records, arrays) and the driver writes every file, since a worker's disk may be
another machine's. A task that raises ends the iteration with its error, and the tasks not
yet started are cancelled. A task whose worker process dies (killed, out of memory, a crash
in native code) is run again, alone, up to ``RETRIES`` times; then ``on_lost`` gives its
result, so one such task does not end the run. A task may call `report_progress` while it
works; with ``on_progress`` the driver hears it (here and in a local pool, not from Ray).
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import ctypes
import importlib
import multiprocessing
import os
import signal
import sys
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import TypeVar

Task = TypeVar("Task")
Result = TypeVar("Result")

PACKAGES = ("hand_models", "object_models", "learned", "diagrams")
RETRIES = 3  # reruns of a task lost with its worker process (here or on Ray)
PROGRESS_PERIOD = 0.25  # s: how often a pool's driver forwards its workers' progress reports
# s: Ray forwards its workers' output asynchronously (a log monitor tails their files), so a Ray
# instance started here waits this long before its shutdown for the last lines to reach the driver
RAY_OUTPUT_GRACE = 2.0


def run_tasks(function: Callable[[Task], Result], tasks: Iterable[Task], workers: int = 1,
              ray_address: str | None = None,
              on_lost: Callable[[Task, str], Result] | None = None,
              on_progress: Callable[[int], None] | None = None) -> Iterator[Result]:
    """``function(task)`` for every task, yielded as each completes.

    ``ray_address``: None runs ``workers`` spawned processes (one: in this process); an
    address (``auto``, ``ray://host:10001``, or ``local`` to start a private instance with
    ``workers`` CPUs) submits one Ray task per item, each asking for one CPU, in a job
    started here with `ray_runtime_env` and the workers' output printed here (Ray ships
    local packages only for a whole job: a caller that started Ray itself passes
    ``runtime_env=ray_runtime_env(empty_dir)`` to ``ray.init``). A task lost with its worker
    process (or Ray node) runs again, up to ``RETRIES`` times, so ``function`` must be
    deterministic and idempotent, as the per-object tasks of evaluation and dataset builds
    are (the result depends only on the task, and the task writes no file); an exception
    that ``function`` raises is not retried. In a pool here, the tasks that were running
    when a worker died are rerun one at a time, so the one that kills its worker is known;
    once it has been lost ``RETRIES + 1`` times, ``on_lost(task, reason)`` is its result
    (without ``on_lost``: a RuntimeError naming it ends the run). ``on_progress(units)``
    hears the tasks' `report_progress` calls (in this process, or forwarded from a pool).
    """
    tasks = list(tasks)
    if ray_address is not None:
        yield from _ray_results(function, tasks, workers, ray_address, on_lost)
    elif workers <= 1:
        yield from _in_process(function, tasks, on_progress)
    else:
        yield from _pool_results(function, tasks, workers, on_lost, on_progress)


_REPORT: Callable[[int], None] | None = None  # where `report_progress` goes in this process


def report_progress(units: int = 1) -> None:
    """Tells the driver of the running task (if it listens) that ``units`` more of its work are done."""
    if _REPORT is not None:
        _REPORT(units)


@contextlib.contextmanager
def listening(on_progress: Callable[[int], None] | None):
    """Within it, `report_progress` in this process goes to ``on_progress``."""
    global _REPORT
    previous, _REPORT = _REPORT, on_progress
    try:
        yield
    finally:
        _REPORT = previous


def _in_process(function, tasks: list, on_progress) -> Iterator:
    for task in tasks:
        with listening(on_progress):
            result = function(task)
        yield result


def _pool_results(function, tasks: list, workers: int, on_lost, on_progress) -> Iterator:
    """`run_tasks` in spawned processes: a pool over the tasks not yet done; after a worker
    died, its suspects (the tasks started and not finished) one at a time, then the rest."""
    context = multiprocessing.get_context("spawn")
    started = context.SimpleQueue()  # written before the task runs, so a killed worker's start is never lost
    reports = context.SimpleQueue() if on_progress is not None else None
    todo, suspects, losses = list(range(len(tasks))), [], Counter()
    while todo or suspects:
        alone = bool(suspects)
        batch = [suspects.pop(0)] if alone else todo
        unfinished = set(batch)
        pool = concurrent.futures.ProcessPoolExecutor(1 if alone else min(workers, len(batch)), mp_context=context,
                                                      initializer=_init_worker,
                                                      initargs=(started, reports, os.getpid()))
        futures = {pool.submit(_tracked, function, i, tasks[i]): i for i in batch}
        try:
            for future in _completed(futures, reports, on_progress):
                try:
                    result = future.result()
                except BrokenProcessPool:
                    break
                unfinished.discard(futures[future])
                yield result
        except BaseException as error:
            if not isinstance(error, Exception):  # Ctrl-C, or the caller stopped: end the running tasks now
                _terminate_workers(pool)
            raise
        finally:
            for future in futures:
                future.cancel()
            pool.shutdown(wait=True, cancel_futures=True)
        heard = _drain(started) & unfinished  # drained after every pool, so no start carries over
        if alone:
            ran = unfinished  # the one task did not come back: its worker died, heard or not
        else:
            ran = heard or unfinished  # no start heard: a worker died before its task began; suspect them all
            todo = sorted(unfinished - ran)
            suspects.extend(sorted(ran))
            continue
        for i in ran:
            losses[i] += 1
            if losses[i] <= RETRIES:
                suspects.append(i)
            elif on_lost is None:
                raise RuntimeError(f"task {tasks[i]!r}: its worker process died {losses[i]} times")
            else:
                yield on_lost(tasks[i], f"its worker process died {losses[i]} times (killed, out of memory or "
                                        f"a crash in native code)")


def _completed(futures, reports, on_progress) -> Iterator:
    """The futures as they complete, forwarding the workers' progress reports meanwhile."""
    pending = set(futures)
    while pending:
        finished, pending = concurrent.futures.wait(pending, timeout=PROGRESS_PERIOD if reports is not None else None,
                                                    return_when=concurrent.futures.FIRST_COMPLETED)
        if reports is not None:
            units = sum(_drain_all(reports))
            if units:
                on_progress(units)
        yield from finished


_STARTED: multiprocessing.SimpleQueue | None = None


def _init_worker(started, reports, parent: int) -> None:
    """A pool worker's set-up: it dies with its driver ``parent``, ignores Ctrl-C (its driver
    stops it), and reports to the driver's queues."""
    global _STARTED, _REPORT
    _die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _STARTED = started
    _REPORT = reports.put if reports is not None else None


PR_SET_PDEATHSIG = 1  # linux/prctl.h
PARENT_POLL = 1.0  # s: where the kernel cannot signal it, how often a worker looks for its parent


def _die_with_parent(parent: int) -> None:
    """Ends this process when the process ``parent`` ends, however it ends: on Linux the kernel
    sends SIGKILL (``prctl(PR_SET_PDEATHSIG)``), elsewhere a thread polls for the parent. A
    parent already gone is noticed at once."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    else:
        def watch():
            while os.getppid() == parent:
                time.sleep(PARENT_POLL)
            os._exit(1)
        threading.Thread(target=watch, daemon=True, name="die-with-parent").start()
    if os.getppid() != parent:
        os._exit(1)


def _terminate_workers(pool: concurrent.futures.ProcessPoolExecutor) -> None:
    """Kills a pool's worker processes (the executor has no public way before Python 3.14)."""
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        with contextlib.suppress(Exception):
            process.kill()


def _tracked(function, index: int, task):
    """``function(task)`` in a pool worker, after telling the driver that task ``index`` started."""
    _STARTED.put(index)
    return function(task)


def _drain(started) -> set[int]:
    """The task indices the workers reported started (all written before the pool ended)."""
    return set(_drain_all(started))


def _drain_all(queue) -> list:
    items = []
    while not queue.empty():
        items.append(queue.get())
    return items


def check_workers(workers: int | None) -> None:
    """``--workers`` must be a positive number of processes (None: all cores); runs check it
    before they write anything."""
    if workers is not None and workers < 1:
        raise ValueError(f"--workers {workers}: must be at least 1")


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity where the platform tells it)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return os.cpu_count() or 1


def capped_workers(workers: int | None) -> tuple[int, str | None]:
    """(processes, note) for ``--workers`` on this machine: at most `available_cores` (None:
    all of them); the note says so when ``workers`` was capped (None otherwise). Each worker
    builds its own stations and models (about 0.5 GB), so more workers than cores only cost memory."""
    cores = available_cores()
    if workers is not None and workers > cores:
        return cores, f"--workers {workers}: capped at the {cores} cores of this machine"
    return workers or cores, None


@contextlib.contextmanager
def ray_connection(address: str | None, workers: int):
    """Connects to the Ray cluster at ``address`` for the block (None: does nothing; ``local``:
    starts a private instance with ``workers`` CPUs), with `ray_runtime_env`, so a run connects
    before it claims its directory; an address Ray cannot use or reach is a ValueError naming
    it. Already connected (a caller that started Ray itself): the block uses that connection."""
    if address is None:
        yield
        return
    import ray
    if ray.is_initialized():
        yield
        return
    options = {"num_cpus": workers} if address == "local" else {}
    with tempfile.TemporaryDirectory() as empty_dir:  # uploaded by ray.init
        try:
            ray.init(address=address, include_dashboard=False, log_to_driver=True,
                     runtime_env=ray_runtime_env(empty_dir), **options)
        except (ValueError, ConnectionError, RuntimeError, TimeoutError) as error:
            raise ValueError(f"--ray-address '{address}': cannot connect ({type(error).__name__}: "
                             f"{error})") from None
    try:
        yield
    finally:
        time.sleep(RAY_OUTPUT_GRACE)
        ray.shutdown()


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


def _ray_results(function, tasks, workers: int, address: str, on_lost):
    import ray

    with ray_connection(address, workers):
        yield from _ray_connected_results(ray, function, tasks, on_lost)


def _ray_connected_results(ray, function, tasks, on_lost):
    pending = []
    try:
        remote = ray.remote(num_cpus=1, max_retries=RETRIES)(function)
        task_of = {remote.remote(task): task for task in tasks}
        pending = list(task_of)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            try:
                result = ray.get(done[0])
            except (ray.exceptions.WorkerCrashedError, ray.exceptions.NodeDiedError) as error:
                if on_lost is None:
                    raise
                result = on_lost(task_of[done[0]], f"its Ray worker or node died {RETRIES + 1} times "
                                                   f"({type(error).__name__})")
            yield result
    finally:
        for reference in pending:
            ray.cancel(reference)
