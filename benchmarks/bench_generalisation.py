"""Timing of the generalisation study (issue 13): ``python benchmarks/bench_generalisation.py [--full]``.

Runs ``pigtwin study generalisation --quick`` (2 short cases x 5 presets x survey/not = 20 runs) in a
fresh temp folder with 2 workers, and projects the time of the full default matrix from the measured
CPU cost per simulated second (twin truths) and per simulated second of each scored run (sensors,
estimator, scoring), on 2 idle cores. ``--full`` runs the full matrix instead of projecting (about
half an hour). Target: the full matrix within 60 minutes on 2 cores. The load average is recorded
(the machine is shared: wall times are pessimistic).

Writes benchmarks/results/generalisation.json and prints a table.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
TARGET_S = 3600.0


def _full_sim_s() -> tuple[float, int]:
    from scenarios import study_generalisation as sg

    cases = sg.build_matrix(sg.DEFAULT_SEED, sg.DEFAULT_CASES)
    return (sum(sg.expected_sim_s(c, sg.spec_length_m(sg.case_spec(c, sg.DEFAULT_SEED))) for c in cases),
            len(cases) * len(sg.PRESETS) * 2)


def sg_cases():
    from scenarios import study_generalisation as sg

    return sg.build_matrix(sg.DEFAULT_SEED, sg.DEFAULT_CASES)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="run the full matrix (not only --quick)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--keep", default=None, help="study folder to keep (default: a temp folder, removed)")
    args = ap.parse_args(argv)
    out = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="pigtwin-bench-gen-"))
    cmd = [sys.executable, "-m", "scenarios.cli", "study", "generalisation", "--out", str(out / "study"),
           "--workers", str(args.workers), "--no-progress"] + ([] if args.full else ["--quick"])
    la0 = os.getloadavg()
    t0 = time.perf_counter()
    rc = subprocess.call(cmd, cwd=ROOT, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    la1 = os.getloadavg()
    tm = json.loads((out / "study" / "timing.json").read_text())["sessions"][-1]
    import pyarrow.parquet as pq

    rows = pq.read_table(out / "study" / "study.parquet").to_pylist()
    run_sim = sum(r.get("sim_time_s") or 0.0 for r in rows)
    full_sim, full_runs = _full_sim_s()
    cpu_per_truth_s = tm["cpu_truths_s"] / max(tm["sim_time_s"], 1e-9)
    # per run: the median CPU per simulated second (the runs' cost scales with their length) plus the
    # one-off costs (numba compiles of the estimator's kernels in each worker) as a fixed overhead
    import numpy as np

    per = np.array([r["cpu_s"] / r["sim_time_s"] for r in rows if r.get("cpu_s") and r.get("sim_time_s")])
    cpu_per_run_s = float(np.median(per)) if per.size else float("nan")
    overhead_s = max(0.0, tm["cpu_runs_s"] - cpu_per_run_s * run_sim)
    # each case's ten runs cover its simulated time ten times (one per preset and survey option)
    projected_cpu = cpu_per_truth_s * full_sim + cpu_per_run_s * full_sim * full_runs / len(sg_cases()) + overhead_s
    res = {"benchmark": "generalisation", "cmd": " ".join(cmd[1:]), "full": bool(args.full), "exit_code": rc,
           "wall_s": wall, "load_average_before": list(la0), "load_average_after": list(la1),
           "runs": len(rows), "sim_time_s": tm["sim_time_s"], "cpu_truths_s": tm["cpu_truths_s"],
           "cpu_runs_s": tm["cpu_runs_s"], "truths_wall_s": tm["truths_s"], "runs_wall_s": tm["runs_s"],
           "cpu_per_simulated_s_truth": cpu_per_truth_s, "cpu_per_simulated_s_run": cpu_per_run_s,
           "cpu_run_overhead_s": overhead_s,
           "full_matrix_sim_s": full_sim, "full_matrix_runs": full_runs,
           "projected_full_cpu_s": projected_cpu, "projected_full_wall_2_idle_cores_s": projected_cpu / 2.0,
           "target_s": TARGET_S, "pass": (wall if args.full else projected_cpu / 2.0) <= TARGET_S,
           "cpu_count": os.cpu_count(), "time_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    (ROOT / "benchmarks" / "results").mkdir(exist_ok=True)
    (ROOT / "benchmarks" / "results" / "generalisation.json").write_text(json.dumps(res, indent=1) + "\n")
    print(f"{'matrix':<34}{'full' if args.full else 'quick'} ({len(rows)} runs, {tm['sim_time_s']:.0f} s simulated)")
    print(f"{'wall [s]':<34}{wall:.0f} (load {la0[0]:.2f} -> {la1[0]:.2f})")
    print(f"{'CPU truths / runs [s]':<34}{tm['cpu_truths_s']:.0f} / {tm['cpu_runs_s']:.0f}")
    print(f"{'full matrix projected [s]':<34}{projected_cpu / 2.0:.0f} on 2 idle cores ({full_runs} runs, "
          f"{full_sim:.0f} s simulated; target {TARGET_S:.0f})")
    if not args.keep:
        shutil.rmtree(out, ignore_errors=True)
    return 0 if rc == 0 and res["pass"] else 1


if __name__ == "__main__":
    sys.exit(main())
