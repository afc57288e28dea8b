"""The whole-hand tactile skin: the force field every taxel reads (`field`) and one reading of
all taxels (`reading`). Plain torch and numpy, so training, the encoder and the Drake sensor
share one model of the skin."""

from learned.tactile.field import TactileConfig, pressure_from_poses, skin_pressure, tactile_from_poses, taxel_positions
from learned.tactile.reading import TactileReading

__all__ = ["TactileConfig", "TactileReading", "pressure_from_poses", "skin_pressure", "tactile_from_poses",
           "taxel_positions"]
