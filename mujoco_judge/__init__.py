"""A second judge in MuJoCo: protocol v1's phases on stored grasps, with frozen, calibrated settings."""
