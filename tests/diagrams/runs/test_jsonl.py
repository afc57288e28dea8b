import json

import pytest

from diagrams.runs.jsonl import append_jsonl, read_jsonl, write_json


def test_appended_records_read_back_in_order(tmp_path):
    path = tmp_path / "log.jsonl"
    assert read_jsonl(path) == []
    append_jsonl(path, [{"a": 1}, {"a": 2}])
    append_jsonl(path, [{"a": 3, "b": None}])
    assert read_jsonl(path) == [{"a": 1}, {"a": 2}, {"a": 3, "b": None}]


def test_corrupt_middle_line_is_an_error_naming_file_and_line_and_nothing_is_truncated(tmp_path):
    path = tmp_path / "grasps.jsonl"
    path.write_text('{"a": 1}\n{"a": 2\n{"a": 3}\n')
    before = path.read_bytes()
    with pytest.raises(ValueError, match=r"grasps.jsonl' line 2: not valid JSON"):
        read_jsonl(path)
    assert path.read_bytes() == before
    append_jsonl(path, [{"a": 4}])  # an append does not hide it either
    with pytest.raises(ValueError, match="line 2"):
        read_jsonl(path)


def test_torn_last_line_is_dropped_and_removed_by_the_next_append(tmp_path):
    path = tmp_path / "grasps.jsonl"
    path.write_text('{"a": 1}\n{"a": 2, "q": [0.1, 0.')
    before = path.read_bytes()
    assert read_jsonl(path) == [{"a": 1}]
    assert path.read_bytes() == before  # reading changes nothing
    append_jsonl(path, [{"a": 3}])
    assert path.read_text() == '{"a": 1}\n{"a": 3}\n'


def test_whole_last_line_without_newline_is_kept_and_the_append_starts_a_new_line(tmp_path):
    path = tmp_path / "grasps.jsonl"
    path.write_text('{"a": 1}\n{"a": 2}')
    assert read_jsonl(path) == [{"a": 1}, {"a": 2}]
    append_jsonl(path, [{"a": 3}])
    assert read_jsonl(path) == [{"a": 1}, {"a": 2}, {"a": 3}]
    assert path.read_text() == '{"a": 1}\n{"a": 2}\n{"a": 3}\n'


def test_a_line_that_is_not_an_object_or_holds_nan_is_an_error(tmp_path):
    path = tmp_path / "log.jsonl"
    path.write_text('{"a": 1}\n[1, 2]\n')
    with pytest.raises(ValueError, match="line 2: a list, not a JSON object"):
        read_jsonl(path)
    path.write_text('{"a": NaN}\n')
    with pytest.raises(ValueError, match="line 1: not valid JSON .*NaN"):
        read_jsonl(path)


def test_non_finite_numbers_are_refused_naming_the_file_and_the_key(tmp_path):
    path = tmp_path / "log.jsonl"
    append_jsonl(path, [{"a": 1}])
    with pytest.raises(ValueError, match=r"log.jsonl': disturbance.2 is not a finite number"):
        append_jsonl(path, [{"a": 2}, {"disturbance": [0.0, 1.0, float("inf")]}])
    assert read_jsonl(path) == [{"a": 1}]  # nothing of the refused batch was written
    with pytest.raises(ValueError, match=r"summary.json': sr is not a finite number"):
        write_json(tmp_path / "summary.json", {"sr": float("nan")})
    assert not list(tmp_path.glob("*summary.json*"))


def test_write_json_replaces_the_file_whole(tmp_path):
    path = tmp_path / "run.json"
    write_json(path, {"seed": 0, "ids": ["a", "b"]})
    write_json(path, {"seed": 1})
    assert json.loads(path.read_text()) == {"seed": 1} and path.read_text().endswith("}\n")
    assert [p.name for p in tmp_path.iterdir()] == ["run.json"]
