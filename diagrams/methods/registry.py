"""The registry of grasp methods by name, for ``palmgrasp eval`` and ``palmgrasp dataset build``,
and what each is and needs (`method_info`, for ``palmgrasp list methods``).

The built-in methods are listed here by module and class and imported when first asked for;
a method of one's own registers with ``@register_method("name")``. Neither the interface nor
the methods import this module's table of built-ins, so there is no import circle.
"""

from __future__ import annotations

import dataclasses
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
    "tactile-refined-k1": "diagrams.methods.budgeted:TactileRefinedK1",
    "tactile-refined-k2": "diagrams.methods.budgeted:TactileRefinedK2",
    "tactile-refined-k4": "diagrams.methods.budgeted:TactileRefinedK4",
    "tactile-refined-k8": "diagrams.methods.budgeted:TactileRefinedK8",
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


@dataclasses.dataclass(frozen=True)
class MethodInfo:
    """A method as ``palmgrasp list methods`` shows it: its class's one-line ``description``,
    ``from_cloud`` (it proposes from a point cloud alone) and ``tactile`` (it reads the settled
    tactile signatures of its candidates: a refiner with a tactile encoder)."""

    name: str
    description: str
    from_cloud: bool
    tactile: bool

    @property
    def needs_model(self) -> bool:
        """It needs the object's model at inference (a verifier or its geometry), not a cloud alone."""
        return not self.from_cloud


def method_info(name: str) -> MethodInfo:
    """What the method ``name`` is and needs, read from its class and saved configs: no model is loaded."""
    factory = method_class(name)
    description = getattr(factory, "description", "") or "(a method of one's own, without a description)"
    return MethodInfo(name, description, factory.from_cloud, _reads_tactile(factory))


def _reads_tactile(factory) -> bool:
    """Whether ``factory`` is a tactile refiner whose saved config names a tactile encoder."""
    from diagrams.methods.refined import TactileRefinedMethod  # imported here: refined imports this module
    from learned.pretrained import read_model_config
    from learned.refiner.model import TactileRefiner
    if not (isinstance(factory, type) and issubclass(factory, TactileRefinedMethod)):
        return False
    config, _ = read_model_config(factory.weights, TactileRefiner.model_name, TactileRefiner.config_class)
    return config.tactile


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
