"""run_tasks in this process, in a spawned pool and on a private Ray instance.

The two Ray tests (``-k ray``) start Ray each (about 10 s)."""

import contextlib
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

import diagrams
from diagrams.runs.parallel import run_tasks


def test_results_come_back_in_process_and_from_a_pool():
    assert list(run_tasks(math.sqrt, [4.0, 9.0])) == [2.0, 3.0]
    assert sorted(run_tasks(math.sqrt, [4.0, 9.0, 16.0], workers=2)) == [2.0, 3.0, 4.0]


def test_a_task_that_raises_in_the_pool_ends_the_run_without_running_the_rest(tmp_path):
    # Pool functions must be importable by the spawned workers (tests are not): each task is a
    # shell command for subprocess.check_call; the first fails, twenty slow ones behind it
    # each leave a file. Without cancelling, the pool runs all twenty before the error returns.
    tasks = [["sh", "-c", "exit 3"]] + [["sh", "-c", f"sleep 0.5; touch {tmp_path}/{i}"] for i in range(20)]
    with pytest.raises(subprocess.CalledProcessError):
        list(run_tasks(subprocess.check_call, tasks, workers=2))
    ran = len(list(tmp_path.iterdir()))
    assert ran <= 6, f"{ran} of the 20 tasks behind the failed one ran"


def _ray_probe():
    """A task function pickled by value (Ray workers cannot import a test module): prints,
    and returns where the worker found our ``diagrams`` package; "crash-once" kills its
    worker on the first try; "raise" raises."""
    def probe(task):
        import os

        import diagrams as shipped

        kind, folder = task
        if kind == "raise":
            raise ValueError(f"task {kind!r}: refused")
        marker = Path(folder) / "crashed"
        if kind == "crash-once" and not marker.exists():
            marker.touch()
            os._exit(1)
        print(f"probe {kind} done")
        return kind, shipped.__file__
    return probe


@pytest.mark.timeout(180)
def test_ray_ships_our_packages_retries_a_lost_worker_and_returns_results(tmp_path, capfd):
    results = dict(run_tasks(_ray_probe(), [("plain", str(tmp_path)), ("crash-once", str(tmp_path))],
                             workers=2, ray_address="local"))
    assert set(results) == {"plain", "crash-once"} and (tmp_path / "crashed").exists()
    for found in results.values():  # the worker imported the copy shipped as py_modules, not this checkout
        shipped, here = Path(found).parent, Path(diagrams.__file__).parent
        assert shipped != here
        assert (shipped / "runs" / "parallel.py").read_bytes() == (here / "runs" / "parallel.py").read_bytes()
    assert "probe plain done" in capfd.readouterr().out  # the worker's output reached the driver


@pytest.mark.timeout(180)
def test_ray_task_that_raises_reaches_the_caller(tmp_path):
    with pytest.raises(ValueError, match="task 'raise': refused"):
        list(run_tasks(_ray_probe(), [("raise", str(tmp_path))], workers=1, ray_address="local"))


def _kill_worker(marker: Path | None = None) -> list[str]:
    """A shell command that kills the pool worker running it (its parent), every time, or
    with ``marker`` only on the first run (it leaves the marker)."""
    if marker is None:
        return ["sh", "-c", "kill -9 $PPID; sleep 5"]
    return ["sh", "-c", f"if [ ! -e {marker} ]; then touch {marker}; kill -9 $PPID; sleep 5; fi"]


@pytest.mark.timeout(180)
def test_a_task_that_kills_its_worker_is_retried_alone_then_reported_and_the_rest_finish(tmp_path):
    always, once = _kill_worker(), _kill_worker(tmp_path / "killed_once")
    slow = [["sh", "-c", f"sleep 0.3; touch {tmp_path}/done_{i}"] for i in range(6)]
    lost = []
    results = list(run_tasks(subprocess.call, [once, always, *slow], workers=2,
                             on_lost=lambda task, reason: lost.append((task, reason)) or "lost"))
    assert results.count(0) == 7 and results.count("lost") == 1  # every task but the killer came back, once
    assert [task for task, _ in lost] == [always] and "died 4 times" in lost[0][1]
    assert len(list(tmp_path.glob("done_*"))) == 6 and (tmp_path / "killed_once").exists()


@pytest.mark.timeout(120)
def test_without_on_lost_a_task_that_kills_its_worker_ends_the_run_naming_it():
    with pytest.raises(RuntimeError, match="kill -9 .* its worker process died 4 times"):
        list(run_tasks(subprocess.call, [_kill_worker()], workers=2))


# A driver of a two-worker pool whose tasks sleep; once both workers run it prints their pids and
# the resource tracker's, then waits. Ctrl-C ends it with "interrupted" (as the command line does).
POOL_DRIVER = '''
import multiprocessing, sys, threading, time
from multiprocessing import resource_tracker
from diagrams.runs.parallel import run_tasks

def report():
    while len(multiprocessing.active_children()) < 2:
        time.sleep(0.1)
    time.sleep(1.0)  # both have started their tasks
    pids = [p.pid for p in multiprocessing.active_children()] + [resource_tracker._resource_tracker._pid]
    print(" ".join(str(pid) for pid in pids if pid), flush=True)

threading.Thread(target=report, daemon=True).start()
try:
    list(run_tasks(time.sleep, [300, 300], workers=2))
except KeyboardInterrupt:
    print("interrupted", flush=True)
    sys.exit(130)
'''


@pytest.fixture
def start_pool_driver():
    """Starts `POOL_DRIVER` in a session of its own; returns it and its workers' and tracker's
    pids. Whatever is left of its process group is killed at the end, whatever the test found
    (the group's id stays taken while any of them lives)."""
    started = []

    def start():
        driver = subprocess.Popen([sys.executable, "-c", POOL_DRIVER], stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True, cwd=Path(diagrams.__file__).parents[1],
                                  start_new_session=True)
        started.append(driver)
        pids = [int(pid) for pid in driver.stdout.readline().split()]
        assert len(pids) == 3, pids  # two workers and the resource tracker
        return driver, pids

    yield start
    for driver in started:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(driver.pid, signal.SIGKILL)
        driver.wait()


def _alive(pids: list[int], within: float) -> list[int]:
    """The processes of ``pids`` still running (not zombies) after waiting up to ``within`` s for them to end."""
    deadline = time.monotonic() + within
    while True:
        alive = [pid for pid in pids if psutil.pid_exists(pid) and psutil.Process(pid).status() != psutil.STATUS_ZOMBIE]
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.2)


@pytest.mark.timeout(120)
def test_workers_and_the_resource_tracker_end_when_the_driver_is_killed(start_pool_driver):
    driver, pids = start_pool_driver()
    driver.kill()  # kill -9: no clean-up code runs in the driver
    driver.wait(timeout=30)
    alive = _alive(pids, within=20)
    assert not alive, f"still running 20 s after their driver was killed: {alive}"


@pytest.mark.realtime
@pytest.mark.timeout(120)
@pytest.mark.parametrize("group", [True, False], ids=["ctrl-c", "driver-only"])
def test_an_interrupt_is_one_in_the_driver_and_stops_the_workers(start_pool_driver, group):
    driver, pids = start_pool_driver()
    if group:  # what a terminal's Ctrl-C does: SIGINT to the whole process group
        os.killpg(driver.pid, signal.SIGINT)
    else:  # kill -INT of the driver alone: it must stop its workers itself
        os.kill(driver.pid, signal.SIGINT)
    out, err = driver.communicate(timeout=30)
    alive = _alive(pids[:2], within=10)
    assert driver.returncode == 130 and out.strip() == "interrupted"
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert not alive, f"workers still running after Ctrl-C: {alive}"
