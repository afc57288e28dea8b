# Stress configuration "low-friction" (labelled v1-modified, never v1): protocol v1 with a
# hand-object friction of 0.5, as on a smooth or slightly damp household object. Every other
# value is protocol v1's (default_station.yaml).
contact:
  friction: 0.5
