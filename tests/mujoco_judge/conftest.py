import pytest


@pytest.fixture(scope="session")
def deep_power_grasp(grasp_at, can_on_palm):
    """The power grasp (tests/conftest.py) 6 cm toward the finger bases: it holds in MuJoCo
    with about 1.2 mm (and in Drake with 4.6 mm on the machine that chose it)."""
    return grasp_at([0.06, 0.0, can_on_palm + 0.007])
