from pathlib import Path

import pytest

BENCHMARKS = sorted((Path(__file__).parents[1] / "benchmarks").glob("*.py"))


@pytest.mark.parametrize("script", BENCHMARKS, ids=lambda path: path.name)
def test_every_benchmark_script_imports_and_has_a_main(script, load_benchmark):
    """Benchmarks run by hand, rarely: their imports and syntax are checked here."""
    module = load_benchmark(script.name)
    assert callable(getattr(module, "main", None)), f"{script.name} has no main()"
    assert module.__doc__, f"{script.name} has no docstring saying what it prints"
