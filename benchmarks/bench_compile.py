"""Benchmark: first-use compile time of ``pigtwin estimate`` on a 1 h log (issue 12).

Writes a one-hour synthetic schema log folder (the analytic example trajectory of
``bench_estimator``: 200 Hz IMU, 100 Hz odometer and pendulums, meta.json with the launch), then
runs ``python -m scenarios.cli estimate LOGS --out DIR`` in fresh processes:

- ``cold``: with an empty numba cache (``NUMBA_CACHE_DIR`` = a new empty folder) and an empty
  pigtwin kernel cache (``PIGTWIN_CACHE``), i.e. a fresh install: every kernel the run uses is
  compiled;
- ``warm``: the same command again with that cache filled.

``compile ~= cold - warm`` (the rest of a run is the same work). A tree that has
``estimator/precompile.py`` (a second compiling process on first use) is also measured with
``PIGTWIN_PRECOMPILE=0`` (label ``-1proc``: one process, as on a one-CPU or busy machine). Each source tree given with
``--tree LABEL=PATH`` is measured in the same run (cold, warm in turn per tree, repeated), so a
pre-change commit checked out in a worktree can be compared with the working tree:

    git worktree add /tmp/pigtwin-base <commit>
    python benchmarks/bench_compile.py --tree before=/tmp/pigtwin-base --tree after=. [--filter ukf]

Writes benchmarks/results/compile.json (CPU model and load average included).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def write_log_folder(folder: Path, hours: float) -> int:
    import numpy as np

    from navcore.schema import write_json_atomic, write_table
    from sensors.trajectory import example_spec

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_estimator import make_logs

    L = example_spec().length_m
    logs, init = make_logs(L / (hours * 3600.0 - 25.0))
    folder.mkdir(parents=True, exist_ok=True)
    write_table(folder / "imu.parquet", "imu", logs.imu)
    write_table(folder / "odometer.parquet", "odometer", logs.odometer)
    write_table(folder / "pendulum.parquet", "pendulum", logs.pendulum)
    roll, pitch, heading = init.euler
    write_json_atomic(folder / "meta.json", {
        "launch_lat_rad": init.lat_rad, "launch_lon_rad": init.lon_rad, "launch_height_m": init.height_m,
        "launcher_azimuth_rad": heading, "note": "bench_compile synthetic log"})
    return int(len(logs.imu["time_s"]))


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def run_once(tree: Path, logs: Path, cache: Path, out: Path, filt: str, precompile: bool = True) -> float:
    # an empty numba cache and an empty pigtwin kernel cache: a fresh install
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache / "numba"), PIGTWIN_CACHE=str(cache / "pigtwin"),
               PYTHONPATH=str(tree), NUMBA_NUM_THREADS="1", PIGTWIN_PRECOMPILE="1" if precompile else "0")
    cmd = [sys.executable, "-m", "scenarios.cli", "estimate", str(logs), "--out", str(out), "--filter", filt]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{tree}: estimate failed ({r.returncode}):\n{r.stderr[-2000:]}")
    return dt


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tree", action="append", default=None, help="LABEL=PATH of a source tree (repeatable)")
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--filter", default="ukf", choices=("ukf", "ekf"))
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "compile.json"))
    a = ap.parse_args(argv)
    trees = {}
    for item in a.tree or [f"this={ROOT}"]:
        label, _, path = item.partition("=")
        trees[label] = Path(path).resolve()
    from navcore.schema import write_json_atomic

    work = Path(tempfile.mkdtemp(prefix="pigtwin_bench_compile_"))
    try:
        n = write_log_folder(work / "logs", a.hours)
        print(f"log: {n} IMU samples ({n / 200 / 3600:.2f} h), filter {a.filter}; cpu {cpu_model()}, "
              f"load {os.getloadavg()[0]:.2f}")
        # a tree with estimator/precompile.py is measured twice: as shipped (second compiling process on
        # first use) and with PIGTWIN_PRECOMPILE=0 (one process, as on a one-CPU or busy machine)
        runs = {}
        for label, tree in trees.items():
            runs[label] = (tree, True)
            if (tree / "estimator" / "precompile.py").exists():
                runs[f"{label}-1proc"] = (tree, False)
        res = {label: {"cold_s": [], "warm_s": []} for label in runs}
        for rep in range(a.repeats):
            for label, (tree, pre) in runs.items():
                cache = work / f"cache_{label}_{rep}"
                cache.mkdir()
                res[label]["cold_s"].append(run_once(tree, work / "logs", cache, work / f"out_{label}", a.filter, pre))
                time.sleep(20 if pre else 0)   # let a second compiling process finish before the warm run
                res[label]["warm_s"].append(run_once(tree, work / "logs", cache, work / f"out_{label}", a.filter, pre))
                shutil.rmtree(cache, ignore_errors=True)
        print(f"{'tree':<14}{'cold [s]':>10}{'warm [s]':>10}{'compile [s]':>13}")
        for label, r in res.items():
            r["compile_s"] = min(c - w for c, w in zip(r["cold_s"], r["warm_s"]))
            print(f"{label:<14}{min(r['cold_s']):>10.1f}{min(r['warm_s']):>10.1f}{r['compile_s']:>13.1f}")
        out = {"imu_samples": n, "filter": a.filter, "trees": {k: str(v) for k, v in trees.items()},
               "results": res, "cpu": cpu_model(), "cores": os.cpu_count(), "load_average_end": os.getloadavg(),
               "target_compile_s": 30.0}
        write_json_atomic(a.out, out)
        print(f"load average at the end {os.getloadavg()}; wrote {a.out}")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
