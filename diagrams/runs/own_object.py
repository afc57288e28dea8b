"""``palmgrasp grasp --mesh FILE``: a method's grasps on a user's own mesh, from one call.

The mesh becomes an asset as library objects do (`object_models.user_mesh`), the method gets
the same request as in a benchmark run (`propose_grasps`), and each grasp is executed under
protocol v1 with a Meshcat replay and a PNG (`RecordedRollouts`), unless ``sim=False``: then
the PNG shows the hand at q, before closing; a previous call's grasp files in ``out`` are
removed first. ``out/grasps.json`` holds one record per grasp:
rank, score, q, X_OH (4x4), the joint angles by name and, when simulated, the outcome
(success, reason, detail, displacement, penetration) and the files.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch

from diagrams.figures.grasp_png import render_grasp_png
from diagrams.methods.registry import DEFAULT_METHOD
from diagrams.runs.jsonl import write_json
from diagrams.runs.propose import propose_with_progress
from diagrams.runs.replay import RecordedRollouts, outcome_line
from diagrams.station.config import load_station_config
from hand_models import HandKinematics, HandSpec, grasp_to_rigid_transform
from object_models import ObjectAsset
from object_models.user_mesh import load_user_mesh

OUTCOME_KEYS = ("success", "reason", "detail", "displacement", "penetration")


def grasp_own_object(path: Path, scale: float = 1.0, method: str = DEFAULT_METHOD, grasps: int = 8,
                     candidates: int = 64, seed: int = 0, out: Path = Path("grasp_out"),
                     sim: bool = True) -> list[dict]:
    """Grasps of ``method`` on the mesh file ``path`` (file units * ``scale`` = metres), written
    into ``out``; returns the records of ``out/grasps.json``. Bad input is an ObjectError or
    ValueError naming it."""
    if grasps <= 0 or candidates < grasps:
        raise ValueError(f"need --grasps > 0 and --candidates >= --grasps; got {grasps}, {candidates}")
    start = time.perf_counter()
    asset = load_user_mesh(path, scale)
    hand, config = HandSpec.load(), load_station_config()
    ranked, _ = propose_with_progress(method, asset, hand, config, candidates, grasps, seed)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for stale in [*out.glob("grasp_*_final.png"), *out.glob("grasp_*_pregrasp.png"), *out.glob("grasp_*_replay.html")]:
        stale.unlink()  # a previous call's files: only this call's stand beside its grasps.json
    rollouts = RecordedRollouts(hand, asset, config) if sim else None
    records = []
    for index, (q, score) in enumerate(zip(ranked.q, ranked.scores)):
        record = grasp_record(index, q, score, hand)
        if rollouts is not None:
            result, files = rollouts.run(index, q, out)
            simulated = result.to_record()
            record.update({key: simulated[key] for key in OUTCOME_KEYS}, **files)
            print(outcome_line(index, result))
        else:
            record["png"] = str(_pregrasp_png(out / f"grasp_{index}_pregrasp.png", hand, asset, q, index))
            print(score_line(index, score))
        records.append(record)
    write_json(out / "grasps.json", {"object_id": asset.id, "mesh": str(path), "scale": scale, "method": method,
                                     "seed": seed, "candidates": candidates, "simulated": sim, "grasps": records})
    held = f"{sum(r['success'] for r in records)}/{len(records)} grasps held; " if sim else ""
    files = "Meshcat replays grasp_<i>_replay.html (open in a browser), PNGs" if sim else "PNGs"
    print(f"{asset.id}, {method}: {held}{files} and grasps.json in {out} ({time.perf_counter() - start:.1f} s)")
    return records


def score_line(index: int, score: float) -> str:
    """One printed line of a ranked grasp: its method's score to 3 decimals."""
    return f"grasp {index}: score {score:.3f}"


def grasp_record(index: int, q: np.ndarray, score: float, hand: HandSpec, frame: str = "O") -> dict:
    """One ranked grasp as ``grasps.json`` holds it: rank, score, q, the palm pose X_<frame>H
    (4x4) and the joint angles by name."""
    X_FH, theta = grasp_to_rigid_transform(q)
    return {"rank": index, "score": float(score) if np.isfinite(score) else None, "q": [float(v) for v in q],
            f"X_{frame}H": X_FH.GetAsMatrix4().tolist(),
            "joints": {name: float(angle) for name, angle in zip(hand.joint_names, theta)}}


def _pregrasp_png(path: Path, hand: HandSpec, asset: ObjectAsset, q: np.ndarray, index: int) -> Path:
    """A PNG of the open hand at grasp q, the object at the origin of W."""
    X_OH, theta = grasp_to_rigid_transform(q)
    X_OL = HandKinematics(hand).link_poses(torch.tensor(X_OH.GetAsMatrix4()), torch.tensor(theta)).numpy()
    X_WL = dict(zip(hand.link_names, X_OL))
    return render_grasp_png(path, hand, X_WL, asset, np.eye(4), title=f"{asset.id} grasp {index} at q (not simulated)")
