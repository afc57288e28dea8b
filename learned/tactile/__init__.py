"""The whole-hand tactile skin: the force field every taxel reads (`field`) and one reading of
all taxels (`reading`). Plain torch and numpy, so training, the encoder and the Drake sensor
share one model of the skin."""

from learned.tactile.field import TactileConfig, skin_pressure, tactile_from_poses
from learned.tactile.reading import TactileReading

__all__ = ["TactileConfig", "TactileReading", "skin_pressure", "tactile_from_poses"]
