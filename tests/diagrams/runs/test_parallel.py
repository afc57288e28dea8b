"""run_tasks in this process, in a spawned pool and on a private Ray instance.

The two Ray tests (``-k ray``) start Ray each (about 10 s)."""

import math
import subprocess
from pathlib import Path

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
