"""diagrams/runs/object_tasks.py and run_tasks' progress reports: the shared loop of evaluation,
dataset build and the disturbance test records a failed object and goes on, and a worker's
progress reports reach the driver, in this process and from a pool."""

import json
import textwrap

import pytest

from diagrams.runs.object_tasks import ObjectTask, run_object_tasks, worker_count
from diagrams.runs.parallel import listening, report_progress, run_tasks


@pytest.fixture
def probe_module(tmp_path, monkeypatch):
    """A module of task functions that spawned workers can import (they get this sys.path)."""
    (tmp_path / "object_task_probe.py").write_text(textwrap.dedent('''
        from diagrams.runs.object_tasks import ObjectResult
        from diagrams.runs.parallel import report_progress

        def count(n):
            for _ in range(n):
                report_progress(1)
            return n

        def work(task):
            if task.payload < 0:
                return ObjectResult(task.object_id, error=f"payload {task.payload} is negative")
            report_progress(task.payload)
            return ObjectResult(task.object_id, value=task.payload * 10, units=1)
    '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    import object_task_probe
    return object_task_probe


@pytest.mark.parametrize("workers", [1, 2])
def test_progress_reports_reach_the_driver(probe_module, workers):
    heard = []
    results = sorted(run_tasks(probe_module.count, [3, 4], workers, on_progress=heard.append))
    assert results == [3, 4] and sum(heard) == 7


def test_a_failed_object_is_recorded_and_the_others_go_on(probe_module, tmp_path):
    errors_path = tmp_path / "errors.jsonl"
    seen = []
    tasks = [ObjectTask("a", 2), ObjectTask("bad", -1), ObjectTask("c", 5)]
    used = run_object_tasks(probe_module.work, tasks, seen.append, workers=1, total=3, done=0, unit="object",
                            desc="probe", errors_path=errors_path, progress=False, progress_label="verified")
    assert used == 1
    assert [(r.object_id, r.value, r.error) for r in seen] == [("a", 20, None), ("bad", None, "payload -1 is negative"),
                                                                ("c", 50, None)]
    assert [json.loads(line) for line in errors_path.read_text().splitlines()] == \
        [{"object_id": "bad", "reason": "payload -1 is negative"}]


def test_worker_count_is_one_per_task_and_one_per_core_at_most(monkeypatch):
    import diagrams.runs.parallel as parallel
    monkeypatch.setattr(parallel, "available_cores", lambda: 4)
    assert worker_count(None, 0) == 1 and worker_count(8, 3) == 3 and worker_count(2, 10) == 2
    assert worker_count(None, 10) == 4 and worker_count(1000, 10) == 4


def test_more_workers_than_cores_are_capped_and_the_run_says_so(probe_module, capsys):
    from diagrams.runs.parallel import available_cores
    cores = available_cores()
    used = run_object_tasks(probe_module.work, [ObjectTask(str(i), 1) for i in range(cores + 2)], lambda r: None,
                            workers=1000, total=cores + 2, done=0, unit="object", desc="probe", progress=False)
    assert used == cores
    assert f"--workers 1000: capped at the {cores} cores of this machine" in capsys.readouterr().err


def test_listening_routes_reports_here_and_restores_the_previous_listener():
    outer, inner = [], []
    with listening(outer.append):
        report_progress(2)
        with listening(inner.append):
            report_progress(3)
        report_progress(4)
    report_progress(5)  # nobody listens: dropped
    assert outer == [2, 4] and inner == [3]
