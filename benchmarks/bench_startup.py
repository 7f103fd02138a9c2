"""Start-up: the command line and the first calls of the kernels, each in a fresh process (issues 13, 24).

Baseline in the same run: ``python -c "import numpy"``, started in turn with each command (A B A
B ...), the ratio taken pair by pair and its median reported, so that a drift of the machine's
speed moves both. Targets: ``decoupled-rrr --help`` <= 0.25 s (issue 13) and ``decoupled-rrr plan
--output DIR`` <= 0.25 s wall (issue 24; :data:`PLAN_RUNS` runs, median and min). Also measured:
``import decoupled_rrr``; the first call of the kernels in a fresh process, C (the default: the
extension loads like any module, no JIT) and numpy; and, timed inside a fresh process, the first
and the second call of ``torques`` on 1e5 samples with no backend argument (issue 24: the first
within 30 ms).

What is measured is an installed package: its modules' bytecode compiled, as ``pip install``
compiles it. An editable install or a source tree run with ``PYTHONDONTWRITEBYTECODE=1`` has none
(each run compiles every module again: about 30% more for ``plan``), so the package's missing
``.pyc`` are written first (``compileall``, as pip does) and ``bytecode`` says how many were. The
plan's whole command is split in ``plan_phases`` (CPU time inside one fresh process): the
interpreter and numpy, the package's imports, ``plan_motion``, ``write_plan``, the rest of the
command and the exit. On a loaded machine wall times stretch while CPU times barely do: a plan's
CPU time is what it takes on a quiet one (it runs on one thread).
"""

from __future__ import annotations

import compileall
import importlib.util
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

EXE = shutil.which("decoupled-rrr", path=str(Path(sys.executable).parent)) or "decoupled-rrr"
RUNS = 7
PLAN_RUNS = 20
"""Runs of ``decoupled-rrr plan`` (each in turn with the baseline)."""

FIRST_CALL = """
import numpy as np
from decoupled_rrr import PAPER_DESIGN
from decoupled_rrr.dynamics.kernel import evaluate, prepared
x = np.array([[-0.1, 0.45, 1.0]] * 10)
evaluate(prepared(PAPER_DESIGN)[1], x, 0 * x, 0 * x, backend={backend!r})
"""

FIRST_TORQUES = """
import json, time
import numpy as np
from decoupled_rrr import PAPER_DESIGN, torques
rng = np.random.default_rng(5)
n = 100_000
x = np.column_stack([rng.uniform(-0.15, -0.05, n), rng.uniform(0.4, 0.5, n), rng.uniform(0.5, 1.2, n)])
xd, xdd = rng.normal(0, 0.3, (n, 3)), rng.normal(0, 2.0, (n, 3))
c0, t0 = time.process_time(), time.perf_counter(); torques(PAPER_DESIGN, x, xd, xdd)
c1, t1 = time.process_time(), time.perf_counter(); torques(PAPER_DESIGN, x, xd, xdd)
c2, t2 = time.process_time(), time.perf_counter()
print(json.dumps([t1 - t0, t2 - t1, c1 - c0, c2 - c1]))
"""
FIRST_TORQUES_TARGET_SECONDS = 0.030
PLAN_TARGET_SECONDS = 0.25

PLAN_PHASES = """
import atexit, json, sys, time
clock = time.process_time  # CPU time of this process since it started
import numpy
t = {"interpreter_and_numpy": clock()}
import decoupled_rrr.cli.plan, decoupled_rrr.formats.plans, decoupled_rrr.planning
from decoupled_rrr.planning import spec, poles
t["package_imports"] = clock() - t["interpreter_and_numpy"]
def timed(module, name):
    f = getattr(module, name)
    def wrapper(*a, **k):
        c = clock(); r = f(*a, **k); t[name] = clock() - c
        return r
    setattr(module, name, wrapper)
timed(decoupled_rrr.planning, "plan_motion")  # cli.plan's run() reads both when it runs
timed(decoupled_rrr.formats.plans, "write_plan")
atexit.register(lambda: print(json.dumps({**t, "at_exit": clock()}), file=sys.stderr))
sys.argv = ["decoupled-rrr", "plan", "--output", sys.argv[1]]
from decoupled_rrr.cli import main
c = clock(); code = main(); t["command"] = clock() - c  # as the program (argv None), as the console script
sys.exit(code)
"""
"""``decoupled-rrr plan --output DIR`` run as the console script runs it, with CPU clocks around the
package's imports, ``plan_motion`` and ``write_plan``; the process's own CPU time at its last exit
handler is printed, the parent's count of the child's CPU time (``getrusage``) adds the exit."""


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _wall(cmd, env=None) -> float:
    return _wall_cpu(cmd, env)[0]


def _wall_cpu(cmd, env=None) -> tuple[float, float]:
    """Wall and CPU time (user + system) of ``cmd`` run to its end (s)."""
    c0, t0 = _children_cpu(), time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, env=env)
    dt, cpu = time.perf_counter() - t0, _children_cpu() - c0
    if p.returncode != 0:
        raise RuntimeError(f"{cmd} failed: {p.stderr.decode()[-500:]}")
    return dt, cpu


def _paired(cmd, base, runs: int = RUNS, env=None) -> dict:
    """Median wall time (s) of ``cmd`` and of ``base`` started in turn, and the median ratio; the
    median CPU time of each too."""
    _wall(cmd, env), _wall(base)  # warm the file cache
    a, b, ca, cb = [], [], [], []
    for _ in range(runs):
        for times, cpus, c in ((a, ca, cmd), (b, cb, base)):
            w, cpu = _wall_cpu(c, env if c is cmd else None)
            times.append(w)
            cpus.append(cpu)
    return {
        "seconds_median": statistics.median(a),
        "cpu_seconds_median": statistics.median(ca),
        "baseline_cpu_seconds_median": statistics.median(cb),
        "seconds_min": min(a),
        "seconds_max": max(a),
        "baseline_seconds_median": statistics.median(b),
        "ratio_to_baseline_median": statistics.median(x / y for x, y in zip(a, b, strict=True)),
    }


def _first_torques(runs: int = RUNS) -> dict:
    """The first and second ``torques`` call on 1e5 samples, timed inside fresh processes (s)."""
    first, second, cpu1, cpu2 = [], [], [], []
    for _ in range(runs):
        p = subprocess.run([sys.executable, "-c", FIRST_TORQUES], capture_output=True, text=True, check=True)
        a, b, c, d = json.loads(p.stdout.strip().splitlines()[-1])
        first.append(a)
        second.append(b)
        cpu1.append(c)
        cpu2.append(d)
    return {
        "seconds_median": statistics.median(first),
        "cpu_seconds_median": statistics.median(cpu1),
        "second_call_cpu_seconds_median": statistics.median(cpu2),
        "seconds_min": min(first),
        "second_call_seconds_median": statistics.median(second),
        "target_seconds": FIRST_TORQUES_TARGET_SECONDS,
        "meets_target": statistics.median(first) <= FIRST_TORQUES_TARGET_SECONDS,
    }


def _stale_bytecode(package: Path) -> list[Path]:
    """The package's modules without an up-to-date ``.pyc`` (the one the import system would read)."""
    stale = []
    for src in sorted(package.rglob("*.py")):
        pyc = Path(importlib.util.cache_from_source(str(src)))
        try:
            head = pyc.read_bytes()[:16]
        except OSError:
            stale.append(src)
            continue
        st = src.stat()
        ok = head[:4] == importlib.util.MAGIC_NUMBER and int.from_bytes(head[4:8], "little") == 0
        ok = ok and int.from_bytes(head[8:12], "little") == int(st.st_mtime) & 0xFFFFFFFF
        if not (ok and int.from_bytes(head[12:16], "little") == st.st_size & 0xFFFFFFFF):
            stale.append(src)
    return stale


def _installed_bytecode() -> dict:
    """Compile the package's missing bytecode (as ``pip install`` does), saying how much was."""
    spec = importlib.util.find_spec("decoupled_rrr")
    assert spec is not None and spec.origin is not None
    package = Path(spec.origin).parent
    modules, stale = len(list(package.rglob("*.py"))), _stale_bytecode(package)
    if stale:
        compileall.compile_dir(package, quiet=1)
    return {
        "package": str(package),
        "modules": modules,
        "without_bytecode_before": len(stale),
        "compiled_by_benchmark": bool(stale),
        "without_bytecode_after": len(_stale_bytecode(package)),
        "PYTHONDONTWRITEBYTECODE": os.environ.get("PYTHONDONTWRITEBYTECODE", ""),
    }


def _plan_phases(out_dir: Path, runs: int = RUNS) -> dict:
    """Median CPU seconds of each phase of ``decoupled-rrr plan`` (:data:`PLAN_PHASES`), fresh processes."""
    rows = []
    for _ in range(runs):
        c0 = _children_cpu()
        p = subprocess.run([sys.executable, "-c", PLAN_PHASES, str(out_dir)], capture_output=True, text=True)
        total = _children_cpu() - c0
        if p.returncode != 0:
            raise RuntimeError(f"plan phases failed: {p.stderr[-500:]}")
        t = json.loads(p.stderr.strip().splitlines()[-1])
        t["command_other"] = t["command"] - t["plan_motion"] - t["write_plan"]  # parsing, printing, imports
        t["exit"], t["total"] = total - t["at_exit"], total
        rows.append(t)
    keys = ("interpreter_and_numpy", "package_imports", "plan_motion", "write_plan", "command_other", "exit")
    out = {k: statistics.median(r[k] for r in rows) for k in (*keys, "total")}
    out["note"] = "CPU seconds, medians of fresh processes; command_other: parsing, printing, the rest"
    return out


def run() -> dict:
    base = [sys.executable, "-c", "import numpy"]
    env = {k: v for k, v in os.environ.items() if k != "DECOUPLED_RRR_NO_C"}
    bytecode = _installed_bytecode()
    with tempfile.TemporaryDirectory() as tmp:
        out = {
            "baseline": "python -c 'import numpy' in a fresh process, in turn with each command",
            "bytecode": bytecode,
            "help": _paired([EXE, "--help"], base),
            "plan": _paired([EXE, "plan", "--output", str(Path(tmp) / "P")], base, runs=PLAN_RUNS),
            "plan_phases": _plan_phases(Path(tmp) / "Q"),
            "import_decoupled_rrr": _paired([sys.executable, "-c", "import decoupled_rrr"], base),
            "first_call_numpy": _paired(
                [sys.executable, "-c", FIRST_CALL.format(backend="numpy")], base, env=env
            ),
            "first_call_compiled": _paired(
                [sys.executable, "-c", FIRST_CALL.format(backend="compiled")], base, env=env
            ),
            "first_torques_1e5_samples": _first_torques(),
        }
    out["targets"] = {"help_seconds": 0.25, "plan_seconds": PLAN_TARGET_SECONDS}
    out["met"] = {
        "help": out["help"]["seconds_median"] <= 0.25,
        "plan": out["plan"]["seconds_median"] <= PLAN_TARGET_SECONDS,
        "plan_cpu": out["plan"]["cpu_seconds_median"] <= PLAN_TARGET_SECONDS,
        "first_torques_1e5_samples": out["first_torques_1e5_samples"]["meets_target"],
    }
    return out


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
