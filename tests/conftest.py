"""Session fixtures: a private asset cache, the hand, the default object and its runner."""

import os

import pytest


@pytest.fixture(scope="session", autouse=True)
def asset_cache(tmp_path_factory):
    """Every test session processes objects into its own cache, never the user's."""
    path = tmp_path_factory.mktemp("palmgrasp_cache")
    previous = os.environ.get("PALMGRASP_CACHE")
    os.environ["PALMGRASP_CACHE"] = str(path)
    yield path
    if previous is None:
        os.environ.pop("PALMGRASP_CACHE", None)
    else:
        os.environ["PALMGRASP_CACHE"] = previous
