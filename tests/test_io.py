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


def _csv_rows_per_cell(table) -> str:
    """The CSV text as the writer made it before issue 24: csv.writer over per-cell format_cell."""
    import csv
    import io

    from decoupled_rrr.io.units import format_cell

    buf = io.StringIO(newline="")
    csv.writer(buf).writerows([format_cell(v) for v in row] for row in table.tolist())
    return buf.getvalue()


def test_csv_rows_are_the_per_cell_text_byte_for_byte():
    """The vectorised CSV text equals the per-cell ``format_cell`` one: random floats of every
    magnitude, whole numbers on both sides of 2**53, signed zeros, inf and nan."""
    import numpy as np

    from decoupled_rrr.formats.trajectory_csv import csv_rows

    rng = np.random.default_rng(24)
    edges = [0.0, -0.0, 1.0, -2.0, 2.0**53 - 1, -(2.0**53 - 1), 2.0**53, -(2.0**53), 1e16, 1e22, 0.5]
    edges += [1e-300, 5e-324, -1e-7, 123456.0, 1e15 + 0.5, float("inf"), -float("inf"), float("nan")]
    noise = rng.normal(size=200) * 10.0 ** rng.integers(-20, 20, 200)
    whole = np.round(rng.normal(0, 1e6, 100))
    table = np.concatenate([edges, noise, whole, rng.integers(0, 2, 5)]).reshape(-1, 6)
    assert csv_rows(table) == _csv_rows_per_cell(table)
    assert csv_rows(np.empty((0, 6))) == ""


def test_plan_csv_is_the_per_cell_text(tmp_path):
    """A plan folder's trajectory.csv (the paper's Case 2) is header + the per-cell text of its table."""
    import csv
    import io

    from decoupled_rrr.formats.plans import write_plan
    from decoupled_rrr.formats.trajectory_csv import torque_table
    from decoupled_rrr.planning import plan_paper

    plan = plan_paper()
    write_plan(plan, tmp_path / "P")
    cols, table = torque_table(plan.trajectory, plan.dynamics)
    head = io.StringIO(newline="")
    csv.writer(head).writerow(cols)
    text = (tmp_path / "P" / "trajectory.csv").read_bytes().decode("utf-8")
    assert text == head.getvalue() + _csv_rows_per_cell(table)
