"""The grasp pipeline as one diagram: point cloud -> palm anchors -> candidate grasps -> ranking
-> the grasp to execute -> the hand closer -> the station; with a verification budget k, the
hand closes at k chosen candidates first and the refiner works on what it reported.

``MakeGraspPipeline`` composes `AnchorField` (Where2Grasp), `GraspSampler` (palm-anchored or
unanchored diffusion), `GraspRanker` (the score the diffusion methods rank by), then either
`GraspSelector` or the verification systems (`VerificationChooser`, `GraspVerification`,
`GraspRefiner`), and the protocol's systems around a station, simulated or (``hardware=True``)
a hand over LCM. It ranks exactly as the ``palm-diffusion`` method does and verifies and
refines as the ``tactile-refined-k*`` methods do (the same functions), so for the same seed
the diagram and ``palmgrasp eval`` produce the same grasps. Each learned system's output
depends on its inputs only: the models run once per cloud, however often the simulation
evaluates what is downstream.

In simulation without verification, ``StartGrasp`` puts the plant in the selected grasp's
initial state (hand at theta, object at X_WO = X_OH^-1) and points the hold load along -z of
O; then simulate. With verification, `diagrams.pipeline.palm_placement` runs it.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from diagrams.methods.diffusion import shipped_model
from diagrams.pipeline.anchor_field import AnchorField
from diagrams.pipeline.grasp_ranker import GraspRanker, GraspSelector
from diagrams.pipeline.grasp_refiner import GraspRefiner, VerificationChooser
from diagrams.pipeline.grasp_sampler import GraspSampler
from diagrams.pipeline.verification import GraspVerification
from diagrams.protocol.diagram import AddProtocol
from diagrams.protocol.precheck import PreCheck
from diagrams.station.config import StationConfig
from diagrams.station.station import MakeGraspStation, SetGraspInitialState, object_mass
from hand_models import HandSpec, grasp_to_rigid_transform
from hand_models.tactile_layout import TactileLayout
from object_models import ObjectAsset

HOLD_DIRECTION_O = np.array([0.0, 0.0, -1.0])


def MakeGraspPipeline(config: StationConfig, hand: HandSpec, asset: ObjectAsset | None = None, *, meshcat=None,
                      hardware: bool = False, lcm=None, anchored: bool = True, num_candidates: int = 64,
                      num_grasps: int = 8, seed: int = 0, rank: int = 0, verify: int | None = None,
                      actor: bool = True):
    """Builds the pipeline diagram.

    .. pydrake_system::

        name: GraspPipeline
        input_ports:
        - object.cloud
        - object.views (optional)
        - palm.reached (with ``verify``)
        - hold.direction_W (simulation only)
        output_ports:
        - object.anchor_scores (anchored only)
        - grasp.candidates
        - grasp.ranked
        - grasp.q (without ``verify``)
        - grasp.to_verify, verification.signatures, verification.status, grasp.refined,
          palm.request (with ``verify``)
        - closer.status
        - grasp.outcome (simulation only)
        - every output of the station, under its name

    ``object.cloud`` is a Drake ``PointCloud`` with normals in the object frame O (e.g.
    ``make_point_cloud(asset.points_O, asset.normals_O)``, or a camera's); ``object.views`` the
    depth views in O of the cameras that gave it (a tuple of `learned.points.free_space.DepthView`,
    e.g. `diagrams.station.cameras.depth_view`), which keep the sampler's projection and the
    cloud's pre-check out of the space they never saw; left unfixed, unseen space counts as
    free. ``asset`` is the
    simulated station's object (its model: simulation only, a hardware pipeline takes none).
    ``num_candidates`` is the sampling budget, ``num_grasps`` how many ranked grasps come out,
    ``seed`` seeds the sampler's torch generator and ``rank`` picks the executed grasp.

    Without ``verify`` the ranker's best ``num_grasps`` go to `GraspSelector` (``grasp.q``)
    and the closer; in simulation the ranker pre-checks with the object model, as
    ``palm-diffusion`` ranks in ``palmgrasp eval``, and `StartGrasp` puts the plant at the
    selected grasp. With ``verify`` = k (1 to ``num_candidates``), the deployable pipeline of
    the ``tactile-refined-k*`` methods, which reads no object model: the ranker pre-checks with
    the cloud's stand-in, `VerificationChooser` picks k candidates by the no-tactile critic,
    `GraspVerification` closes the hand at each through the closer and the station's ports, the
    `GraspRefiner` (``actor`` on or off) refines them on the signatures read, and the sequencer
    executes entry ``rank`` of ``grasp.refined`` with the same closer. Whoever moves the palm
    answers ``palm.request`` with ``palm.reached`` and restarts the closer
    (`diagrams.pipeline.palm_placement.RunVerifiedGrasp`).

    Subsystems: ``station``, ``anchor_field``, ``sampler``, ``ranker``, ``selector`` (without
    ``verify``) or ``chooser``, ``verification`` and ``refiner`` (with it), ``closer`` and, in
    simulation, ``hold_load`` and ``judge``. A hardware pipeline given an ``asset``, a
    simulated one without, and a ``verify`` outside 1 to ``num_candidates`` are ValueErrors.
    """
    if hardware and asset is not None:
        raise ValueError(f"MakeGraspPipeline: hardware=True takes no object model (got asset '{asset.id}'): the "
                         f"pipeline plans from object.cloud, the hand reports the rest")
    if not hardware and asset is None:
        raise ValueError("MakeGraspPipeline: a simulated station needs the object's asset (the world to simulate)")
    if verify is not None and not 1 <= verify <= num_candidates:
        raise ValueError(f"MakeGraspPipeline: verify = {verify}: the verification budget k must be 1 to "
                         f"num_candidates = {num_candidates}")
    builder = DiagramBuilder()
    station = builder.AddNamedSystem("station", MakeGraspStation(
        config, hand, asset, meshcat=meshcat, hardware=hardware, lcm=lcm))
    sampler = builder.AddNamedSystem("sampler", GraspSampler(shipped_model(anchored), hand, num_candidates, seed))
    precheck = PreCheck.of_object(hand, asset, config) if verify is None and not hardware else None
    ranker = builder.AddNamedSystem("ranker", GraspRanker(precheck, num_candidates if verify else num_grasps, hand,
                                                          config.protocol))
    builder.ExportInput(sampler.GetInputPort("object.cloud"), "object.cloud")
    builder.ConnectInput("object.cloud", ranker.GetInputPort("object.cloud"))
    builder.ExportInput(sampler.GetInputPort("object.views"), "object.views")
    builder.ConnectInput("object.views", ranker.GetInputPort("object.views"))
    if anchored:
        field = builder.AddNamedSystem("anchor_field", AnchorField())
        builder.ConnectInput("object.cloud", field.GetInputPort("object.cloud"))
        for port in (sampler.GetInputPort("object.anchor_scores"), ranker.GetInputPort("object.anchor_scores")):
            builder.Connect(field.GetOutputPort("object.anchor_scores"), port)
        builder.ExportOutput(field.GetOutputPort("object.anchor_scores"), "object.anchor_scores")
    builder.Connect(sampler.GetOutputPort("grasp.candidates"), ranker.GetInputPort("grasp.candidates"))
    builder.ExportOutput(sampler.GetOutputPort("grasp.candidates"), "grasp.candidates")
    builder.ExportOutput(ranker.GetOutputPort("grasp.ranked"), "grasp.ranked")
    mass = None if hardware else object_mass(station)
    if verify is None:
        selector = builder.AddNamedSystem("selector", GraspSelector(rank, len(hand.joint_names)))
        builder.Connect(ranker.GetOutputPort("grasp.ranked"), selector.GetInputPort("grasp.ranked"))
        protocol = AddProtocol(builder, station, hand, config, mass, verification=hardware)
        builder.Connect(selector.GetOutputPort("hand.preshape"), protocol.closer.GetInputPort("hand.preshape"))
        builder.ExportOutput(selector.GetOutputPort("grasp.q"), "grasp.q")
    else:
        verification = _add_verification(builder, station, ranker, hand, config, verify, num_grasps, rank, actor)
        protocol = AddProtocol(builder, station, hand, config, mass, verification=hardware,
                               status=verification.GetOutputPort("execution.closer_status"))
        builder.Connect(verification.GetOutputPort("hand.preshape"), protocol.closer.GetInputPort("hand.preshape"))
        builder.Connect(protocol.closer.GetOutputPort("closer.status"), verification.GetInputPort("closer.status"))
        builder.ExportInput(verification.GetInputPort("palm.reached"), "palm.reached")
    builder.ExportOutput(protocol.closer.GetOutputPort("closer.status"), "closer.status")
    if not hardware:
        builder.ExportInput(protocol.load.GetInputPort("hold.direction_W"), "hold.direction_W")
        builder.ExportOutput(protocol.judge.GetOutputPort("grasp.outcome"), "grasp.outcome")
    for i in range(station.num_output_ports()):
        port = station.get_output_port(i)
        builder.ExportOutput(port, port.get_name())
    diagram = builder.Build()
    diagram.set_name("GraspPipeline")
    return diagram


def _add_verification(builder, station, ranker, hand: HandSpec, config: StationConfig, budget: int, num_grasps: int,
                      rank: int, actor: bool) -> GraspVerification:
    """The chooser, the verification sequencer and the refiner (see `MakeGraspPipeline`),
    wired to the ranker and the station's hand ports and exported."""
    chooser = builder.AddNamedSystem("chooser", VerificationChooser(hand, budget, config.protocol))
    refiner = builder.AddNamedSystem("refiner", GraspRefiner(hand, num_grasps, config.protocol, actor))
    verification = builder.AddNamedSystem("verification", GraspVerification(
        len(hand.joint_names), TactileLayout.from_hand(hand).num_taxels, config.plant.time_step, budget,
        hand.open_pose, rank))
    builder.Connect(ranker.GetOutputPort("grasp.ranked"), chooser.GetInputPort("grasp.ranked"))
    for system in (chooser, refiner):
        builder.ConnectInput("object.cloud", system.GetInputPort("object.cloud"))
        builder.ConnectInput("object.views", system.GetInputPort("object.views"))
    builder.Connect(chooser.GetOutputPort("verification.split"), refiner.GetInputPort("verification.split"))
    builder.Connect(chooser.GetOutputPort("grasp.to_verify"), verification.GetInputPort("grasp.to_verify"))
    builder.Connect(verification.GetOutputPort("verification.signatures"),
                    refiner.GetInputPort("verification.signatures"))
    builder.Connect(refiner.GetOutputPort("grasp.refined"), verification.GetInputPort("grasp.refined"))
    builder.Connect(station.GetOutputPort("hand.state"), verification.GetInputPort("hand.state"))
    builder.Connect(station.GetOutputPort("hand.tactile_pressure"), verification.GetInputPort("hand.tactile_pressure"))
    builder.ExportOutput(chooser.GetOutputPort("grasp.to_verify"), "grasp.to_verify")
    for port in ("verification.signatures", "verification.status", "palm.request"):
        builder.ExportOutput(verification.GetOutputPort(port), port)
    builder.ExportOutput(refiner.GetOutputPort("grasp.refined"), "grasp.refined")
    return verification


def StartGrasp(pipeline, root_context) -> np.ndarray:
    """Simulation: sets the plant to the selected grasp's initial state and the hold load's
    direction to -z of O in W, in ``root_context`` (the pipeline's own, or that of a diagram
    holding it); returns the grasp q. Call before ``Simulator.Initialize``."""
    context = pipeline.GetMyMutableContextFromRoot(root_context)
    q = pipeline.GetOutputPort("grasp.q").Eval(context)
    X_OH, theta = grasp_to_rigid_transform(q)
    station = pipeline.GetSubsystemByName("station")
    SetGraspInitialState(station, pipeline.GetMutableSubsystemContext(station, context), X_OH, theta)
    pipeline.GetInputPort("hold.direction_W").FixValue(context, X_OH.inverse().rotation().matrix() @ HOLD_DIRECTION_O)
    return np.array(q)
