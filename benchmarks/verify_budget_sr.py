"""What a verification budget k buys: the deployable pipeline (``tactile-refined-k*``) for
k = 1, 2, 4, 8 (or any ``--budgets`` up to the candidate budget), with the actor off, on with
the paper's strict acceptance rule (the deployable path's from camera views, `accept_margin`), and
on with each of ``--margins`` (default `ACCEPT_MARGIN`, the deployable path's from the whole cloud:
the rows named "margin 0.02"), beside palm-diffusion from the same cloud and the proxy's ranking
alone (k = 0), on the same objects, candidates and verifications.

    python benchmarks/verify_budget_sr.py [--split unseen] [--objects 100] [--grasps 8]
        [--candidates 64] [--budgets 1 2 4 8] [--margins 0.02] [--cloud full|"one view"|"two views"] [--seed 0]
        [--contact-weight W] [--workers N] [--out runs/verify_budget_sr]
        [--compare results/tables/unseen/tactile-refined ...]

Per object: palm-diffusion proposes the candidate budget from the cloud alone (the object's
whole surface cloud in O, as ``palmgrasp eval`` gives it, or with ``--cloud`` what one camera
view or two fused views of it show, the views of `benchmarks/partial_view_sr.py`
(`diagrams.runs.benchmark_clouds`), planned in the cloud frame K with the cameras' depth views as
``palmgrasp pick`` plans; the hand closes on the true object), the no-tactile critic orders those that pass
the cloud's pre-check (`diagrams.methods.budgeted.split_for_verification`), the hand settles and
closes at the best max(k) once (`GraspVerifier`, protocol phases 1-3), and for each k the first k
signatures are refined (`refine_split`; actor off: the tactile critic re-ranks them unmoved),
ranked either before the unverified ones or merged with them by the critics' bounds.
So the conditions differ only in what they read, paired by construction. Each condition's G
grasps are executed under protocol v1 (no disturbance test); a grasp shared by conditions is
rolled out once.

Printed per condition: SR (95% CI) overall and per source, the SR of the executed grasp (rank
0, what ``palmgrasp pick`` executes), the actor's paired effect at each k and its ceiling (the most
a perfect actor could add, `_ceiling`: the k verified grasps all holding, the rest unmoved),
paired differences to palm-diffusion (cloud) and to each ``--compare`` run (committed per-grasp
records of the same objects and seed, e.g. ``tactile-refined``, which verifies all 64 with the
model's pre-check), and the cost per object: compute core-s (proposal: anchors and sampling;
proxy; refinement at k) and the hand's simulated seconds of closing at k (what a real hand would
spend). Objects: the seeded choice ``palmgrasp eval`` makes (the first ``--objects`` of the
seen split's report or selection holdout for ``--split report`` or ``selection``: choose a
variant on the selection holdout, never on unseen or report objects; ``--contact-weight`` is
one: the critics' scores plus W times the contact coverage, `BudgetedTactileRefined.contact_weight`,
0 as shipped). Resumable: an object's
records are written once all its conditions are done; one command per ``--out`` at a time.
"""

import argparse
import dataclasses
import itertools
import time
from pathlib import Path

import numpy as np

from diagrams.methods.budgeted import (
    ACCEPT_MARGIN,
    RANKING,
    RANKINGS,
    VerificationSplit,
    refine_split,
    split_for_verification,
)
from diagrams.methods.refined import settle_close
from diagrams.methods.registry import make_method
from diagrams.protocol.rollout import RolloutRunner
from diagrams.runs.benchmark_clouds import CLOUDS, benchmark_clouds
from diagrams.runs.cloud_grasps import VerifierInCloudFrame
from diagrams.runs.jsonl import read_jsonl
from diagrams.runs.metrics import format_difference, format_rates, paired_difference, summarize
from diagrams.runs.objects import benchmark_objects, worker_context
from diagrams.runs.propose import grasp_request
from diagrams.runs.resumable import resume_object_records
from diagrams.station.config import load_station_config
from hand_models import moved_grasps
from learned.threads import torch_threads

BASE, PROXY = "palm-diffusion (cloud)", "proxy only (k=0)"


def condition_name(k: int, actor: bool, ranking: str = RANKING, margin: float = 0.0) -> str:
    return (f"k={k}" + ("" if ranking == "verified-first" else f" {ranking}") + ("" if actor else " actor off")
            + (f" margin {margin:g}" if margin else ""))


def _object_records(task: tuple) -> tuple[str, list[dict], str | None]:
    """(id, records of every condition, error) of one object, in a worker."""
    object_id, grasps, candidates, budgets, seed, cloud_name, margins, contact_weight = task
    actors = [(True, 0.0), (False, 0.0), *((True, margin) for margin in margins)]
    try:
        library, hand = worker_context()
        asset = library.load(object_id)
        config = load_station_config()
        method = make_method("palm-diffusion")
        cloud = benchmark_clouds(asset, hand, seed, (cloud_name,))[cloud_name]
        p_OK, points_K, views_K = cloud.planning_frame()
        normals = cloud.normals_O
        request = grasp_request(method, asset, hand, config, candidates, grasps, seed)
        request = dataclasses.replace(request, points_O=points_K, normals_O=normals, views=views_K)
        hand_K = VerifierInCloudFrame(request.verifier, p_OK)
        runner = RolloutRunner(hand, asset, config)
        with torch_threads(1):
            cpu0 = time.process_time()
            base = method.propose(dataclasses.replace(request, verifier=None, num_grasps=candidates)).q
            cpu1 = time.process_time()
            split = split_for_verification(base, points_K, normals, hand, max(budgets), views=views_K,
                                           contact_weight=contact_weight)
            cpu2 = time.process_time()
            verified = [settle_close(hand_K, q, precheck=False) for q in split.to_verify]
            ranked = {BASE: (base[:grasps], 0.0), PROXY: (_proxy_order(split)[:grasps], 0.0)}
            for k, (actor, margin), ranking in itertools.product(budgets, actors, RANKINGS):
                cpu3 = time.process_time()
                refined, _ = refine_split(_first(split, k), verified[:k], points_K, normals, hand, grasps, actor,
                                          ranking=ranking, views=views_K, min_gain=margin,
                                          contact_weight=contact_weight)
                ranked[condition_name(k, actor, ranking, margin)] = (refined.q, time.process_time() - cpu3)
    except Exception as error:  # one bad object is recorded and the benchmark goes on
        return object_id, [], f"{type(error).__name__}: {error}"
    closing = [np.nan if v is None or v.precheck_failure else v.closed_at for v in verified]
    rollouts: dict[bytes, dict] = {}
    records = []
    for condition, (q_K, refine_cpu) in ranked.items():
        k = int(condition.split()[0][2:]) if condition.startswith("k=") else 0
        cost = {"base_cpu_s": cpu1 - cpu0, "proxy_cpu_s": cpu2 - cpu1 if condition != BASE else 0.0,
                "refine_cpu_s": refine_cpu, "closing_sim_s": float(np.nansum(closing[:k])), "verified": k,
                "view_seconds": cloud.seconds_per_view * len(cloud.views)}
        for i, q in enumerate(moved_grasps(q_K, p_OK)):
            key = q.tobytes()
            if key not in rollouts:
                rollouts[key] = runner.run(q, disturbance=False).to_record()
            records.append({"object_id": object_id, "source": asset.source, "category": asset.category,
                            "condition": condition, "grasp_index": i, **cost, **rollouts[key]})
    return object_id, records, None


def _proxy_order(split: VerificationSplit) -> np.ndarray:
    return np.concatenate([split.to_verify, split.unverified, split.failed])


def _first(split: VerificationSplit, k: int) -> VerificationSplit:
    """The split a budget of k makes: the first k to verify, the rest unverified in the proxy's order."""
    return VerificationSplit(split.to_verify[:k], np.concatenate([split.to_verify[k:], split.unverified]),
                             split.failed, split.proxy)


def _cost_line(records: list[dict]) -> str:
    first = [r for r in records if r["grasp_index"] == 0]
    mean = {key: float(np.mean([r[key] for r in first])) for key in
            ("base_cpu_s", "proxy_cpu_s", "refine_cpu_s", "closing_sim_s")}
    compute = mean["base_cpu_s"] + mean["proxy_cpu_s"] + mean["refine_cpu_s"]
    return (f"compute {compute:.2f} core-s (proposal {mean['base_cpu_s']:.2f}, proxy {mean['proxy_cpu_s']:.2f}, "
            f"refine {mean['refine_cpu_s']:.3f}); closing {mean['closing_sim_s']:.2f} simulated s")


def _ceiling(proxy: list[dict], off: list[dict], k: int, grasps: int) -> str:
    """What a perfect actor could add at k with the actor off (``off``'s records), over the G
    grasps and on the executed one. It moves the k verified candidates only, the proxy's first k
    (``proxy``: the proxy-only records): at best each of them holds and ranks first, and the
    other G - k are the proxy's next ones, unmoved. So per object its G grasps hold at most
    k + the holds among the proxy's ranks k to G - 1 (all G where k >= G; fewer where fewer than
    k pass the cloud's pre-check: an upper bound), and its executed grasp always."""
    holds: dict[str, dict[str, list[bool]]] = {}
    for name, group in (("proxy", proxy), ("off", off)):
        for r in group:
            ranks = holds.setdefault(r["object_id"], {"proxy": [False] * grasps, "off": [False] * grasps})[name]
            ranks[r["grasp_index"]] = bool(r["success"])
    if not holds:
        return "no records"
    verified = min(k, grasps)
    gain = [verified + sum(h["proxy"][verified:]) - sum(h["off"]) for h in holds.values()]
    executed = [not h["off"][0] for h in holds.values()]
    return (f"at most +{100 * sum(gain) / (grasps * len(holds)):.1f} points over G ({sum(gain)} grasps on "
            f"{len(holds)} objects), the executed grasp +{100 * np.mean(executed):.1f}")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--split", choices=("unseen", "report", "selection"), default="unseen",
                        help="unseen objects, or the seen split's report or selection holdout")
    parser.add_argument("--objects", type=int, default=100)
    parser.add_argument("--grasps", type=int, default=8)
    parser.add_argument("--candidates", type=int, default=64)
    parser.add_argument("--budgets", type=int, nargs="+", default=[1, 2, 4, 8])
    parser.add_argument("--cloud", choices=CLOUDS, default="full",
                        help="plan from the whole surface cloud, or from one or two camera views")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--margins", type=float, nargs="*", default=[ACCEPT_MARGIN],
                        help="the actor also with these acceptance margins (each > 0; `refine`'s min_gain; the "
                             "default is the deployable path's from a cloud without views, ACCEPT_MARGIN)")
    parser.add_argument("--contact-weight", type=float, default=0.0,
                        help="a candidate weight on the contact-coverage term of the critics' scores (0 as "
                             "shipped); with --split selection only")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("runs/verify_budget_sr"))
    parser.add_argument("--compare", type=Path, nargs="*", default=[],
                        help="run folders with grasps.jsonl of the same objects and seed")
    args = parser.parse_args()
    if min(args.budgets) < 1 or max(args.budgets) > args.candidates:
        parser.error(f"--budgets {args.budgets}: each k must be 1 to --candidates {args.candidates}")
    if any(margin <= 0 for margin in args.margins):
        parser.error(f"--margins {args.margins}: each margin must be > 0 (0 is the actor on)")
    if args.contact_weight and args.split != "selection":
        parser.error("--contact-weight: a candidate is tried on --split selection only")
    settings = {k: v for k, v in vars(args).items() if k not in ("workers", "out", "compare")
                and (k != "margins" or args.margins)  # records from before --margins stay comparable
                and (k != "contact_weight" or args.contact_weight)}  # and those from before --contact-weight
    ids = benchmark_objects(args.split, args.objects, args.seed)
    start = time.perf_counter()
    records = resume_object_records(_object_records, ids, (args.grasps, args.candidates, sorted(args.budgets),
                                                            args.seed, args.cloud, tuple(args.margins),
                                                            args.contact_weight),
                                     args.out, settings, args.workers)
    print(f"{args.split}: {len({r['object_id'] for r in records})} objects, G = {args.grasps} of {args.candidates}, "
          f"from {'the whole surface cloud' if args.cloud == 'full' else args.cloud} "
          f"({time.perf_counter() - start:.0f} s this run; "
          f"{len(read_jsonl(args.out / 'errors.jsonl'))} object errors)")
    groups = {c: [r for r in records if r["condition"] == c] for c in dict.fromkeys(r["condition"] for r in records)}
    for condition, group in groups.items():
        summary = summarize(group, disturbance=False, seed=args.seed)
        first = summarize([r for r in group if r["grasp_index"] == 0], disturbance=False, seed=args.seed)
        print(f"{condition:<28} {format_rates(summary)}; the executed grasp (rank 0) {format_rates(first)}; "
              f"{_cost_line(group)}; reasons {summary['reasons']}")
        for source, rates in summary["by_source"].items():
            print(f"{'':<26}{source:<14} {format_rates(rates)}")
    for k, ranking, margin in itertools.product(sorted(args.budgets), RANKINGS, [0.0, *args.margins]):
        name = condition_name(k, True, ranking, margin)
        on, off = groups.get(name, []), groups.get(condition_name(k, False, ranking), [])
        rank0 = [[r for r in group if r["grasp_index"] == 0] for group in (on, off)]
        print(f"actor at {name}: on - off "
              f"{format_difference(paired_difference(on, off, args.seed))}; the executed grasp "
              f"{format_difference(paired_difference(*rank0, args.seed))}; a perfect actor: "
              f"{_ceiling(groups.get(PROXY, []), off, k, args.grasps)}")
    others = {BASE: groups.get(BASE, [])}
    others.update({str(path): read_jsonl(path / "grasps.jsonl") for path in args.compare})
    for condition, group in groups.items():
        lines = [f"{name}: {format_difference(paired_difference(group, other, args.seed))}"
                 for name, other in others.items() if name != condition and other]
        print(f"{condition} minus " + "; ".join(lines))

if __name__ == "__main__":
    main()
