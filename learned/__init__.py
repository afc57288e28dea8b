"""Everything torch: point encoders (Point-MAE), Where2Grasp, its analytic target, losses,
augmentation and training. It may import ``hand_models`` and ``object_models``, never
``diagrams``."""
