"""Benchmark of pigtwin/NoiseTuning-v0: wall time of one environment step on a 60 s segment.

Target (issue 8): one step on a 60 s segment < 0.2 s. The run is gym-bends-1mps-v1 (130 s of log,
two 60 s segments + remainder), cached under $PIGTWIN_CACHE or ~/.cache/pigtwin/gym (simulated
once). Reported: median / min step time for UKF and EKF, the bare forward filter over the same
segment through estimator.runner.run_filter (baseline: the step's overhead is the ratio), a
whole-run step, and a fixed numpy workload timed in the same run (a load gauge: compare it between
machines/runs to judge how busy the cores were).

    python benchmarks/bench_gym.py [--reps 5] [--out benchmarks/results/gym.json]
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


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--scenario", default="gym-bends-1mps-v1")
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "gym.json")
    args = p.parse_args(argv)
    g0 = _gauge()
    rows = [_bench_env(f, args.reps, args.scenario) for f in ("ukf", "ekf")]
    g1 = _gauge()
    try:
        load = os.getloadavg()
    except OSError:
        load = None
    print(f"{'filter':6s} {'segment':>8s} {'step med':>9s} {'step min':>9s} {'bare flt':>9s} {'ratio':>6s} "
          f"{'whole run':>10s} {'<0.2 s':>6s}")
    for r in rows:
        print(f"{r['filter']:6s} {r['segment_s']:7.1f}s {r['step_median_s']:8.3f}s {r['step_min_s']:8.3f}s "
              f"{r['bare_filter_median_s']:8.3f}s {r['step_over_bare']:6.2f} {r['whole_run_step_median_s']:9.3f}s "
              f"{'yes' if r['pass'] else 'NO':>6s}")
    print(f"load gauge (fixed numpy workload): {g0:.3f} s before, {g1:.3f} s after; loadavg {load}")
    res = {"benchmark": "gym", "target": "one NoiseTuning-v0 step on a 60 s segment < 0.2 s", "rows": rows,
           "gauge_s": [g0, g1], "loadavg": load, "cpu_count": os.cpu_count(), "python": platform.python_version(),
           "time_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    from navcore.schema import write_json_atomic
    write_json_atomic(args.out, res)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
