"""``palmgrasp dataset build``: any registered grasp method's candidates, each run through
settle-close-hold (protocol v1, no disturbance test), labelled with the outcome and the
settled tactile signature, written as one HDF5 shard per object (`learned.datasets.grasp_shards`).

Files in the output directory:
- ``build.json``: the build's settings and ``weights`` (the sha256 of every weights file the
  generator loads); a resumed build must match them, and a directory holding another build or
  an eval run is refused (nothing in it is touched), as is one another build is writing to
  (``.palmgrasp.lock``, `diagrams.runs.run_lock`).
- ``shards/<object>.h5``: one object's records, written atomically when the object is done.
- ``errors.jsonl``: one record per object that could not be built, with its reason (an object
  whose worker process died, e.g. killed, is retried first; see `run_tasks`).

With ``perturbed_grasps`` k > 0, k of each object's grasps (a seeded pick over all ranks) are
also run after one ``joints`` and one ``pose`` perturbation each (`learned.refiner.perturbation`,
at the refiner's step bound), stored after the generator's grasps with their own outcome
and signature.

Resuming skips the objects whose shard exists (after checking it), so an interrupted build
redoes at most the objects that were in progress and ends with the same records as an
uninterrupted one: an object's grasps come from its own seeded generator, and each worker
runs torch on one thread.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.metadata
import json
import subprocess
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path

import numpy as np

from diagrams.methods.interface import GraspMethod
from diagrams.protocol.outcome import INVALID, GraspOutcome
from diagrams.protocol.rollout import RolloutResult, RolloutRunner
from diagrams.runs.jsonl import read_jsonl
from diagrams.runs.manifest import (
    check_method_and_split,
    claim_manifest,
    directory_kind,
    load_method,
    resolve_station_config,
)
from diagrams.runs.object_tasks import ObjectResult, ObjectTask, run_object_tasks, worker_count
from diagrams.runs.objects import object_seed, select_objects, worker_context
from diagrams.runs.parallel import check_workers, ray_connection
from diagrams.runs.propose import propose_grasps
from diagrams.station.config import protocol_label, station_config_from_yaml
from hand_models import NUM_TACTILE, HandSpec
from hand_models.tactile_layout import TactileLayout
from learned.datasets.grasp_dataset import SHARD_DIR, shard_paths
from learned.datasets.grasp_shards import NO_PERTURBATION, Shard, read_shard, shard_name, write_shard
from learned.refiner.perturbation import KINDS, STEP, StepBound, perturb
from object_models import ObjectLibrary

PERTURBATION_STREAM = 1  # the perturbations' draws: a stream of the object's seed apart from the generator's


@dataclasses.dataclass(frozen=True)
class BuildSettings:
    """Everything that determines a build's records; a resumed build must have the same.
    ``candidates`` (default: ``grasps_per_object``) is the generator's budget, of which it
    ranks and keeps the best ``grasps_per_object``; ``perturbed_grasps`` of those are also run
    perturbed (see the module doc), within ``perturbation_bound`` (`StepBound` as a tuple)."""

    generator: str
    split: str
    objects: int
    grasps_per_object: int
    candidates: int | None = None
    seed: int = 0
    station_config: str | None = None
    object_ids: tuple[str, ...] | None = None
    perturbed_grasps: int = 0
    perturbation_bound: tuple[float, float, float] = dataclasses.astuple(STEP)

    def __post_init__(self):
        check_method_and_split(self.generator, self.split, "--generator")
        resolve_station_config(self)
        if self.objects <= 0 or self.grasps_per_object <= 0:
            raise ValueError(f"need --objects > 0 and --grasps-per-object > 0; got {self.objects}, "
                             f"{self.grasps_per_object}")
        if not 0 <= self.perturbed_grasps <= self.grasps_per_object:
            raise ValueError(f"--perturbed-grasps {self.perturbed_grasps}: must lie in [0, --grasps-per-object "
                             f"{self.grasps_per_object}]")
        object.__setattr__(self, "perturbation_bound", tuple(float(v) for v in self.perturbation_bound))
        StepBound(*self.perturbation_bound)
        if self.candidates is not None and self.candidates < self.grasps_per_object:
            raise ValueError(f"--candidates {self.candidates}: must be at least --grasps-per-object "
                             f"{self.grasps_per_object}")

    @property
    def budget(self) -> int:
        return self.candidates or self.grasps_per_object

    @property
    def rows_per_object(self) -> int:
        """Rollouts per object: the generator's grasps and the perturbed ones."""
        return self.grasps_per_object + len(KINDS) * self.perturbed_grasps

    def build_id(self) -> str:
        """A hash of the settings, stored in every shard of the build."""
        text = json.dumps(dataclasses.asdict(self), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def code_version() -> str:
    """The package version and, in a git checkout, its commit (``+dirty`` with local edits)."""
    version = importlib.metadata.version("palmgrasp")
    try:
        commit = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=Path(__file__).parent,
                                capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = ""
    return f"{version}+{commit}" if commit else version


@dataclasses.dataclass(frozen=True)
class _ObjectWork:
    """An object task's payload; ``generator`` is the method's class, pickled by reference (see
    `diagrams.runs.evaluation`)."""

    settings: BuildSettings
    generator: Callable[[], GraspMethod]
    code_version: str


def _build_object(task: ObjectTask) -> ObjectResult:
    """One object's shard (the result's value), built in a worker. What every object needs
    (library, hand, station config) is loaded outside the per-object error record: its failure
    is the whole build's and stops it."""
    settings = task.payload.settings
    library, hand = worker_context()
    config = station_config_from_yaml(settings.station_config, "build.json station_config")
    try:
        asset = library.load(task.object_id)
        ranked, _ = propose_grasps(task.payload.generator(), asset, hand, config, settings.budget,
                                   settings.grasps_per_object, settings.seed)
        runner = RolloutRunner(hand, asset, config)
    except Exception as error:  # one bad object is recorded and the build goes on
        return ObjectResult(task.object_id, units=settings.rows_per_object, error=f"{type(error).__name__}: {error}")
    rows = [(q, i, NO_PERTURBATION) for i, q in enumerate(ranked.q)]
    rows += _perturbations(ranked.q, settings, hand, asset.id)
    results = [_run(runner, q) for q, _, _ in rows]
    arrays = _arrays(results, rows, ranked.scores, TactileLayout.from_hand(hand).num_taxels, hand.num_joints)
    attrs = {"build_id": settings.build_id(), "object_id": asset.id, "category": asset.category,
             "split": asset.split, "generator": settings.generator, "seed": settings.seed,
             "object_seed": np.asarray(object_seed(settings.seed, asset.id), np.int64),
             "code_version": task.payload.code_version, "protocol_version": protocol_label(config)[0]}
    return ObjectResult(task.object_id, Shard(attrs, arrays), settings.rows_per_object)


def _perturbations(grasps: np.ndarray, settings: BuildSettings, hand: HandSpec,
                   object_id: str) -> list[tuple[np.ndarray, int, str]]:
    """(q, source rank, kind) of the object's perturbed grasps: ``perturbed_grasps`` ranks
    picked by the object's own generator (its own stream), one move of each kind per rank."""
    rng = np.random.default_rng([*object_seed(settings.seed, object_id), PERTURBATION_STREAM])
    bound = StepBound(*settings.perturbation_bound)
    picked = sorted(rng.choice(len(grasps), settings.perturbed_grasps, replace=False).tolist())
    return [(perturb(grasps[i], kind, hand, rng, bound), i, kind) for i in picked for kind in KINDS]


def _run(runner: RolloutRunner, q: np.ndarray) -> RolloutResult:
    try:
        return runner.run(q)
    except ValueError as error:  # a malformed grasp is recorded and the object goes on
        return RolloutResult(q, GraspOutcome(False, INVALID, detail=str(error)), float("nan"))


def _arrays(results: list[RolloutResult], rows: list[tuple], scores: np.ndarray, taxels: int,
            joints: int) -> dict[str, np.ndarray]:
    n = len(results)
    pressure = np.zeros((n, taxels), np.float32)
    n_O = np.zeros((n, taxels, 3), np.float32)
    wrenches = np.zeros((n, NUM_TACTILE, 6), np.float32)
    joint_angles = np.zeros((n, joints), np.float32)
    simulated = np.zeros(n, bool)
    for i, result in enumerate(results):
        if result.signature is not None:
            simulated[i] = True
            wrenches[i] = result.signature.contact_wrenches
            joint_angles[i] = result.signature.joint_angles
            if result.signature.reading is not None:
                reading = result.signature.reading
                pressure[i] = reading.pressure
                n_O[i] = np.where(reading.pressure[:, None] > 0, reading.n_O, 0.0)  # meaningful where pressed
    return {
        "q": np.stack([r.q for r in results]).astype(np.float64),
        "grasp_index": np.array([source for _, source, _ in rows], np.int32),
        "score": np.asarray(scores, np.float64)[[source for _, source, _ in rows]],
        "success": np.array([r.outcome.success for r in results]),
        "reason": np.array([r.outcome.reason for r in results], dtype=object),
        "displacement": np.array([r.outcome.displacement for r in results], np.float64),
        "penetration": np.array([r.penetration for r in results], np.float64),
        "closed_at": np.array([r.closed_at for r in results], np.float64),
        "simulated": simulated,
        "pressure": pressure,
        "n_O": n_O,
        "contact_wrenches": wrenches,
        "cpu_s": np.array([r.cpu_s for r in results], np.float64),
        "joint_angles": joint_angles,
        "perturbation": np.array([kind for _, _, kind in rows], dtype=object),
    }


def _check_run_wide(settings: BuildSettings, workers: int | None) -> tuple[Callable[[], GraspMethod], dict]:
    """The generator's class and its weights' digests (`load_method`); a ValueError, before
    anything is written, for what would fail every object: a worker count below one, an object
    that is not in the library or not of the build's split, a generator that cannot be made or
    whose weights cannot be loaded."""
    check_workers(workers)
    library = ObjectLibrary.default()
    wrong = [oid for oid in settings.object_ids if library.info(oid).split != settings.split]
    if wrong:
        raise ValueError(f"object ids not of the '{settings.split}' split: {wrong[:5]}")
    return load_method(settings.generator, "--generator")


def _manifest(settings: BuildSettings, weights: dict[str, str]) -> dict:
    """``build.json``: the settings and the generator's weights' digests."""
    wanted = dataclasses.asdict(settings)
    wanted.update(object_ids=list(settings.object_ids), perturbation_bound=list(settings.perturbation_bound),
                  weights=weights)
    return wanted


def _finished_shards(settings: BuildSettings, out: Path) -> dict[str, Path]:
    """The finished shards of the build in ``out``, checked to be this build's, one per object."""
    done = {}
    for path in shard_paths(out):
        attrs = read_shard(path).attrs
        if attrs["build_id"] != settings.build_id():
            raise ValueError(f"shard '{path}' belongs to another build (build_id {attrs['build_id']}, "
                             f"this build {settings.build_id()})")
        if attrs["object_id"] in done:
            raise ValueError(f"shards '{done[attrs['object_id']]}' and '{path}' both hold object "
                             f"'{attrs['object_id']}'")
        done[attrs["object_id"]] = path
    return done


def build_dataset(settings: BuildSettings, out: Path, workers: int | None = None,
                  ray_address: str | None = None, progress: bool = True) -> dict:
    """Builds (or resumes) a dataset into ``out`` and returns `dataset_info` of it plus this
    invocation's throughput. Objects run in ``workers`` processes here or on the Ray cluster
    at ``ray_address`` (see `diagrams.runs.parallel.run_tasks`); shards are written here."""
    out = Path(out)
    if settings.object_ids is None:
        ids = select_objects(ObjectLibrary.default(), settings.split, settings.objects, settings.seed)
        settings = dataclasses.replace(settings, object_ids=tuple(ids))
    generator, weights = _check_run_wide(settings, workers)
    with ray_connection(ray_address, worker_count(workers, len(settings.object_ids))), \
            claim_manifest(out / "build.json", _manifest(settings, weights), "a different build's shards"):
        done = _finished_shards(settings, out)
        errors_path = out / "errors.jsonl"
        failed = {e["object_id"] for e in read_jsonl(errors_path)}
        version = code_version()
        work = _ObjectWork(settings, generator, version)
        tasks = [ObjectTask(oid, work) for oid in settings.object_ids if oid not in done and oid not in failed]
        wall0, built = time.perf_counter(), 0

        def write(result: ObjectResult) -> None:
            nonlocal built
            if result.error is None:
                write_shard(out / SHARD_DIR / shard_name(result.object_id), result.value)
                built += result.value.num_grasps

        workers = run_object_tasks(_build_object, tasks, write, workers=workers,
                                   total=len(settings.object_ids) * settings.rows_per_object,
                                   done=len(done) * settings.rows_per_object, unit="grasp", desc=settings.generator,
                                   errors_path=errors_path, ray_address=ray_address, progress=progress)
        wall = time.perf_counter() - wall0
        info = dataset_info(out)
    info["this_run"] = {"labelled_grasps": built, "wall_s": wall, "workers": workers,
                        "grasps_per_core_hour": built / (wall * workers / 3600) if built else 0.0}
    return info


def dataset_info(root: Path) -> dict:
    """Counts of a built dataset: objects, the generator's grasps, successes and success ratio
    (None without grasps), in total and per category; the perturbed rows and their successes;
    object errors; the build settings. A directory that is not a dataset build is a
    ValueError naming it."""
    root = Path(root)
    if not root.is_dir():
        raise ValueError(f"dataset directory '{root}': {'not a directory' if root.exists() else 'does not exist'}")
    kind = directory_kind(root)
    if kind != "a dataset build":
        raise ValueError(f"dataset directory '{root}': holds {kind or 'no build.json'}, not a dataset build")
    per_category = defaultdict(lambda: {"objects": 0, "grasps": 0, "successes": 0})
    perturbed = {"grasps": 0, "successes": 0}
    for path in shard_paths(root):
        shard = read_shard(path)
        generated = shard.arrays["perturbation"] == NO_PERTURBATION
        success = shard.arrays["success"]
        row = per_category[shard.attrs["category"]]
        row["objects"] += 1
        row["grasps"] += int(generated.sum())
        row["successes"] += int(success[generated].sum())
        perturbed["grasps"] += int((~generated).sum())
        perturbed["successes"] += int(success[~generated].sum())
    for row in [*per_category.values(), perturbed]:
        row["success_ratio"] = row["successes"] / row["grasps"] if row["grasps"] else None
    grasps = sum(r["grasps"] for r in per_category.values())
    successes = sum(r["successes"] for r in per_category.values())
    return {
        "build": json.loads((root / "build.json").read_text()),
        "objects": sum(r["objects"] for r in per_category.values()),
        "grasps": grasps,
        "successes": successes,
        "success_ratio": successes / grasps if grasps else None,
        "perturbed": perturbed,
        "object_errors": len(read_jsonl(root / "errors.jsonl")),
        "categories": dict(sorted(per_category.items())),
    }


def format_info(info: dict) -> str:
    """`dataset_info` as a table a person reads."""
    def ratio(row):
        return "-" if row["success_ratio"] is None else f"{row['success_ratio']:.3f}"
    lines = [f"{'category':<24}{'objects':>8}{'grasps':>8}{'success':>9}{'ratio':>8}"]
    for name, row in [*info["categories"].items(), ("total", info)]:
        lines.append(f"{name:<24}{row['objects']:>8}{row['grasps']:>8}{row['successes']:>9}{ratio(row):>8}")
    perturbed = info["perturbed"]
    if perturbed["grasps"]:
        counts = f"{perturbed['grasps']:>8}{perturbed['successes']:>9}{ratio(perturbed):>8}"
        lines.append(f"{'perturbed grasps':<32}{counts}")
    lines.append(f"object errors: {info['object_errors']}")
    return "\n".join(lines)
