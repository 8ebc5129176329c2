"""Outputs are written whole or not at all: ``atomic_write_text`` and ``atomic_dir`` (model/params.py)."""

from __future__ import annotations

import os

import pytest

from tire_enveloping.model.params import atomic_dir, atomic_write_text


def _mkdir_mode(tmp_path) -> int:
    probe = tmp_path / "probe"
    probe.mkdir()
    return probe.stat().st_mode & 0o777


def test_a_folder_appears_whole_with_the_mode_mkdir_would_give(tmp_path):
    out = tmp_path / "deep" / "set"
    with atomic_dir(out) as tmp:
        (tmp / "a.txt").write_text("a")
        assert not out.exists()  # nothing visible while it is written
    assert (out / "a.txt").read_text() == "a"
    assert out.stat().st_mode & 0o777 == _mkdir_mode(tmp_path)  # not mkdtemp's 0700
    assert [p.name for p in out.parent.iterdir()] == ["set"]  # no temporary sibling left


def test_a_failing_block_leaves_no_folder_and_no_temporary(tmp_path):
    out = tmp_path / "set"
    with pytest.raises(KeyboardInterrupt):
        with atomic_dir(out) as tmp:
            (tmp / "half.txt").write_text("x")
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_a_text_file_is_replaced_whole(tmp_path):
    path = tmp_path / "t.yaml"
    atomic_write_text(path, "old\n")
    atomic_write_text(path, "new\n")
    assert path.read_text() == "new\n"
    assert [p.name for p in tmp_path.iterdir()] == ["t.yaml"]
    assert path.stat().st_mode & 0o777 == 0o666 & ~_umask()


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m
