"""elgen.files: JSON-safe values, atomic file writes, folders swapped into place."""
from __future__ import annotations

import json
import math

import numpy as np

from elgen.files import atomic_write_text, jsonable, replace_dir


def test_jsonable():
    obj = {1: np.array([1.5, np.inf]), "n": np.int64(3), "b": np.bool_(True), "t": (np.float32(0.5), math.nan)}
    out = jsonable(obj)
    assert out == {"1": [1.5, "inf"], "n": 3, "b": True, "t": [0.5, "nan"]}
    json.dumps(out, allow_nan=False)


def test_atomic_write_text_replaces_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "a.json"
    path.write_text("old")
    atomic_write_text(path, "new")
    assert path.read_text() == "new" and [p.name for p in tmp_path.iterdir()] == ["a.json"]


def test_replace_dir_swaps_a_finished_folder_into_place(tmp_path):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "report.md").write_text("old")
    new = tmp_path / ".rep.tmp-x"
    new.mkdir()
    (new / "report.md").write_text("new")
    replace_dir(new, out)
    assert (out / "report.md").read_text() == "new" and not new.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]
    fresh = tmp_path / ".other"
    fresh.mkdir()
    replace_dir(fresh, tmp_path / "first")          # no folder there yet
    assert (tmp_path / "first").is_dir() and not fresh.exists()
