"""Stored grasp records judged again in MuJoCo.

A record of protocol v1 (``palmgrasp eval``'s ``grasps.jsonl``, or the calibration set) holds
``q`` and the Drake verdict. One whose reason says it was never simulated (`NOT_SIMULATED`: the
pre-check failed, or the method never produced it) is not judged again.
"""

from __future__ import annotations

from diagrams.protocol.outcome import INVALID, METHOD_ERROR, PENETRATION
from hand_models import HandSpec
from mujoco_judge.rollout import MujocoRollout
from mujoco_judge.settings import JudgeSettings
from object_models import ObjectAsset

NOT_SIMULATED = (PENETRATION, INVALID, METHOD_ERROR)


def simulated(records: list[dict]) -> list[dict]:
    """The records whose grasp protocol v1 simulated (a hold was judged)."""
    return [r for r in records if r["reason"] not in NOT_SIMULATED]


def judge_stored(hand: HandSpec, asset: ObjectAsset, records: list[dict], settings: JudgeSettings,
                 disturbance: bool = False) -> list[dict]:
    """Per record of ``asset`` (each simulated by protocol v1, else a ValueError naming it), MuJoCo's
    verdict: ``mujoco_reason``, ``mujoco_success``, ``mujoco_displacement`` (m), ``mujoco_cpu_s``
    and, with the disturbance test, ``mujoco_robust``."""
    skipped = [r.get("grasp_index") for r in records if r["reason"] in NOT_SIMULATED]
    if skipped:
        raise ValueError(f"object '{asset.id}': grasps {skipped} were never simulated (reasons {NOT_SIMULATED})")
    rollout = MujocoRollout(hand, asset, settings)
    judged = []
    for record in records:
        verdict = rollout.run(record["q"], disturbance=disturbance)
        judged.append({"mujoco_reason": verdict.reason, "mujoco_success": verdict.success,
                       "mujoco_displacement": verdict.displacement if verdict.displacement == verdict.displacement
                       else None, "mujoco_cpu_s": verdict.cpu_s,
                       **({"mujoco_robust": verdict.robust} if disturbance else {})})
    return judged
