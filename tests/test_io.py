import pytest

from quietsky.io import atomic_write_csv, atomic_write_json, atomic_write_text


def test_atomic_write_replaces_whole_file(tmp_path):
    p = tmp_path / "a" / "f.txt"
    atomic_write_text(p, "one")
    atomic_write_text(p, "two")
    assert p.read_text() == "two"
    assert [q.name for q in p.parent.iterdir()] == ["f.txt"]


def test_failed_write_leaves_old_file_and_no_temp(tmp_path):
    p = tmp_path / "f.json"
    atomic_write_json(p, {"a": 1})
    with pytest.raises(TypeError):
        atomic_write_json(p, {"a": object()})
    assert p.read_text().strip().startswith("{")
    assert [q.name for q in tmp_path.iterdir()] == ["f.json"]


def test_csv_floats_round_trip(tmp_path):
    p = tmp_path / "x.csv"
    atomic_write_csv(p, [{"a": 0.1 + 0.2, "b": "x"}], ["a", "b"])
    assert p.read_text().splitlines()[1] == "0.30000000000000004,x"


def test_json_is_strict_and_non_finite_numbers_round_trip(tmp_path):
    import json
    import math

    import numpy as np

    from quietsky.io import read_number

    p = tmp_path / "s.json"
    atomic_write_json(
        p, {"mean": float("nan"), "min": np.float32("inf"), "v": np.array([1.0, -np.inf])}
    )
    text = p.read_text()

    def refuse(c):
        raise ValueError(f"bare {c} in JSON")

    data = json.loads(text, parse_constant=refuse)  # what strict parsers (JS, jq) accept
    assert data == {"mean": "NaN", "min": "Infinity", "v": [1.0, "-Infinity"]}
    assert math.isnan(read_number(data["mean"])) and read_number(data["min"]) == math.inf
    assert read_number(data["v"][1]) == -math.inf and read_number("a word") == "a word"


def test_file_sha256(tmp_path):
    import hashlib

    from quietsky.io import file_sha256

    p = tmp_path / "b"
    p.write_bytes(b"quietsky" * 1000)
    assert file_sha256(p) == hashlib.sha256(b"quietsky" * 1000).hexdigest()
