"""Grasp methods: the interface (`interface`), the registry by name (`registry`), the built-in
methods (`heuristic`, `force_closure`, `diffusion`) and the geometry-only pre-check probe
(`precheck`)."""
