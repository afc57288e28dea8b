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
     "--weights: a candidate is tried on --split selection only"),
    (["--weights", "learned/weights/palm_diffusion", "--split", "selection", "--method", "heuristic"],
     "--weights: heuristic is not a diffusion method"),
    (["--contact-weight", "0.2", "--split", "report"],
     "--contact-weight: a candidate is tried on --split selection only"),
    (["--contact-weight", "0", "--method", "heuristic"],
     "--contact-weight: heuristic is not a diffusion method"),
    (["--completion-allowance", "0.006", "--split", "unseen"],
     "--completion-allowance: a candidate is tried on --split selection only"),
    (["--no-completion", "--method", "heuristic"],
     "--no-completion: heuristic is not a diffusion method or one that proposes with it"),
    (["--no-completion", "--completion-allowance", "0.004"],
     "--no-completion: not with --completion-allowance"),
    (["--seen-cloud", "--method", "force-closure"],
     "--seen-cloud: force-closure is not a diffusion method or one that proposes with it"),
])
def test_candidates_are_tried_on_the_selection_holdout_only(argv, words, load_benchmark, monkeypatch, capsys):
    _refused("partial_view_sr.py", argv, words, load_benchmark, monkeypatch, capsys)


def test_the_deployable_paths_contact_weight_is_a_candidate_tried_on_the_selection_holdout_only(
        load_benchmark, monkeypatch, capsys):
    _refused("verify_budget_sr.py", ["--contact-weight", "0.01", "--split", "unseen"],
             "--contact-weight: a candidate is tried on --split selection only", load_benchmark, monkeypatch, capsys)


def _refused(script: str, argv: list[str], words: str, load_benchmark, monkeypatch, capsys) -> None:
    module = load_benchmark(script)
    monkeypatch.setattr("sys.argv", [script, *argv])
    with pytest.raises(SystemExit) as exit_:
        module.main()
    assert exit_.value.code == 2 and words in capsys.readouterr().err


def test_a_perfect_actor_can_only_make_the_verified_grasps_hold(load_benchmark):
    """At k = 1 of G = 4 only the proxy's first grasp is verified: a perfect actor makes it hold
    and leaves the proxy's next three as they are, whatever else fails among the four."""
    module = load_benchmark("verify_budget_sr.py")

    def records(holds: dict[str, list[bool]]) -> list[dict]:
        return [{"object_id": object_id, "grasp_index": i, "success": success}
                for object_id, ranks in holds.items() for i, success in enumerate(ranks)]

    proxy = records({"a": [False, True, True, False], "b": [True, True, True, True], "c": [True, False, False, True]})
    off = records({"a": [True, True, False, False], "b": [True, True, True, True], "c": [False, True, False, False]})
    # a: 1 + 2 - 2; b: 1 + 3 - 4; c: 1 + 1 - 1 (two failures among c's four, but one verified grasp)
    assert module._ceiling(proxy, off, 1, 4) == ("at most +16.7 points over G (2 grasps on 3 objects), "
                                                 "the executed grasp +33.3")
    # k >= G: every grasp may be a verified one, so all of them could hold
    assert module._ceiling(proxy, off, 64, 4).startswith("at most +41.7 points over G (5 grasps")
