"""Protocol v1 metrics over per-grasp records: SR per object averaged over objects, with a
95% bootstrap interval over objects, for the whole run and per object source; robust SR,
reasons, penetration, diversity and cost.

Summaries are strict JSON (``json.dumps(summary, allow_nan=False)`` holds): a value that
cannot be computed is None, and ``summary["null_reasons"]`` maps its key to why (keys with a
value are not in it). A source's block in ``by_source`` always has values: a source is
listed only when it has records.
"""

from __future__ import annotations

import collections

import numpy as np

PRECHECK_REASONS = ("penetration", "invalid")
NOT_SIMULATED_REASONS = PRECHECK_REASONS + ("method_error",)  # no rollout: rejected at q, or q never came

_NO_GRASPS = "no executed grasps"
NULL_REASONS = {
    "sr": _NO_GRASPS, "sr_ci95": _NO_GRASPS, "robust_sr": _NO_GRASPS, "robust_sr_ci95": _NO_GRASPS,
    "penetration_m": "no grasp has a penetration depth",
    "palm_spread_m": "no grasp has q", "joint_spread_rad": "no grasp has q",
    "core_seconds_per_rollout": "no simulated grasp (none passed the pre-check, or the method failed)",
    "difference": "no object in both runs", "ci95": "no object in both runs",
}


def record_source(record: dict) -> str:
    """The object source of a record: ``record["source"]`` when present, else the prefix of
    its id "source/name" (procedural, random_urdfs, ycb or a user's source)."""
    if record.get("source"):
        return record["source"]
    source, slash, name = record["object_id"].partition("/")
    if not (source and slash and name):
        raise ValueError(f"record of object '{record['object_id']}': no 'source' and the id is not 'source/name'")
    return source


def by_source(records: list[dict]) -> dict[str, list[dict]]:
    """The records grouped by object source, sources sorted; an object whose records name two
    sources is an error."""
    sources: dict[str, str] = {}
    groups = collections.defaultdict(list)
    for record in records:
        source = record_source(record)
        first = sources.setdefault(record["object_id"], source)
        if source != first:
            raise ValueError(f"object '{record['object_id']}': records name two sources, '{first}' and '{source}'")
        groups[source].append(record)
    return dict(sorted(groups.items()))


def per_object_rate(records: list[dict], key: str) -> dict[str, float]:
    """Per object id, the fraction of its records whose ``key`` is true, ids sorted (so that a
    bootstrap over the rates does not depend on the order in which workers finished)."""
    by_object = collections.defaultdict(list)
    for record in records:
        by_object[record["object_id"]].append(bool(record[key]))
    return {object_id: float(np.mean(by_object[object_id])) for object_id in sorted(by_object)}


def bootstrap_interval(values: np.ndarray, seed: int = 0, resamples: int = 2000) -> tuple[float, float]:
    """95% percentile bootstrap interval of the mean of ``values`` (at least one value)."""
    if len(values) == 0:
        raise ValueError("bootstrap_interval: no values to resample")
    rng = np.random.default_rng(seed)
    means = rng.choice(values, size=(resamples, len(values)), replace=True).mean(axis=1)
    low, high = np.percentile(means, [2.5, 97.5])
    return float(low), float(high)


def _mean_and_interval(values, seed: int) -> tuple[float | None, tuple[float, float] | None]:
    """The mean of ``values`` and its 95% bootstrap interval; (None, None) when empty."""
    values = np.asarray(values, dtype=float)
    return (float(values.mean()), bootstrap_interval(values, seed)) if len(values) else (None, None)


def success_rates(records: list[dict], disturbance: bool = False, seed: int = 0) -> dict:
    """Objects, grasps, SR and (with the disturbance test) robust SR of ``records``, each SR
    the mean over objects of the per-object rate with its 95% bootstrap interval over objects;
    a grasp that failed or was not simulated is not robust."""
    block = {"objects": len({r["object_id"] for r in records}), "grasps": len(records)}
    block["sr"], block["sr_ci95"] = _mean_and_interval(list(per_object_rate(records, "success").values()), seed)
    if disturbance:
        robust = per_object_rate([dict(r, robust=bool(r.get("robust"))) for r in records], "robust")
        block["robust_sr"], block["robust_sr_ci95"] = _mean_and_interval(list(robust.values()), seed)
    return block


def _with_null_reasons(result: dict) -> dict:
    """``result`` with ``null_reasons`` naming why each of its None values is None."""
    return dict(result, null_reasons={key: NULL_REASONS[key] for key, value in result.items() if value is None})


def summarize(records: list[dict], disturbance: bool, seed: int = 0) -> dict:
    """The summary of one evaluation run from its per-grasp records: objects, grasps, SR (and
    robust SR when the run had the disturbance test) overall and per source in ``by_source``,
    reasons, penetration at q, diversity and core seconds per simulated rollout."""
    summary = success_rates(records, disturbance, seed)
    summary["by_source"] = {source: success_rates(group, disturbance, seed)
                            for source, group in by_source(records).items()}
    summary["reasons"] = dict(sorted(collections.Counter(r["reason"] for r in records).items()))
    depths = np.array([r["penetration"] for r in records if r["penetration"] is not None])
    summary["penetration_m"] = ({"mean": float(depths.mean()), "median": float(np.median(depths)),
                                 "p95": float(np.percentile(depths, 95)), "max": float(depths.max())}
                                if len(depths) else None)
    summary.update(diversity(records))
    simulated = [r["cpu_s"] for r in records if r["reason"] not in NOT_SIMULATED_REASONS]
    summary["core_seconds_per_rollout"] = float(np.mean(simulated)) if simulated else None
    return _with_null_reasons(summary)


def diversity(records: list[dict]) -> dict:
    """Spread of the executed grasps per object, averaged over objects: ``palm_spread_m``, the
    RMS distance of the palm positions p_OH from their mean; ``joint_spread_rad``, the mean
    over joints of the standard deviation of the joint angles; None when no record has q."""
    by_object = collections.defaultdict(list)
    for record in records:
        if record.get("q") is not None:
            by_object[record["object_id"]].append(record["q"])
    palm, joints = [], []
    for qs in by_object.values():
        q = np.asarray(qs, dtype=float)
        palm.append(np.sqrt(np.mean(np.sum((q[:, :3] - q[:, :3].mean(axis=0)) ** 2, axis=1))))
        joints.append(np.mean(np.std(q[:, 9:], axis=0)))
    return {"palm_spread_m": float(np.mean(palm)) if palm else None,
            "joint_spread_rad": float(np.mean(joints)) if joints else None}


def paired_difference(records_a: list[dict], records_b: list[dict], seed: int = 0) -> dict:
    """SR(a) - SR(b) over the objects both runs executed, with a 95% bootstrap interval over
    those objects (each resample keeps an object's two rates together), overall and per source
    in ``by_source`` (the sources of the shared objects); None values as in `summarize`."""
    rate_a, rate_b = per_object_rate(records_a, "success"), per_object_rate(records_b, "success")
    common = set(rate_a) & set(rate_b)
    groups = by_source([r for r in records_a if r["object_id"] in common])

    def paired(object_ids) -> dict:
        difference, ci95 = _mean_and_interval([rate_a[k] - rate_b[k] for k in sorted(object_ids)], seed)
        return {"objects": len(object_ids), "difference": difference, "ci95": ci95}

    result = paired(common)
    result["by_source"] = {source: paired({r["object_id"] for r in group}) for source, group in groups.items()}
    return _with_null_reasons(result)


def cost_per_object(records: list[dict]) -> dict[str, float | None]:
    """Mean core-seconds per object: ``proposing``, the method's own computation (its whole
    proposal less the verification it ran); ``verifying``, the phase 1-3 simulation it ran
    through its verifier; ``executing``, the protocol's rollouts of its G grasps (the
    benchmark's cost, not the method's). Objects whose records lack the proposal's timing
    (runs before it was recorded, or a method that raised) are left out; None without any."""
    proposals, executing = {}, collections.defaultdict(float)
    for record in records:
        executing[record["object_id"]] += record["cpu_s"] or 0.0
        if record.get("propose_cpu_s") is not None:
            proposals[record["object_id"]] = (record["propose_cpu_s"], (record["verifier"] or {}).get("cpu_s", 0.0))
    if not proposals:
        return {"proposing": None, "verifying": None, "executing": None}
    total, verifying = np.array(list(proposals.values())).T
    return {"proposing": float(np.mean(total - verifying)), "verifying": float(np.mean(verifying)),
            "executing": float(np.mean([executing[k] for k in proposals]))}


def format_share(value: float | None, ci95) -> str:
    """A rate and its 95% interval as printed: "97.5% (95% CI 95.0-99.4)"; "n/a" for None."""
    text = "n/a" if value is None else f"{100 * value:.1f}%"
    return f"{text} (95% CI {'n/a' if ci95 is None else f'{100 * ci95[0]:.1f}-{100 * ci95[1]:.1f}'})"


def format_rates(rates: dict) -> str:
    """One printed line for a block of `summarize` (the run or one of its sources): SR and
    robust SR with their intervals, objects and grasps; "n/a" for a None value."""
    text = f"SR {format_share(rates['sr'], rates['sr_ci95'])}"
    if "robust_sr" in rates:
        text += f", robust SR {format_share(rates['robust_sr'], rates['robust_sr_ci95'])}"
    return f"{text} on {rates['objects']} objects, {rates['grasps']} grasps"


def format_difference(paired: dict) -> str:
    """One printed line for a `paired_difference` result or one of its sources."""
    if paired["difference"] is None:
        return f"n/a ({NULL_REASONS['difference']})"
    low, high = paired["ci95"]
    return (f"{100 * paired['difference']:+.1f} points (95% CI {100 * low:+.1f} to {100 * high:+.1f}) "
            f"on {paired['objects']} shared objects")


def format_precheck(summary: dict) -> str:
    """The share of the candidates a method pre-checked that passed (from the verifier's counts)."""
    counts = summary.get("verifier") or {}
    if not counts.get("precheck"):
        return "n/a"
    return f"{100 * counts['precheck_passed'] / counts['precheck']:.1f}% of {counts['precheck']}"
