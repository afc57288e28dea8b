"""A batched force-closure grasp optimiser (DexGraspNet / GraspQP family): analytic hand
geometry, contact candidates on the palmar surfaces, the energies and the annealed optimiser."""

from learned.force_closure.config import ForceClosureConfig
from learned.force_closure.contacts import ContactCandidates
from learned.force_closure.energies import GraspEnergy
from learned.force_closure.hand_geometry import HandGeometry
from learned.force_closure.optimizer import ForceClosureResult, optimize_grasps

__all__ = ["ContactCandidates", "ForceClosureConfig", "ForceClosureResult", "GraspEnergy", "HandGeometry",
           "optimize_grasps"]
