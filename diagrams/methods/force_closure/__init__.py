"""A batched force-closure grasp optimiser (DexGraspNet / GraspQP family): analytic hand
geometry, contact candidates on the palmar surfaces, the energies and the annealed optimiser."""

from diagrams.methods.force_closure.config import ForceClosureConfig
from diagrams.methods.force_closure.contacts import ContactCandidates
from diagrams.methods.force_closure.energies import GraspEnergy
from diagrams.methods.force_closure.hand_geometry import HandGeometry
from diagrams.methods.force_closure.optimizer import ForceClosureResult, optimize_grasps

__all__ = ["ContactCandidates", "ForceClosureConfig", "ForceClosureResult", "GraspEnergy", "HandGeometry",
           "optimize_grasps"]
