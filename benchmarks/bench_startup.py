"""Start-up: the command line and the first compiled call, each in a fresh process (issue 13).

Baseline in the same run: ``python -c "import numpy"``, started in turn with each command (A B A
B ...), the ratio taken pair by pair and its median reported, so that a drift of the machine's
speed moves both. Targets (issue 13): ``decoupled-rrr --help`` <= 0.25 s and ``decoupled-rrr plan
--output DIR`` <= 0.5 s wall. Also measured: ``import decoupled_rrr``, and what the first call of
the compiled kernel costs in a fresh process (numba's import and the load of its on-disk cache),
with the cache warm and, once, cold (a fresh ``NUMBA_CACHE_DIR``: numba compiles every kernel).
"""

from __future__ import annotations

import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

EXE = shutil.which("decoupled-rrr", path=str(Path(sys.executable).parent)) or "decoupled-rrr"
RUNS = 7

FIRST_CALL = """
import numpy as np
from decoupled_rrr import PAPER_DESIGN
from decoupled_rrr.dynamics.kernel import evaluate, prepared
x = np.array([[-0.1, 0.45, 1.0]] * 10)
evaluate(prepared(PAPER_DESIGN)[1], x, 0 * x, 0 * x, backend={backend!r})
"""


def _wall(cmd, env=None) -> float:
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, env=env)
    dt = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"{cmd} failed: {p.stderr.decode()[-500:]}")
    return dt


def _paired(cmd, base, runs: int = RUNS, env=None) -> dict:
    """Median wall time (s) of ``cmd`` and of ``base`` started in turn, and the median ratio."""
    _wall(cmd, env), _wall(base)  # warm the file cache
    a, b = [], []
    for _ in range(runs):
        a.append(_wall(cmd, env))
        b.append(_wall(base))
    return {
        "seconds_median": statistics.median(a),
        "seconds_min": min(a),
        "seconds_max": max(a),
        "baseline_seconds_median": statistics.median(b),
        "ratio_to_baseline_median": statistics.median(x / y for x, y in zip(a, b, strict=True)),
    }


def run() -> dict:
    base = [sys.executable, "-c", "import numpy"]
    env = {k: v for k, v in os.environ.items() if k != "DECOUPLED_RRR_NO_JIT"}
    with tempfile.TemporaryDirectory() as tmp:
        out = {
            "baseline": "python -c 'import numpy' in a fresh process, in turn with each command",
            "help": _paired([EXE, "--help"], base),
            "plan": _paired([EXE, "plan", "--output", str(Path(tmp) / "P")], base),
            "import_decoupled_rrr": _paired([sys.executable, "-c", "import decoupled_rrr"], base),
            "first_call_numpy": _paired(
                [sys.executable, "-c", FIRST_CALL.format(backend="numpy")], base, env=env
            ),
            "first_call_compiled_warm_cache": _paired(
                [sys.executable, "-c", FIRST_CALL.format(backend="compiled")], base, env=env
            ),
        }
        cold = dict(env, NUMBA_CACHE_DIR=str(Path(tmp) / "numba-cache"))
        out["first_call_compiled_cold_cache_seconds"] = _wall(
            [sys.executable, "-c", FIRST_CALL.format(backend="compiled")], cold
        )
    out["numba_load_seconds"] = (
        out["first_call_compiled_warm_cache"]["seconds_median"] - out["first_call_numpy"]["seconds_median"]
    )
    out["targets"] = {"help_seconds": 0.25, "plan_seconds": 0.5}
    out["met"] = {"help": out["help"]["seconds_median"] <= 0.25, "plan": out["plan"]["seconds_median"] <= 0.5}
    return out


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=2))
