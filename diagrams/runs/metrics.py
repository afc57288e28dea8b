"""Protocol v1 metrics over per-grasp records: SR per object averaged over objects, with a
95% bootstrap interval over objects, robust SR, reasons, penetration and cost."""

from __future__ import annotations

import collections

import numpy as np

PRECHECK_REASONS = ("penetration", "invalid")


def per_object_rate(records: list[dict], key: str) -> dict[str, float]:
    """Per object id, the fraction of its records whose ``key`` is true."""
    by_object = collections.defaultdict(list)
    for record in records:
        by_object[record["object_id"]].append(bool(record[key]))
    return {object_id: float(np.mean(values)) for object_id, values in by_object.items()}


def bootstrap_interval(values: np.ndarray, seed: int = 0, resamples: int = 2000) -> tuple[float, float]:
    """95% percentile bootstrap interval of the mean of ``values`` (NaNs when empty)."""
    if len(values) == 0:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    means = rng.choice(values, size=(resamples, len(values)), replace=True).mean(axis=1)
    low, high = np.percentile(means, [2.5, 97.5])
    return float(low), float(high)


def summarize(records: list[dict], disturbance: bool, seed: int = 0) -> dict:
    """The summary of one evaluation run from its per-grasp records; robust SR when the run
    had the disturbance test (a grasp that failed or was not simulated is not robust)."""
    sr = np.array(list(per_object_rate(records, "success").values()))
    summary = {
        "objects": len(sr),
        "grasps": len(records),
        "sr": float(sr.mean()) if len(sr) else float("nan"),
        "sr_ci95": bootstrap_interval(sr, seed),
        "reasons": dict(sorted(collections.Counter(r["reason"] for r in records).items())),
    }
    if disturbance:
        robust = np.array(list(per_object_rate(
            [dict(r, robust=bool(r.get("robust"))) for r in records], "robust").values()))
        summary["robust_sr"] = float(robust.mean()) if len(robust) else float("nan")
        summary["robust_sr_ci95"] = bootstrap_interval(robust, seed)
    depths = np.array([r["penetration"] for r in records if r["penetration"] is not None])
    if len(depths):
        summary["penetration_m"] = {"mean": float(depths.mean()), "median": float(np.median(depths)),
                                    "p95": float(np.percentile(depths, 95)), "max": float(depths.max())}
    summary.update(diversity(records))
    simulated = [r["cpu_s"] for r in records if r["reason"] not in PRECHECK_REASONS]
    summary["core_seconds_per_rollout"] = float(np.mean(simulated)) if simulated else float("nan")
    return summary


def diversity(records: list[dict]) -> dict:
    """Spread of the executed grasps per object, averaged over objects: ``palm_spread_m``, the
    RMS distance of the palm positions p_OH from their mean; ``joint_spread_rad``, the mean
    over joints of the standard deviation of the joint angles."""
    by_object = collections.defaultdict(list)
    for record in records:
        if record.get("q") is not None:
            by_object[record["object_id"]].append(record["q"])
    palm, joints = [], []
    for qs in by_object.values():
        q = np.asarray(qs, dtype=float)
        palm.append(np.sqrt(np.mean(np.sum((q[:, :3] - q[:, :3].mean(axis=0)) ** 2, axis=1))))
        joints.append(np.mean(np.std(q[:, 9:], axis=0)))
    nan = float("nan")
    return {"palm_spread_m": float(np.mean(palm)) if palm else nan,
            "joint_spread_rad": float(np.mean(joints)) if joints else nan}


def paired_difference(records_a: list[dict], records_b: list[dict], seed: int = 0) -> dict:
    """SR(a) - SR(b) over the objects both runs executed, with a 95% bootstrap interval over
    those objects (each resample keeps an object's two rates together)."""
    rate_a, rate_b = per_object_rate(records_a, "success"), per_object_rate(records_b, "success")
    common = sorted(set(rate_a) & set(rate_b))
    differences = np.array([rate_a[k] - rate_b[k] for k in common])
    return {"objects": len(common), "difference": float(differences.mean()) if len(common) else float("nan"),
            "ci95": bootstrap_interval(differences, seed)}
