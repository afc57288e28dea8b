"""Everything torch: point encoders, Where2Grasp, the palm-anchored diffusion, the tactile
encoder and refiner, the force-closure optimiser, losses, datasets and weights I/O.

Nothing lives here yet; the learned components arrive with their issues. It may import
``hand_models`` and ``object_models``, never ``diagrams``."""
