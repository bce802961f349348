"""Benchmark of pigtwin/NoiseTuning-v0: wall time of one environment step on a 60 s segment.

Target (issue 8): one step on a 60 s segment < 0.2 s. The run is gym-bends-1mps-v1 (130 s of log,
two 60 s segments + remainder), cached under $PIGTWIN_CACHE or ~/.cache/pigtwin/gym (simulated
once). Reported: median / min step time for UKF and EKF, the bare forward filter over the same
segment through estimator.runner.run_filter (baseline: the step's overhead is the ratio), a
whole-run step, and a fixed numpy workload timed in the same run (a load gauge: compare it between
machines/runs to judge how busy the cores were).

    python benchmarks/bench_gym.py [--reps 5] [--out benchmarks/results/gym.json] [--busy 1]

Issue 18 adds a row for the study's configuration (``--study-row``, on by default): the UKF with the
straight-joint constraint on, the study's 12 parameters (IMU, aiding, joint axis / dogleg, gates)
around the hand-made noise file, consistency band on, a 60 s segment of a field-line-family-v1 run
with vibration, weld shocks and the high band. ``--busy K`` starts K single-thread busy processes for
the whole benchmark, so "one step < 0.2 s at load 2" is measured with ``--busy 1`` beside the
benchmark's own process on the 2 cores (the load gauge shows the contention).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _gauge() -> float:
    """Seconds for a fixed single-thread numpy workload (200 x 200 matmuls)."""
    a = np.random.default_rng(0).standard_normal((200, 200))
    t = time.perf_counter()
    for _ in range(50):
        a = np.tanh(a @ a * 1e-2)
    return time.perf_counter() - t


def _bench_env(filt: str, reps: int, scenario: str):
    import gymnasium as gym

    import scenarios  # noqa: F401
    env = gym.make("pigtwin/NoiseTuning-v0", scenarios=[scenario], seeds=[1], segment_s=60.0,
                   base_noise="matched", estimator={"filter": filt}).unwrapped
    a = np.zeros(env.action_space.shape, np.float32)
    env.reset(seed=0)
    env.step(a)                       # warm-up (numba cache load / compile)
    times = []
    for _ in range(reps):
        env.reset(seed=0)
        t = time.perf_counter()
        _, _, _, _, info = env.step(a)
        times.append(time.perf_counter() - t)
        span = info["t_span_s"]
    # bare filter over the same epochs (no observation / reward work), from the same state
    from estimator.runner import initial_covariance, run_filter, slice_observations
    from estimator.stages import ImuInput, InitState
    run = env._run
    j0, j1 = env._seg[0]
    obs = slice_observations(run.obs, j0, j1)
    cfg = env.cfg.replace(noise=env.base_noise(run))
    st = run.init.state
    bias = np.concatenate([run.init.gyro_bias, run.init.accel_bias, [0.0]])
    P0 = initial_covariance(cfg, st.lat_rad, st.height_m)
    bare = []
    for _ in range(reps):
        t = time.perf_counter()
        run_filter(ImuInput(run.t, run.dth, run.dvl), InitState(st.q_nb, st.vel_n,
                   np.array([st.lat_rad, st.lon_rad, st.height_m]), bias, P0), obs, cfg, run.k0, run.dec, 1.0, False)
        bare.append(time.perf_counter() - t)
    whole = gym.make("pigtwin/NoiseTuning-v0", scenarios=[scenario], seeds=[1], segment_s=None,
                     base_noise="matched", estimator={"filter": filt, "smooth": False}).unwrapped
    whole.reset(seed=0)
    whole.step(a)
    wt = []
    for _ in range(max(2, reps // 2)):
        whole.reset(seed=0)
        t = time.perf_counter()
        whole.step(a)
        wt.append(time.perf_counter() - t)
    return {"filter": filt, "segment_s": span[1] - span[0], "step_median_s": statistics.median(times),
            "step_min_s": min(times), "bare_filter_median_s": statistics.median(bare),
            "step_over_bare": statistics.median(times) / statistics.median(bare),
            "whole_run_step_median_s": statistics.median(wt), "whole_run_log_s": float(run.t[-1] - run.t[0]),
            "pass": statistics.median(times) < 0.2}


def _bench_study_row(reps: int, source: str, index: int):
    """One step of the issue-18 study's environment (straight-joint UKF, 12 parameters) on a 60 s segment."""
    from estimator.config import EstimatorConfig, NoiseModel
    from scenarios.gym_env import NoiseTuningEnv, tunable_params
    est = {"filter": "ukf", "smooth": False, "use_straight_joint": True}
    params = tunable_params(EstimatorConfig(use_straight_joint=True))
    env = NoiseTuningEnv(scenarios=[source], seeds=[index], segment_s=60.0, params=params,
                         base_noise=NoiseModel.from_file(ROOT / "scenarios" / "noise" / "yang2012-mems-v1.yaml"),
                         estimator=est, consistency_band=(0.8, 1.3))
    a = np.full(env.action_space.shape, 0.1, np.float32)
    env.reset(options={"source": 0, "index": index})
    env.step(a)
    times = []
    for _ in range(reps):
        env.reset(options={"source": 0, "index": index})
        t = time.perf_counter()
        _, _, _, _, info = env.step(a)
        times.append(time.perf_counter() - t)
    span = info["t_span_s"]
    return {"filter": "ukf+SJ (study)", "segment_s": span[1] - span[0], "step_median_s": statistics.median(times),
            "step_min_s": min(times), "bare_filter_median_s": float("nan"), "step_over_bare": float("nan"),
            "whole_run_step_median_s": float("nan"), "whole_run_log_s": float(env._run.t[-1] - env._run.t[0]),
            "n_params": len(params), "run": f"{source} #{index}", "pass": statistics.median(times) < 0.2}


def _spin(stop):
    x = 0
    while not stop.is_set():
        for _ in range(10000):
            x += 1


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--scenario", default="gym-bends-1mps-v1")
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "gym.json")
    p.add_argument("--busy", type=int, default=0, help="busy single-thread processes beside the benchmark")
    p.add_argument("--no-study-row", action="store_true", dest="no_study_row")
    p.add_argument("--study-run", default="field-line-family-v1:101", dest="study_run",
                   help="SOURCE:INDEX of the study row's run")
    args = p.parse_args(argv)
    g_idle = _gauge()
    import multiprocessing as mp
    stop = mp.Event()
    procs = [mp.Process(target=_spin, args=(stop,), daemon=True) for _ in range(max(0, args.busy))]
    for pr in procs:
        pr.start()
    try:
        g0 = _gauge()
        rows = [_bench_env(f, args.reps, args.scenario) for f in ("ukf", "ekf")]
        if not args.no_study_row:
            src, _, idx = args.study_run.rpartition(":")
            rows.append(_bench_study_row(args.reps, src, int(idx)))
        g1 = _gauge()
    finally:
        stop.set()
        for pr in procs:
            pr.join(5)
    try:
        load = os.getloadavg()
    except OSError:
        load = None
    print(f"{'filter':6s} {'segment':>8s} {'step med':>9s} {'step min':>9s} {'bare flt':>9s} {'ratio':>6s} "
          f"{'whole run':>10s} {'<0.2 s':>6s}")
    def _f(x, w, unit="s"):
        return f"{'-':>{w}s}{' ' * len(unit)}" if not np.isfinite(x) else f"{x:{w}.3f}{unit}"
    for r in rows:
        print(f"{r['filter']:6s} {r['segment_s']:7.1f}s {r['step_median_s']:8.3f}s {r['step_min_s']:8.3f}s "
              f"{_f(r['bare_filter_median_s'], 8)} {_f(r['step_over_bare'], 6, '')} "
              f"{_f(r['whole_run_step_median_s'], 9)} {'yes' if r['pass'] else 'NO':>6s}"
              + (f"  ({r['run']}, {r['n_params']} parameters)" if "run" in r else ""))
    print(f"load gauge (fixed numpy workload): {g_idle:.3f} s before the busy processes, {g0:.3f} s with them "
          f"before, {g1:.3f} s after; busy processes {args.busy}; loadavg {load}")
    res = {"benchmark": "gym", "target": "one NoiseTuning-v0 step on a 60 s segment < 0.2 s", "rows": rows,
           "gauge_s": [g0, g1], "gauge_before_busy_s": g_idle, "busy_processes": args.busy, "loadavg": load, "cpu_count": os.cpu_count(), "python": platform.python_version(),
           "time_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    from navcore.schema import write_json_atomic
    write_json_atomic(args.out, res)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
