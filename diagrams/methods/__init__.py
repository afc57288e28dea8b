"""Grasp methods: the interface (`interface`), the registry by name (`registry`), the built-in
methods (`heuristic`, `force_closure`, `diffusion`) and the pre-check penetration a method may
read (`precheck`, over `diagrams.protocol.precheck`)."""
