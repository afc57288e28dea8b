"""The per-grasp records behind the README's Tables I and II (``results/tables``) must be what
``benchmarks/method_sr.py`` would run today: the same objects, budget, station config and weights. A
change to any of them makes these fail, and the tables must then be run again."""

import json
from pathlib import Path

import pytest

from diagrams.runs.evaluation import run_manifest
from diagrams.runs.jsonl import read_jsonl
from diagrams.runs.manifest import load_method
from diagrams.runs.metrics import summarize

ROOT = Path(__file__).parents[1]
RUNS = sorted(manifest.parent for manifest in (ROOT / "results" / "tables").glob("*/*/run.json"))


def test_there_are_committed_table_runs():
    assert RUNS, "results/tables holds no run"


@pytest.mark.parametrize("run", RUNS, ids=lambda run: f"{run.parent.name}/{run.name}")
def test_committed_run_is_what_method_sr_runs_now(run, load_benchmark):
    split, method = run.parent.name, run.name
    _, weights = load_method(method, "--method")
    _, wanted = run_manifest(load_benchmark("method_sr.py").table_settings(method, split), weights)
    assert json.loads((run / "run.json").read_text()) == wanted
    records = read_jsonl(run / "grasps.jsonl")
    assert {r["config_sha256"] for r in records} <= {wanted["config_sha256"]}
    assert {r["object_id"] for r in records} <= set(wanted["object_ids"])
    assert len({(r["object_id"], r["grasp_index"]) for r in records}) == len(records), "a grasp recorded twice"
    if (run / "summary.json").exists():  # a finished run: its summary reprints from its records
        summary = json.loads((run / "summary.json").read_text())
        assert len(records) + summary["object_errors"] * wanted["grasps"] == wanted["objects"] * wanted["grasps"]
        assert summarize(records, disturbance=False)["sr"] == pytest.approx(summary["sr"])
