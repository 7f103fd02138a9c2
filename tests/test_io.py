"""Atomic output: all or nothing, with ordinary file modes."""

from __future__ import annotations

import os
import stat

import pytest

from decoupled_rrr.io.atomic import atomic_dir, atomic_path, atomic_write_text


def _umask():
    m = os.umask(0)
    os.umask(m)
    return m


def test_atomic_file_has_ordinary_mode_and_no_leftovers(tmp_path):
    f = tmp_path / "a" / "out.txt"
    atomic_write_text(f, "hello")
    assert f.read_text() == "hello"
    assert stat.S_IMODE(f.stat().st_mode) == 0o666 & ~_umask()
    assert [p.name for p in f.parent.iterdir()] == ["out.txt"]


def test_failed_write_keeps_the_old_file(tmp_path):
    f = tmp_path / "out.txt"
    f.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_path(f) as tmp:
            tmp.write_text("half")
            raise RuntimeError("interrupted")
    assert f.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_atomic_dir_replaces_whole_or_not_at_all(tmp_path):
    d = tmp_path / "run"
    with atomic_dir(d) as tmp:
        (tmp / "x").write_text("1")
    assert (d / "x").read_text() == "1"
    assert stat.S_IMODE(d.stat().st_mode) == 0o777 & ~_umask()
    with pytest.raises(KeyboardInterrupt):
        with atomic_dir(d) as tmp:
            (tmp / "y").write_text("2")
            raise KeyboardInterrupt
    assert sorted(p.name for p in d.iterdir()) == ["x"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
