import pytest

from object_models import ObjectLibrary


@pytest.fixture
def library(tmp_path, monkeypatch) -> ObjectLibrary:
    """The default library with its cache in a fresh temporary folder."""
    monkeypatch.setenv("PALMGRASP_CACHE", str(tmp_path / "cache"))
    return ObjectLibrary.default()
