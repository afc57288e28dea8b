"""Shared fixtures: the packaged HandSpec and its URDF in a Drake plant (palm welded to world)."""

import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from hand_models import HandSpec


@pytest.fixture(scope="session")
def spec() -> HandSpec:
    return HandSpec.load()


@pytest.fixture(scope="session")
def welded_plant(spec) -> MultibodyPlant:
    plant = MultibodyPlant(time_step=0.002)
    (model,) = Parser(plant).AddModels(str(spec.model_path))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(spec.palm_link, model))
    plant.Finalize()
    return plant
