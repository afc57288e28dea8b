# Stress configuration "heavy" (labelled v1-modified, never v1): protocol v1 with twice the
# density (1000 kg/m^3, water) and the mass clamp raised to 1 kg, as a full bottle or a tool.
# Every other value is protocol v1's (default_station.yaml).
object_mass:
  density: 1000.0
  mass_min: 0.02
  mass_max: 1.0
