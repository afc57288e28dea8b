"""The grasp pipeline as one diagram: point cloud -> palm anchors -> candidate grasps -> ranking
-> (refiner slot: `GraspRefiner`) -> the selected grasp -> the hand closer -> the station.

``MakeGraspPipeline`` composes `AnchorField` (Where2Grasp), `GraspSampler` (palm-anchored or
unanchored diffusion), `GraspRanker` (the score the diffusion methods rank by), an optional
refiner, `GraspSelector` and the protocol's systems around a station, simulated or
(``hardware=True``) a hand over LCM. It ranks exactly as the ``palm-diffusion`` method does
(the same functions), so for the same seed the diagram and ``palmgrasp eval`` produce the
same grasps. Each learned system's output depends on its inputs only: the models run once
per cloud, however often the simulation evaluates what is downstream.

In simulation, ``StartGrasp`` puts the plant in the selected grasp's initial state (hand at
theta, object at X_WO = X_OH^-1) and points the hold load along -z of O; then simulate.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from diagrams.methods.diffusion import shipped_model
from diagrams.pipeline.anchor_field import AnchorField
from diagrams.pipeline.grasp_ranker import GraspRanker, GraspSelector
from diagrams.pipeline.grasp_sampler import GraspSampler
from diagrams.protocol.diagram import AddProtocol
from diagrams.protocol.precheck import PreCheck
from diagrams.station.config import StationConfig
from diagrams.station.station import MakeGraspStation, SetGraspInitialState
from hand_models import HandSpec, grasp_to_rigid_transform
from object_models import ObjectAsset

HOLD_DIRECTION_O = np.array([0.0, 0.0, -1.0])


def MakeGraspPipeline(config: StationConfig, hand: HandSpec, asset: ObjectAsset, *, meshcat=None,
                      hardware: bool = False, lcm=None, anchored: bool = True, num_candidates: int = 64,
                      num_grasps: int = 8, seed: int = 0, rank: int = 0, refiner: LeafSystem | None = None):
    """Builds the pipeline diagram.

    .. pydrake_system::

        name: GraspPipeline
        input_ports:
        - object.cloud
        - hold.direction_W (simulation only)
        output_ports:
        - object.anchor_scores (anchored only)
        - grasp.candidates
        - grasp.ranked
        - grasp.refined (with a refiner)
        - grasp.q
        - closer.status
        - grasp.outcome (simulation only)
        - every output of the station, under its name

    ``object.cloud`` is a Drake ``PointCloud`` with normals in the object frame O (e.g.
    ``make_point_cloud(asset.points_O, asset.normals_O)``, or a camera's). ``asset`` is the
    object model the ranker's geometry-only pre-check reads (and, in simulation, the
    station's object). ``num_candidates`` is the sampling budget, ``num_grasps`` how many
    ranked grasps come out, ``seed`` seeds the sampler's torch generator and ``rank`` picks
    the executed grasp. ``refiner`` fills the refiner slot: a system with input
    ``grasp.ranked`` (then every candidate, ranked), optionally ``object.cloud``, and output
    ``grasp.refined`` (``num_grasps`` `RankedGrasps`), e.g. `GraspRefiner`; without one the
    ranker's best ``num_grasps`` go to the selector as they are. Subsystems: ``station``, ``anchor_field``,
    ``sampler``, ``ranker``, ``refiner``, ``selector``, ``closer`` and, in simulation,
    ``hold_load`` and ``judge``.
    """
    builder = DiagramBuilder()
    station = builder.AddNamedSystem("station", MakeGraspStation(
        config, hand, None if hardware else asset, meshcat=meshcat, hardware=hardware, lcm=lcm))
    sampler = builder.AddNamedSystem("sampler", GraspSampler(shipped_model(anchored), hand, num_candidates, seed))
    ranked_count = num_candidates if refiner is not None else num_grasps  # a refiner sees every candidate
    ranker = builder.AddNamedSystem("ranker", GraspRanker(PreCheck.of_object(hand, asset, config), ranked_count))
    selector = builder.AddNamedSystem("selector", GraspSelector(rank, len(hand.joint_names)))
    builder.ExportInput(sampler.GetInputPort("object.cloud"), "object.cloud")
    if anchored:
        field = builder.AddNamedSystem("anchor_field", AnchorField())
        builder.ConnectInput("object.cloud", field.GetInputPort("object.cloud"))
        for port in (sampler.GetInputPort("object.anchor_scores"), ranker.GetInputPort("object.anchor_scores")):
            builder.Connect(field.GetOutputPort("object.anchor_scores"), port)
        builder.ExportOutput(field.GetOutputPort("object.anchor_scores"), "object.anchor_scores")
    builder.Connect(sampler.GetOutputPort("grasp.candidates"), ranker.GetInputPort("grasp.candidates"))
    ranked = ranker.GetOutputPort("grasp.ranked")
    if refiner is not None:
        builder.AddNamedSystem("refiner", refiner)
        builder.Connect(ranked, refiner.GetInputPort("grasp.ranked"))
        if refiner.HasInputPort("object.cloud"):
            builder.ConnectInput("object.cloud", refiner.GetInputPort("object.cloud"))
        ranked = refiner.GetOutputPort("grasp.refined")
        builder.ExportOutput(ranked, "grasp.refined")
    builder.Connect(ranked, selector.GetInputPort("grasp.ranked"))
    protocol = AddProtocol(builder, station, hand, config, asset.mass, verification=hardware)
    builder.Connect(selector.GetOutputPort("hand.preshape"), protocol.closer.GetInputPort("hand.preshape"))
    builder.ExportOutput(sampler.GetOutputPort("grasp.candidates"), "grasp.candidates")
    builder.ExportOutput(ranker.GetOutputPort("grasp.ranked"), "grasp.ranked")
    builder.ExportOutput(selector.GetOutputPort("grasp.q"), "grasp.q")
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
