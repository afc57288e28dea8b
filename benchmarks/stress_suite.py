"""The stress suite: grasps under named configurations that a household object makes harder
(never protocol v1; each is labelled ``v1-modified`` with its differences).

    python benchmarks/stress_suite.py [--stress low_friction heavy low_friction_heavy] [--objects 25]
        [--runs results/tables/unseen/*] [--replan tactile-refined] [--seed 0] [--workers N]
        [--out runs/stress]

The configurations are ``diagrams/station/stress_<name>.yaml``: ``low_friction`` (hand-object
friction 0.5 for v1's 0.8), ``heavy`` (twice the density, 1000 kg/m^3, with the mass clamp at
1 kg for v1's 0.5), and both. On the first ``--objects`` unseen objects of the tables' seeded
choice (those of ``benchmarks/method_sr.py``), for each configuration:
1. every committed grasp of each run (``results/tables/unseen/<method>``: the grasps each method
   planned under v1) is executed again under the stress (`diagrams.runs.reexecution`);
2. each ``--replan`` method plans again under the stress (``palmgrasp eval --config``: a
   refined method's verification then closes the hand in the stressed world) and its G grasps
   are executed there.

Printed per configuration: SR of each method's committed grasps under v1 (as recorded) and
under the stress, with 95% intervals over objects and the paired difference; each replanned
method's SR, paired against its own committed grasps under the stress (what planning in the
stressed world buys) and against force-closure's and palm-diffusion's. Resumable: each
configuration's re-execution and each replanned run are their own folders under ``--out``.
"""

import argparse
from pathlib import Path

from diagrams.runs.evaluation import EvalSettings, run_evaluation
from diagrams.runs.jsonl import read_jsonl
from diagrams.runs.metrics import format_difference, format_share, paired_difference, success_rates
from diagrams.runs.objects import select_objects
from diagrams.runs.reexecution import by_object, records_on_objects, reexecute_object
from diagrams.runs.resumable import resume_object_records
from diagrams.station.config import DEFAULT_STATION_YAML, protocol_label, resolve_station_yaml, station_config_from_yaml
from object_models import ObjectLibrary

STRESSES = ("low_friction", "heavy", "low_friction_heavy")
COMPARED = ("force-closure", "palm-diffusion")


def stress_yaml(name: str) -> str:
    """The written-out station config of stress configuration ``name``."""
    path = DEFAULT_STATION_YAML.with_name(f"stress_{name}.yaml")
    if not path.is_file():
        raise ValueError(f"--stress {name}: no configuration {path.name} beside {DEFAULT_STATION_YAML.name}")
    return resolve_station_yaml(path)


def _line(name: str, records: list[dict], seed: int) -> str:
    rates = success_rates(records, seed=seed)
    return f"{name:<40} SR {format_share(rates['sr'], rates['sr_ci95'])} on {rates['objects']} objects"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--stress", nargs="+", default=list(STRESSES))
    parser.add_argument("--objects", type=int, default=25)
    parser.add_argument("--runs", type=Path, nargs="+", default=sorted(Path("results/tables/unseen").glob("*/")))
    parser.add_argument("--replan", nargs="*", default=["tactile-refined"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("runs/stress"))
    args = parser.parse_args()
    configs = {name: stress_yaml(name) for name in args.stress}
    ids = select_objects(ObjectLibrary.default(), "unseen", args.objects, args.seed)
    committed = records_on_objects(args.runs, ids)
    grouped = by_object(committed)
    methods = [Path(run).name for run in args.runs]
    for name, text in configs.items():
        label, differences = protocol_label(station_config_from_yaml(text))
        print(f"\n{name} ({label}: " + ", ".join(f"{k} {v['v1']} -> {v['run']}" for k, v in differences.items()) + ")")
        settings = {"runs": [str(r) for r in args.runs], "objects": ids, "config": text}
        stressed = resume_object_records(reexecute_object, list(grouped), (grouped, text, 0, args.seed),
                                         args.out / name / "reexecuted", settings, args.workers)
        per_method = {m: [r for r in stressed if Path(r["run"]).name == m] for m in methods}
        for method in methods:
            recorded = [dict(r, success=r["recorded_reason"] == "success") for r in per_method[method]]
            print(f"{_line(method + ' (committed, v1)', recorded, args.seed)}; under {name} "
                  f"{format_share(*(success_rates(per_method[method], seed=args.seed)[k] for k in ('sr', 'sr_ci95')))}"
                  f"; paired {format_difference(paired_difference(per_method[method], recorded, args.seed))}")
        for method in args.replan:
            out = args.out / name / f"replanned-{method}"
            run_evaluation(EvalSettings(method, "unseen", args.objects, 8, 64, args.seed, disturbance=False,
                                        station_config=text), out, workers=args.workers, progress=False)
            replanned = [r for r in read_jsonl(out / "grasps.jsonl") if r["object_id"] in set(ids)]
            print(_line(f"{method} (replanned under {name})", replanned, args.seed))
            for other in dict.fromkeys([method, *COMPARED]):
                if other in per_method:
                    print(f"{'':<4}minus {other} (committed, under {name}): "
                          f"{format_difference(paired_difference(replanned, per_method[other], args.seed))}")


if __name__ == "__main__":
    main()
