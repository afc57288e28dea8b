# Stress configuration "low-friction-heavy" (labelled v1-modified, never v1): both stresses,
# friction 0.5 and twice the density with the mass clamp at 1 kg. Every other value is
# protocol v1's (default_station.yaml).
contact:
  friction: 0.5
object_mass:
  density: 1000.0
  mass_min: 0.02
  mass_max: 1.0
