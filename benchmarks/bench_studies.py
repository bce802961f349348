"""Benchmarks of issue 7 (datasets and Monte-Carlo studies): ``python benchmarks/bench_studies.py``.

1. Noise Monte Carlo on yang2012-track-v1: one physics truth, then ``--mc-runs`` runs with 1 local
   worker and the same runs with 2 workers (fresh folders, the same base truth): wall times, the
   1 -> 2 worker speedup (target >= 1.8), runs/hour, the projected time of 1,000 runs (target
   <= 600 s) and where the time goes (mean per-run sensors / estimator / scoring / I/O).
   ``--mc-full`` runs the real 1,000-run study with 2 workers instead of projecting.
2. Dataset must-show: a ``--dataset-runs`` (20) run dataset of bend-slip-family-v1 built twice:
   A straight through; B through the CLI in a subprocess, one worker process SIGKILLed mid-run
   (that run must be retried and reported), then the whole command SIGKILLed (parent and workers)
   mid-way, then rerun to completion. Checks: every run's labels match its pipeline spec (bends,
   welds, friction zones) and the twin's events (slips / lift-offs); A and B have identical
   per-run checksums; no duplicate, temp or corrupt run folder is left.

Writes benchmarks/results/studies.json and prints a table. Timings on a shared machine are
pessimistic; the load average is recorded with them.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _children(pid: int) -> list[int]:
    out = []
    try:
        for t in os.listdir(f"/proc/{pid}/task"):
            txt = Path(f"/proc/{pid}/task/{t}/children").read_text().split()
            out += [int(x) for x in txt]
    except OSError:
        pass
    return out


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="ignore")
    except OSError:
        return ""


def bench_mc(work: Path, runs: int, full: bool) -> dict:
    import pyarrow.parquet as pq

    from scenarios.montecarlo import run_montecarlo

    work.mkdir(parents=True, exist_ok=True)
    res: dict = {"scenario": "yang2012-track-v1", "vary": "noise"}
    a = work / "mc_w1"
    shutil.rmtree(a, ignore_errors=True)
    # the base truth (simulated once; excluded from the per-run throughput)
    t0 = time.perf_counter()
    st1 = run_montecarlo("yang2012-track-v1", 1, a, workers=0, plots=False, log=lambda *x: None)
    res["base_and_first_run_s"] = time.perf_counter() - t0
    shutil.rmtree(a / "runs")
    (a / "runs").mkdir()
    la0 = os.getloadavg()
    st1 = run_montecarlo("yang2012-track-v1", runs, a, workers=1, plots=False, log=lambda *x: None)
    b = work / "mc_w2"
    shutil.rmtree(b, ignore_errors=True)
    b.mkdir()
    shutil.copytree(a / "base", b / "base")
    shutil.copy(a / "study.json", b / "study.json")
    n2 = 1000 if full else runs
    st2 = run_montecarlo("yang2012-track-v1", n2, b, workers=2, plots=True, log=lambda *x: None)
    la1 = os.getloadavg()
    w1, w2 = st1["wall"]["runs_s"], st2["wall"]["runs_s"] * (runs / n2)
    same = pq.read_table(a / "scores.parquet").slice(0, runs).equals(pq.read_table(b / "scores.parquet").slice(0, runs))
    rph = st2["wall"]["runs_per_hour"]
    res.update({"runs": runs, "runs_2_workers": n2, "wall_1_worker_s": st1["wall"]["runs_s"],
                "wall_2_workers_s": st2["wall"]["runs_s"], "speedup_1_to_2": w1 / w2,
                "runs_per_hour_1_worker": st1["wall"]["runs_per_hour"], "runs_per_hour_2_workers": rph,
                "projected_1000_runs_s": 1000 * 3600.0 / rph, "measured_1000": full,
                "mean_timings_1_worker_s": st1["wall"].get("mean_timings_s"),
                "mean_timings_2_workers_s": st2["wall"].get("mean_timings_s"),
                "identical_scores_1_vs_2_workers": bool(same), "failed": len(st2.get("failed", {})),
                "cep50_filter_m": st2["filter"]["endpoint_cep50_m"], "loadavg_before": la0, "loadavg_after": la1,
                "target_1000_runs_s": 600.0, "target_speedup": 1.8})
    cpu = (st2["wall"].get("mean_timings_s") or {}).get("cpu_s")
    if cpu:
        # what 1000 runs cost on 2 otherwise idle cores: CPU seconds per run x 1000 / 2
        res["cpu_s_per_run"] = cpu
        res["projected_1000_runs_idle_2_cores_s"] = 1000 * cpu / 2
        res["cpu_share_of_wall_2_workers"] = cpu / st2["wall"]["mean_timings_s"]["total_s"]
    res["pass_1000_in_10_min"] = res["projected_1000_runs_s"] <= 600.0
    res["pass_speedup"] = res["speedup_1_to_2"] >= 1.8
    return res


def _count_done(runs_dir: Path) -> int:
    return sum(1 for p in runs_dir.glob("run-*") if (p / "done.json").exists())


def bench_dataset(work: Path, runs: int) -> dict:
    import pandas as pd

    from scenarios import dataset as ds

    fam, seed = "bend-slip-family-v1", 20
    a, b = work / "ds_a", work / "ds_b"
    for p in (a, b):
        shutil.rmtree(p, ignore_errors=True)
    res: dict = {"family": fam, "runs": runs, "seed": seed}
    t0 = time.perf_counter()
    ra = ds.build_dataset(fam, runs, a, seed=seed, workers=2, log=lambda *x: None)
    res["wall_a_s"] = time.perf_counter() - t0
    res["a_ok"], res["a_failed"], res["a_labels_ok"] = ra["ok"], ra["failed"], ra["labels_ok"]
    # B: the CLI in its own process group; kill one worker mid-run, later kill everything
    cmd = [sys.executable, "-m", "scenarios.cli", "dataset", fam, "--runs", str(runs), "--out", str(b),
           "--seed", str(seed), "--workers", "2", "--no-progress"]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    killed_worker = None
    while proc.poll() is None and killed_worker is None:
        time.sleep(0.5)
        if _count_done(b / "runs") >= 2:
            ws = [c for c in _children(proc.pid) if "spawn_main" in _cmdline(c)]
            tmps = list((b / "runs").glob(".tmp-*"))
            if ws and tmps:
                time.sleep(1.0)                                  # mid-run
                killed_worker = ws[0]
                os.kill(killed_worker, signal.SIGKILL)
                # the drill checks that the death is detected and the run retried: give the pool
                # time to notice (its failure record is written as it happens) before the group
                # kill below, which fast runs would otherwise reach first
                t_k = time.perf_counter()
                while (proc.poll() is None and time.perf_counter() - t_k < 120
                       and not list((b / "failures").glob("*.attempts.json"))):
                    time.sleep(0.2)
    while proc.poll() is None and _count_done(b / "runs") < runs // 2:
        time.sleep(0.5)
    in_flight = len(list((b / "runs").glob(".tmp-*")))
    done_at_kill = _count_done(b / "runs")
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    res.update({"worker_sigkilled_pid": killed_worker, "done_at_group_kill": done_at_kill,
                "temp_folders_at_group_kill": in_flight, "kill_s": time.perf_counter() - t0})
    out1 = proc.stdout.read().decode(errors="ignore") if proc.stdout else ""
    res["killed_run_output_tail"] = out1.strip().splitlines()[-3:]
    t1 = time.perf_counter()
    rerun = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    res["rerun_s"] = time.perf_counter() - t1
    res["rerun_rc"] = rerun.returncode
    res["rerun_output_tail"] = (rerun.stdout + rerun.stderr).strip().splitlines()[-3:]
    ma, mb = pd.read_parquet(a / "manifest.parquet"), pd.read_parquet(b / "manifest.parquet")
    names = sorted(p.name for p in (b / "runs").iterdir())
    verified = sum(ds.verify_run(b / "runs" / n) is not None for n in names)
    res.update({
        "b_ok": int((~mb.status.isin(["failed", "missing"])).sum()), "b_labels_ok": int(mb.labels_ok.sum()),
        "b_run_folders": names == [f"run-{i:05d}" for i in range(runs)], "b_verified": verified,
        "identical_checksums_a_b": bool((ma.checksum.values == mb.checksum.values).all()),
        "same_code_a_b": bool((ma.code_sha256.values == mb.code_sha256.values).all()),
        "identical_checksums_where_same_code": int(((ma.checksum.values == mb.checksum.values)
                                                    & (ma.code_sha256.values == mb.code_sha256.values)).sum()),
        "retried_runs": mb.loc[mb.attempts > 1, ["run_id", "attempts", "error"]].to_dict("records"),
        "statuses": ma.status.value_counts().to_dict(), "n_slips_total": int(ma.n_slips.sum()),
        "n_liftoffs_total": int(ma.n_liftoffs.sum()), "n_bends_total": int(ma.n_bends.sum()),
        "a_runs_per_hour": runs / res["wall_a_s"] * 3600})
    res["pass"] = (res["a_labels_ok"] == runs and res["b_labels_ok"] == runs and res["identical_checksums_a_b"]
                   and res["b_run_folders"] and verified == runs)
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mc-runs", type=int, default=16)
    ap.add_argument("--mc-full", action="store_true", help="run the real 1000-run study with 2 workers")
    ap.add_argument("--dataset-runs", type=int, default=20)
    ap.add_argument("--skip-mc", action="store_true")
    ap.add_argument("--skip-dataset", action="store_true")
    ap.add_argument("--work", type=Path, default=Path(os.environ.get("TMPDIR", "/tmp")) / "pigtwin-bench-studies")
    a = ap.parse_args(argv)
    out_p = ROOT / "benchmarks" / "results" / "studies.json"
    results = json.loads(out_p.read_text()) if out_p.exists() else {}
    results["cpu_count"] = os.cpu_count()
    if not a.skip_mc:
        results["montecarlo_noise"] = bench_mc(a.work, a.mc_runs, a.mc_full)
        out_p.parent.mkdir(parents=True, exist_ok=True)
        out_p.write_text(json.dumps(results, indent=2, default=str))
    if not a.skip_dataset:
        results["dataset"] = bench_dataset(a.work, a.dataset_runs)
    out_p.parent.mkdir(parents=True, exist_ok=True)
    out_p.write_text(json.dumps(results, indent=2, default=str))
    m, d = results.get("montecarlo_noise"), results.get("dataset")
    rows = []
    if m:
        rows += [("MC noise runs (1 / 2 workers)", f"{m['runs']} / {m['runs_2_workers']}"),
                 ("wall 1 worker / 2 workers [s]", f"{m['wall_1_worker_s']:.1f} / {m['wall_2_workers_s']:.1f}"),
                 ("speedup 1 -> 2 workers (>= 1.8)", f"{m['speedup_1_to_2']:.2f}"),
                 ("runs/hour (2 workers)", f"{m['runs_per_hour_2_workers']:.0f}"),
                 ("1000 runs [s] (<= 600)" + ("" if m["measured_1000"] else " projected"),
                  f"{m['projected_1000_runs_s']:.0f}"),
                 ("CPU s/run; 1000 runs on 2 idle cores [s]", f"{m.get('cpu_s_per_run', float('nan')):.2f}; "
                  f"{m.get('projected_1000_runs_idle_2_cores_s', float('nan')):.0f}"),
                 ("per-run mean [s] (2 workers)", ", ".join(f"{k[:-2]} {v:.2f}" for k, v in
                                                          (m["mean_timings_2_workers_s"] or {}).items())),
                 ("identical scores 1 vs 2 workers", str(m["identical_scores_1_vs_2_workers"])),
                 ("load average before / after", f"{m['loadavg_before'][0]:.1f} / {m['loadavg_after'][0]:.1f}")]
    if d:
        rows += [("dataset runs / labels ok (A, B)", f"{d['runs']} / {d['a_labels_ok']}, {d['b_labels_ok']}"),
                 ("identical checksums A vs B", str(d["identical_checksums_a_b"])),
                 ("same simulation code A vs B", str(d.get("same_code_a_b"))),
                 ("B: worker SIGKILLed; retried runs", f"{d['worker_sigkilled_pid']}; {d['retried_runs']}"),
                 ("B: done / temp at group SIGKILL", f"{d['done_at_group_kill']} / {d['temp_folders_at_group_kill']}"),
                 ("B: run folders exact, verified", f"{d['b_run_folders']}, {d['b_verified']}"),
                 ("dataset A wall [s], runs/hour", f"{d['wall_a_s']:.0f}, {d['a_runs_per_hour']:.0f}"),
                 ("dataset pass", str(d["pass"]))]
    w = max(len(r[0]) for r in rows) if rows else 0
    for k, v in rows:
        print(f"{k:<{w}}  {v}")
    print(f"wrote {out_p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
