"""Benchmark: the full closed-loop estimator (issue 5 part B) through ``estimator.runner.estimate``.

About one hour of 200 Hz IMU (the analytic ~1.2 km example trajectory at 0.34 m/s, ideal IMU plus
white noise and constant biases), odometer and pendulums at 100 Hz. Measured on one core
(NUMBA_NUM_THREADS=1), compile excluded (a warm-up run on a short log first):

- UKF: mechanization at 200 Hz + UKF (n = 21 augmented, alpha 0.01) at 100 Hz with all five
  observations (odometer, two NHC, two pendulums), closed loop, no smoother;
- EKF: the same with the EKF;
- UKF + smoother and EKF + smoother (the smoother's extra time relative to its filter);
- filterpy baselines in the same run: UnscentedKalmanFilter on the 15-state model (15 + 6
  augmented, 5 observations) and KalmanFilter (15 states, 5 observations), steps per second;
- traced peak memory (tracemalloc) of one UKF+smoother estimate per IMU sample (the input logs,
  already allocated, are not counted; the unaided solution is).

- UKF / EKF + the pipeline-aware observations (issue 16: every ``use_straight_joint`` /
  ``use_joint_length`` switch this tree has, on): throughput against the same filter without them.

Targets: UKF >= 100,000 IMU samples/s, EKF >= 200,000; smoother adds at most the filter's time;
peak memory < 1 kB per IMU sample; with the pipeline observations >= 0.8x without.

    python benchmarks/bench_estimator.py [--hours 1.0] [--repeats 4]
    python benchmarks/bench_estimator.py --baseline /tmp/pigtwin-base [--rounds 2]

With ``--baseline DIR`` (a checkout of another commit, e.g. ``git worktree add DIR <commit>``) the
benchmark runs in both trees in turn (baseline, this tree, baseline, ...; one repeat each per
round, fresh processes), and reports best-of throughputs, their ratios (this / baseline) and the
memory per sample of each: the before/after comparison measured in the same run.

Writes benchmarks/results/estimator.json (estimator_vs_baseline.json with --baseline).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import tracemalloc
from pathlib import Path
from types import SimpleNamespace

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def make_logs(speed_mps: float, seed: int = 1):
    from navcore import rotations as rot
    from navcore.seeds import stream
    from sensors.imu import ideal_imu
    from sensors.trajectory import analytic_truth, example_spec
    from estimator.mechanization import NavState

    spec = example_spec(speed_mps=speed_mps, accel_time_s=10.0, static_s=10.0, static_end_s=5.0)
    truth = analytic_truth(spec)
    imu = ideal_imu(truth)
    t = imu["time_s"]
    n = len(t)
    dt = 1.0 / spec.rate_hz
    rg, ra = stream(seed, "gyro"), stream(seed, "accel")
    for i, a in enumerate("xyz"):
        imu[f"dtheta_{a}_rad"] = imu[f"dtheta_{a}_rad"] + (2e-5 + rg.normal(0, 1e-4 / np.sqrt(dt), n)) * dt
        imu[f"dvel_{a}_mps"] = imu[f"dvel_{a}_mps"] + (5e-3 + ra.normal(0, 1e-3 / np.sqrt(dt), n)) * dt
        imu[f"gyro_{a}_radps"] = imu[f"dtheta_{a}_rad"] / dt
        imu[f"accel_{a}_mps2"] = imu[f"dvel_{a}_mps"] / dt
    k = np.arange(0, n, 2)
    ro = stream(seed, "odo")
    odo = {"time_s": t[k], "odo_distance_m": truth["arclength_m"][k] + ro.normal(0, 1e-3, len(k)),
           "odo_count": np.zeros(len(k), np.int64)}
    pen = {"time_s": t[k], "b1_rad": truth["b1_rad"][k] + ro.normal(0, 5e-3, len(k)),
           "b2_rad": truth["b2_rad"][k] + ro.normal(0, 5e-3, len(k))}
    q0 = np.array([truth[f"q_{a}"][0] for a in "xyzw"])
    init = NavState(0.0, truth["lat_rad"][0], truth["lon_rad"][0], truth["height_m"][0], np.zeros(3), q0)
    del truth
    return SimpleNamespace(imu=imu, odometer=odo, pendulum=pen, markers=None, meta={}), init


def filterpy_rates(n_ukf=200, n_kf=2000):
    from scipy.linalg import block_diag
    from filterpy.kalman import KalmanFilter, MerweScaledSigmaPoints, UnscentedKalmanFilter
    from estimator import errormodel as em
    from estimator.config import NoiseModel

    C = np.eye(3)
    v = np.array([1.0, 0, 0])
    F, G = em.continuous_model(C, v, np.array([0.7, 2.1, 50.0]), np.array([0, 0, 9.8]))
    Phi, Gam = em.discrete_model(F, G, 0.01)
    qw, qa = em.process_noise(NoiseModel(), 0.01)
    P0 = np.diag(np.r_[[1e-5] * 3, [1e-4] * 3, [1e-14] * 2, [0.01], [1e-8] * 3, [1e-4] * 3])
    fx = lambda xa, dt: np.concatenate([Phi @ xa[:15] + Gam @ xa[15:], np.zeros(6)])
    from navcore import rotations as rot

    def hx(xa):
        """The seed's five observations in numpy (odometer, NHC y/z, B1, B2), static pendulum model."""
        Ct = rot.dcm_from_quat(rot.quat_from_rotvec(xa[:3])) @ C
        vbc, vbt = C.T @ v, Ct.T @ (v - xa[3:6])
        b1 = lambda M: np.arctan2(M[2, 0], M[2, 2])  # noqa: E731
        b2 = lambda M: np.arctan2(M[2, 1], M[2, 2])  # noqa: E731
        return np.array([vbc[0] - vbt[0], vbc[1] - vbt[1], vbc[2] - vbt[2], b1(Ct) - b1(C), b2(Ct) - b2(C)])
    u = UnscentedKalmanFilter(21, 5, 0.01, hx, fx, MerweScaledSigmaPoints(21, 0.01, 2.0, 0.0))
    u.P = block_diag(P0, qw)
    u.Q = block_diag(qa, qw)
    u.R = np.eye(5) * 1e-4
    z = np.zeros(5)
    t0 = time.perf_counter()
    for _ in range(n_ukf):
        u.predict()
        u.update(z)
    r_ukf = n_ukf / (time.perf_counter() - t0)
    kf = KalmanFilter(15, 5)
    kf.P = P0.copy()
    kf.F = Phi
    kf.Q = Gam @ qw @ Gam.T + qa
    from estimator.kernels import jacobian_np
    from estimator.observations import layout
    names = layout().slot_names
    kf.H = jacobian_np(C, v)[[names.index(n) for n in ("odometer", "nhc_y", "nhc_z", "pendulum_b1", "pendulum_b2")]]
    kf.R = np.eye(5) * 1e-4
    t0 = time.perf_counter()
    for _ in range(n_kf):
        kf.predict()
        kf.update(z)
    r_kf = n_kf / (time.perf_counter() - t0)
    return r_ukf, r_kf


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--repeats", type=int, default=4)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "estimator.json"))
    ap.add_argument("--baseline", default=None, help="source tree of the commit to compare with")
    ap.add_argument("--rounds", type=int, default=2)
    a = ap.parse_args(argv)
    if a.baseline:
        return compare_with_baseline(a)
    from navcore.schema import write_json_atomic
    from estimator.config import EstimatorConfig
    from estimator.runner import estimate

    # example trajectory ~1.2 km: choose the speed for the requested duration
    from sensors.trajectory import example_spec
    L = example_spec().length_m
    speed = L / (a.hours * 3600.0 - 25.0)
    t0 = time.perf_counter()
    logs, init = make_logs(speed)
    n = len(logs.imu["time_s"])
    print(f"synthetic logs: {n} IMU samples ({n / 200 / 3600:.2f} h) in {time.perf_counter() - t0:.1f} s")
    # warm-up / compile on a short prefix
    short = SimpleNamespace(imu={k: v[:4000] for k, v in logs.imu.items()},
                            odometer={k: v[:2000] for k, v in logs.odometer.items()},
                            pendulum={k: v[:2000] for k, v in logs.pendulum.items()}, markers=None, meta={})
    # every timed configuration once: the kernel is generated per filter and smoothing, so a
    # configuration not warmed up would time its first load from the numba cache
    from dataclasses import fields
    pipeline_obs = {f.name: True for f in fields(EstimatorConfig) if f.name in ("use_straight_joint", "use_joint_length")}
    t0 = time.perf_counter()
    for f in ("ukf", "ekf"):
        for sm in (True, False):
            estimate(short, init, EstimatorConfig(filter=f, smooth=sm, use_zupt=False), unaided=sm)
        if pipeline_obs:
            estimate(short, init, EstimatorConfig(filter=f, smooth=False, use_zupt=False, **pipeline_obs), unaided=False)
    compile_s = time.perf_counter() - t0

    # repeats interleaved round-robin over the configurations (the machine's load drifts over
    # minutes: best-of per configuration then compares like with like)
    configs = {f"{f}{'+smoother' if sm else ''}": EstimatorConfig(filter=f, smooth=sm, use_zupt=False)
               for f in ("ukf", "ekf") for sm in (False, True)}
    if pipeline_obs:
        configs.update({f"{f}+pipeline": EstimatorConfig(filter=f, smooth=False, use_zupt=False, **pipeline_obs)
                        for f in ("ukf", "ekf")})
    best = {k: np.inf for k in configs}
    used = {}
    for _ in range(a.repeats):
        for k, cfg in configs.items():
            t0 = time.perf_counter()
            sol = estimate(logs, init, cfg, unaided=False)
            best[k] = min(best[k], time.perf_counter() - t0)
            used[k] = {g: int(v["used"].sum()) for g, v in sol.innovations.items()}
            del sol
    rows = {k: {"seconds": best[k], "imu_samples_per_s": n / best[k], "used_observations": used[k]} for k in configs}
    # memory: one UKF + smoother estimate, with the unaided solution
    tracemalloc.start()
    estimate(logs, init, EstimatorConfig(filter="ukf", smooth=True))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    r_ukf, r_kf = filterpy_rates()
    res = {
        "imu_samples": n, "hours": n / 200 / 3600, "compile_and_warmup_s": compile_s,
        "rows": rows,
        "smoother_extra_over_filter": {f: rows[f + "+smoother"]["seconds"] / rows[f]["seconds"] - 1 for f in ("ukf", "ekf")},
        "peak_bytes_per_imu_sample": peak / n,
        "pipeline_observations": sorted(pipeline_obs),
        "pipeline_over_plain": {f: rows[f + "+pipeline"]["imu_samples_per_s"] / rows[f]["imu_samples_per_s"]
                                for f in ("ukf", "ekf") if f + "+pipeline" in rows},
        "filterpy_ukf_steps_per_s": r_ukf, "filterpy_kf_steps_per_s": r_kf,
        "ratio_ukf_vs_filterpy_ukf": rows["ukf"]["imu_samples_per_s"] / 2 / r_ukf,
        "ratio_ekf_vs_filterpy_kf": rows["ekf"]["imu_samples_per_s"] / 2 / r_kf,
        "targets": {"ukf_imu_samples_per_s": 100000, "ekf_imu_samples_per_s": 200000,
                    "smoother_extra_max": 1.0, "peak_bytes_per_imu_sample_max": 1024},
        "load_average": os.getloadavg(),
        "numba_threads": os.environ.get("NUMBA_NUM_THREADS"),
    }
    res["pass"] = {
        "ukf": rows["ukf"]["imu_samples_per_s"] >= 100000,
        "ekf": rows["ekf"]["imu_samples_per_s"] >= 200000,
        "smoother": all(v <= 1.0 for v in res["smoother_extra_over_filter"].values()),
        "memory": res["peak_bytes_per_imu_sample"] < 1024,
        "pipeline_observations": all(v >= 0.8 for v in res["pipeline_over_plain"].values()),
    }
    print(f"{'run':<16}{'seconds':>10}{'IMU samples/s':>16}")
    for k, r in rows.items():
        print(f"{k:<16}{r['seconds']:>10.2f}{r['imu_samples_per_s']:>16,.0f}")
    print(f"smoother extra time over the filter: " + ", ".join(f"{k} {v:+.0%}" for k, v in res['smoother_extra_over_filter'].items()))
    print(f"peak traced memory per IMU sample: {res['peak_bytes_per_imu_sample']:.0f} B")
    if res["pipeline_over_plain"]:
        print(f"with {', '.join(res['pipeline_observations'])}: " + ", ".join(
            f"{k} x{v:.2f}" for k, v in res["pipeline_over_plain"].items()) + " of the throughput without (target >= 0.8)")
    print(f"filterpy in this run: UKF {r_ukf:,.0f} steps/s, KalmanFilter {r_kf:,.0f} steps/s; ours per 100 Hz "
          f"update: UKF x{res['ratio_ukf_vs_filterpy_ukf']:.0f}, EKF x{res['ratio_ekf_vs_filterpy_kf']:.0f}")
    print(f"load average {res['load_average']}; pass: {res['pass']}")
    write_json_atomic(a.out, res)
    print(f"wrote {a.out}")
    return 0


def compare_with_baseline(a) -> int:
    """Interleaved runs of this benchmark in the baseline tree and in this one (fresh processes)."""
    import json
    import subprocess
    import tempfile

    from navcore.schema import write_json_atomic
    trees = {"before": Path(a.baseline).resolve(), "after": ROOT}
    best = {k: {} for k in trees}
    mem = {k: [] for k in trees}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(a.rounds):
            for label, tree in trees.items():
                out = Path(tmp) / f"{label}_{r}.json"
                env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_NUM_THREADS="1")
                cmd = [sys.executable, str(tree / "benchmarks" / "bench_estimator.py"), "--hours", str(a.hours),
                       "--repeats", "1", "--out", str(out)]
                subprocess.run(cmd, cwd=tree, env=env, check=True, stdout=subprocess.DEVNULL)
                res = json.loads(out.read_text())
                for k, row in res["rows"].items():
                    best[label][k] = max(best[label].get(k, 0.0), row["imu_samples_per_s"])
                mem[label].append(res["peak_bytes_per_imu_sample"])
    rows = {k: {"before": best["before"][k], "after": best["after"][k], "ratio": best["after"][k] / best["before"][k]}
            for k in best["after"]}
    print(f"{'run':<16}{'before [IMU/s]':>16}{'after [IMU/s]':>16}{'after/before':>14}")
    for k, row in rows.items():
        print(f"{k:<16}{row['before']:>16,.0f}{row['after']:>16,.0f}{row['ratio']:>14.3f}")
    print(f"peak traced memory per IMU sample: before {min(mem['before']):.0f} B, after {min(mem['after']):.0f} B")
    from bench_compile import cpu_model
    res = {"rows": rows, "memory_bytes_per_imu_sample": {k: min(v) for k, v in mem.items()},
           "trees": {k: str(v) for k, v in trees.items()}, "rounds": a.rounds, "hours": a.hours,
           "target_ratio_min": 0.9, "pass": all(r["ratio"] >= 0.9 for r in rows.values()),
           "cpu": cpu_model(), "load_average_end": os.getloadavg()}
    out = Path(a.out).with_name("estimator_vs_baseline.json") if a.out.endswith("estimator.json") else Path(a.out)
    write_json_atomic(out, res)
    print(f"load average {os.getloadavg()}; pass (all ratios >= 0.9): {res['pass']}; wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
