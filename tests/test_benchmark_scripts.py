from pathlib import Path

import pytest

BENCHMARKS = sorted((Path(__file__).parents[1] / "benchmarks").glob("*.py"))


@pytest.mark.parametrize("script", BENCHMARKS, ids=lambda path: path.name)
def test_every_benchmark_script_imports_and_has_a_main(script, load_benchmark):
    """Benchmarks run by hand, rarely: their imports and syntax are checked here."""
    module = load_benchmark(script.name)
    assert callable(getattr(module, "main", None)), f"{script.name} has no main()"
    assert module.__doc__, f"{script.name} has no docstring saying what it prints"


@pytest.mark.parametrize("argv, words", [
    (["--weights", "learned/weights/palm_diffusion"],
     "--weights: candidate weights are tried on --split selection only"),
    (["--weights", "learned/weights/palm_diffusion", "--split", "selection", "--method", "heuristic"],
     "--weights: heuristic is not a diffusion method"),
])
def test_candidate_weights_are_tried_on_the_selection_holdout_only(argv, words, load_benchmark, monkeypatch, capsys):
    module = load_benchmark("partial_view_sr.py")
    monkeypatch.setattr("sys.argv", ["partial_view_sr.py", *argv])
    with pytest.raises(SystemExit) as exit_:
        module.main()
    assert exit_.value.code == 2 and words in capsys.readouterr().err
