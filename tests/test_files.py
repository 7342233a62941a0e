"""Outputs are written whole or not at all."""

from __future__ import annotations

import math
import os

import pytest

from neurosmc import files


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "metrics.json"
    files.write_json(target, {"a": 1})
    with pytest.raises(ValueError, match="JSON compliant"):  # NaN refused before anything is written
        files.write_json(target, {"a": math.nan})

    def broken(fd):  # the disk fails after the bytes went out, before the rename
        raise OSError("disk full")

    monkeypatch.setattr(os, "fsync", broken)
    with pytest.raises(OSError, match="disk full"):
        files.write_text(target, '{"a": 2}')
    assert target.read_text() == '{\n  "a": 1\n}\n'
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.json"]


def test_a_write_replaces_the_file_whole(tmp_path):
    target = tmp_path / "summary.md"
    files.write_text(target, "old")
    files.write_text(target, "new text")
    assert target.read_text() == "new text" and len(list(tmp_path.iterdir())) == 1
