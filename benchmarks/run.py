"""Run every benchmark (benchmarks/bench_*.py) and gather their JSON results.

Usage: ``python benchmarks/run.py [NAME ...]`` (or ``make bench``). Each ``bench_NAME.py`` provides
``run() -> dict`` that measures itself against a baseline in the same run and returns the results;
they are printed and written to ``benchmarks/results/NAME.json``.
"""

from __future__ import annotations

import importlib.util
import json
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # the benchmarks share benchmarks/timing.py


def main(names=None) -> int:
    out_dir = HERE / "results"
    out_dir.mkdir(exist_ok=True)
    files = sorted(HERE.glob("bench_*.py"))
    if names:
        files = [f for f in files if f.stem.removeprefix("bench_") in names]
    for f in files:
        spec = importlib.util.spec_from_file_location(f.stem, f)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        t0 = time.perf_counter()
        load = os.getloadavg()[0]
        res = mod.run()
        res["wall_seconds"] = time.perf_counter() - t0
        res["machine"] = {
            "cpu_count": os.cpu_count(),
            "load_average_1min_before_after": [load, os.getloadavg()[0]],
        }
        name = f.stem.removeprefix("bench_")
        (out_dir / f"{name}.json").write_text(json.dumps(res, indent=2) + "\n")
        print(f"== {name} ==")
        print(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
