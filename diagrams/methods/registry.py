"""The registry of grasp methods by name, for ``palmgrasp eval`` and ``palmgrasp dataset build``.

The built-in methods are listed here by module and class and imported when first asked for;
a method of one's own registers with ``@register_method("name")``. Neither the interface nor
the methods import this module's table of built-ins, so there is no import circle.
"""

from __future__ import annotations

import importlib
from typing import Callable

from diagrams.methods.interface import GraspMethod

# What the demo, `palmgrasp grasp` and the notebooks run unless told: the full pipeline (the best
# SR of Tables I/II); from a cloud alone, without an object model to verify against, the best
# method that plans from a cloud.
DEFAULT_METHOD = "tactile-refined"
DEFAULT_CLOUD_METHOD = "palm-diffusion"

BUILTIN_METHODS = {
    "heuristic": "diagrams.methods.heuristic:NormalStandoffHeuristic",
    "force-closure": "diagrams.methods.force_closure.method:ForceClosureMethod",
    "palm-diffusion": "diagrams.methods.diffusion:PalmDiffusionMethod",
    "diffusion-unanchored": "diagrams.methods.diffusion:UnanchoredDiffusionMethod",
    "tactile-refined": "diagrams.methods.refined:TactileRefined",
    "refined-no-tactile": "diagrams.methods.refined:RefinedWithoutTactile",
    "refined-mlp-encoder": "diagrams.methods.refined:RefinedWithMlpEncoder",
    "refined-unanchored": "diagrams.methods.refined:RefinedUnanchored",
    "force-closure-refined": "diagrams.methods.refined:RefinedForceClosure",
}

_REGISTERED: dict[str, Callable[[], GraspMethod]] = {}


def register_method(name: str):
    """Class decorator that makes a method of one's own available to ``make_method``."""
    def decorate(factory):
        if name in _REGISTERED or name in BUILTIN_METHODS:
            raise ValueError(f"grasp method '{name}' is registered twice")
        _REGISTERED[name] = factory
        factory.name = name
        return factory
    return decorate


def method_names() -> list[str]:
    return sorted([*BUILTIN_METHODS, *_REGISTERED])


def method_class(name: str) -> Callable[[], GraspMethod]:
    """The class (factory) of the method ``name``; an unknown name is a ValueError listing the known ones."""
    if name in _REGISTERED:
        return _REGISTERED[name]
    if name not in BUILTIN_METHODS:
        raise ValueError(f"grasp method '{name}': unknown (known: {', '.join(method_names())})")
    module, attribute = BUILTIN_METHODS[name].split(":")
    factory = getattr(importlib.import_module(module), attribute)
    factory.name = name
    return factory


def make_method(name: str) -> GraspMethod:
    """A new instance of the method ``name``."""
    return method_class(name)()
