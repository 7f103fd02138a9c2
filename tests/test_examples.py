"""The shipped examples run and say what they should."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def test_api_tour_runs_and_its_numbers_hold(tmp_path):
    p = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "api_tour.py"), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr
    assert "orientation singularities (deg): [128.5275 356.5486]" in p.stdout
    assert "torques finite at the singular instants: True" in p.stdout
    assert (tmp_path / "api_tour.png").stat().st_size > 10_000
    # the moving-C plan it prints: four crossings, each meeting the condition
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import api_tour

        moving = api_tour.main()["moving"]
    finally:
        sys.path.pop(0)
    assert len(moving.singular_times) == 4 and moving.max_condition_residual < 1e-10
    assert np.all(np.isfinite(moving.dynamics.tau)) and np.all(moving.trajectory.xd[:, 2] <= 1e-9)
