import pytest

from diagrams.protocol.rollout import RolloutRunner


@pytest.fixture(scope="session")
def can_runner(hand, can):
    return RolloutRunner(hand, can)
