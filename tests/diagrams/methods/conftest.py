"""Fixtures of the method tests."""

import numpy as np
import pytest

from diagrams.station.cameras import capture_views
from diagrams.station.config import load_station_config
from diagrams.station.station import MakeGraspStation


@pytest.fixture(scope="session")
def can_seen_from_one_side(hand, can):
    """The can's cloud from one camera view along +x (and a little above), with the view."""
    config = load_station_config("diagrams/station/camera_station.yaml")
    station = MakeGraspStation(config, hand, can, tactile=False)
    direction = np.array([1.0, 0.0, 0.3]) / np.linalg.norm([1.0, 0.0, 0.3])
    return capture_views(station, station.CreateDefaultContext(), config.cameras, direction[None], 0.5, 0.25)
