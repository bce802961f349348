"""Benchmark: ideal + noisy IMU synthesis for 1 hour at 200 Hz (720,000 samples).

Target: >= 1,000,000 samples/s on one core and < 200 bytes of peak memory per sample (peak of the
synthesis call above the input truth, measured with tracemalloc, which sees numpy's buffers).
Baseline in the same run: the vectorised numpy reference of the ideal IMU (sensors.imu, backend
"numpy") and, for scale, pyins sim.generate_imu ~60,000 samples/s / ~1.8 GB per hour and
gnss-ins-sim ~10,000 samples/s as measured on the same kind of machine (from the issue).

    python benchmarks/bench_sensors.py [--hours 1] [--repeat 3] [--twin-s 300]

Issue 15, in the same run (``--twin-s 0`` skips it): one pybullet run of ``--twin-s`` simulated seconds at
2 m/s on hilly-10km-v1 (welds every 12 m; hilly-10km-markers-v3's pig, twin settings and seed), its
truth made with the weld-shock + vibration model off, on, and on with the high band (truth_hf at 2 kHz,
as hilly-10km-markers-v4) (``twin.truth.make_truth``, interleaved, best of 2), and on the three truths: IMU synthesis (ideal + noisy, every preset above) and the whole sensor
logs (``sensors.logs.simulate_logs``, the scenario's sensors: adis16465-like, markers). The physics
loop does not read the switches (the model is added in make_truth), so the twin's real-time factor on
vs off is simulated s / (physics + truth + logs) with the same physics time.

Prints the tables and writes benchmarks/results/sensors.json.
"""
from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sensors.imu import ideal_imu  # noqa: E402
from sensors.imu_errors import synthesize_imu  # noqa: E402
from sensors.presets import imu_preset  # noqa: E402
from sensors.trajectory import TrajectorySpec, example_spec, analytic_truth  # noqa: E402


def hour_truth(hours: float):
    base = example_spec()
    reps = int(np.ceil(hours * 3600 * 2.0 / base.length_m))
    segs = base.segments * reps
    spec = TrajectorySpec(segments=segs, speed_mps=2.0, static_s=10.0, static_end_s=0.0)
    tr = analytic_truth(spec)
    n = int(hours * 3600 * 200)
    return {k: np.ascontiguousarray(v[:n]) for k, v in tr.items()}


def timed(fn, repeat):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
        del out
    return best


def peak_bytes(fn):
    tracemalloc.start()
    tracemalloc.reset_peak()
    base = tracemalloc.get_traced_memory()[0]
    out = fn()
    peak = tracemalloc.get_traced_memory()[1] - base
    tracemalloc.stop()
    del out
    return peak


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--twin-s", type=float, default=300.0,
                    help="simulated s of the model on/off twin A/B (issue 15); 0 = skip")
    args = ap.parse_args(argv)
    truth = hour_truth(args.hours)
    n = len(truth["time_s"])
    rows = []
    # warm up numba (compile or load cache) on a short slice
    short = {k: v[:2000] for k, v in truth.items()}
    synthesize_imu(short, imu_preset("yang2012-mems"), 1)
    load = os.getloadavg()
    for name in ("yang2012-mems", "icm20602-like", "stim300-like"):
        model = imu_preset(name)
        sec = timed(lambda: synthesize_imu(truth, model, 1), args.repeat)
        pk = peak_bytes(lambda: synthesize_imu(truth, model, 1))
        rows.append({"case": f"ideal+noisy {name}", "samples": n, "seconds": sec, "samples_per_s": n / sec,
                     "peak_bytes_per_sample": pk / n})
    sec = timed(lambda: synthesize_imu(truth, imu_preset("yang2012-mems"), 1, ideal=True), args.repeat)
    pk = peak_bytes(lambda: synthesize_imu(truth, imu_preset("yang2012-mems"), 1, ideal=True))
    rows.append({"case": "ideal only (numba)", "samples": n, "seconds": sec, "samples_per_s": n / sec,
                 "peak_bytes_per_sample": pk / n})
    m = min(n, 144000)
    sub = {k: v[:m] for k, v in truth.items()}
    sec = timed(lambda: ideal_imu(sub, backend="numpy"), 1)
    pk = peak_bytes(lambda: ideal_imu(sub, backend="numpy"))
    rows.append({"case": "baseline: ideal only, numpy reference", "samples": m, "seconds": sec,
                 "samples_per_s": m / sec, "peak_bytes_per_sample": pk / m})
    base = rows[-1]["samples_per_s"]
    print(f"IMU synthesis benchmark, {n} samples ({args.hours:g} h at 200 Hz), single thread, "
          f"load average at start {load[0]:.2f} (machine shared)")
    print(f"{'case':42s} {'samples/s':>12s} {'x numpy ref':>12s} {'peak B/sample':>14s}")
    for r in rows:
        r["ratio_vs_numpy_reference"] = r["samples_per_s"] / base
        print(f"{r['case']:42s} {r['samples_per_s']:12.0f} {r['ratio_vs_numpy_reference']:12.1f} "
              f"{r['peak_bytes_per_sample']:14.1f}")
    worst = min(r["samples_per_s"] for r in rows if r["case"].startswith("ideal+noisy"))
    mem = max(r["peak_bytes_per_sample"] for r in rows if r["case"].startswith("ideal+noisy"))
    ok = worst >= 1e6 and mem < 200
    print(f"target >= 1,000,000 samples/s and < 200 B/sample: {'MET' if ok else 'NOT MET'} "
          f"(slowest preset {worst:.0f} samples/s, max {mem:.0f} B/sample)")
    twin_ab = twin_model_ab(args.twin_s, args.repeat) if args.twin_s > 0 else None
    if twin_ab is not None:
        ok = ok and twin_ab["imu_target_met_model_on"]
    res = {"samples": n, "hours": args.hours, "load_average": load, "rows": rows, "target_met": ok,
           "twin_model_ab": twin_ab,
           "reference_other_tools": {"pyins sim.generate_imu": {"samples_per_s": 60000, "peak_bytes": 1.8e9},
                                     "gnss-ins-sim": {"samples_per_s": 10000}}}
    out = ROOT / "benchmarks" / "results" / "sensors.json"
    from navcore.schema import write_json_atomic
    write_json_atomic(out, res)
    print(f"wrote {out}")
    return 0


def twin_model_ab(sim_s, repeat):
    """IMU synthesis and twin real-time factor with the issue-15 model off vs on (module docstring)."""
    from dataclasses import replace

    from scenarios.simulate_cli import sensor_section
    from scenarios.spec import resolve_scenario
    from sensors.logs import simulate_logs
    from twin.run import open_pipeline, run_twin
    from twin.truth import make_truth

    sc = resolve_scenario("hilly-10km-markers-v3")
    drive = replace(sc.drive, stops=())
    on = replace(sc.twin, max_time_s=float(sim_s), weld_response=1, vibration=1)
    off = replace(on, weld_response=0, vibration=0)
    hfon = replace(on, imu_hf_rate_hz=2000.0)     # + the high band (truth_hf at 2 kHz, hilly-10km-markers-v4)
    pipe = open_pipeline(sc.pipeline)
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    res = run_twin(pipe, sc.pig, on, drive, sc.seed)
    phys = time.perf_counter() - t0
    truths, hfs, t_truth = {}, {}, {"model off": [], "model on": [], "model on + high band": []}
    for _ in range(2):                        # interleaved: a drift of the machine's load hits all three
        for label, cfg in (("model off", off), ("model on", on), ("model on + high band", hfon)):
            t1 = time.perf_counter()
            tr, _ev, _sl, dg = make_truth(res, pipe.cl, sc.pig, cfg, pipe.bore_inscribed_m, seed=sc.seed)
            t_truth[label].append(time.perf_counter() - t1)
            truths[label], hfs[label] = tr, dg.get("truth_hf")
    sens = sensor_section(sc)
    out = {"sim_s": float(truths["model on"]["time_s"][-1]), "physics_wall_s": phys, "load_average_start": load0,
           "samples": int(len(truths["model on"]["time_s"])), "cases": {}}
    for label, tr in truths.items():
        n = len(tr["time_s"])
        c = {"truth_wall_s": min(t_truth[label])}
        hf = hfs[label]
        for name in ("yang2012-mems", "icm20602-like", "adis16465-like", "stim300-like"):
            model = imu_preset(name)
            sec = timed(lambda: synthesize_imu(tr, model, 1, hf=hf), max(repeat, 3))
            c[f"imu_samples_per_s {name}"] = n / sec
        c["logs_wall_s"] = timed(lambda: simulate_logs(tr, sens, sc.seed, hf=hf), 2)
        c["command_wall_s"] = phys + c["truth_wall_s"] + c["logs_wall_s"]
        c["rtf"] = out["sim_s"] / c["command_wall_s"]
        out["cases"][label] = c
    out["load_average_end"] = os.getloadavg()
    a, b, h = out["cases"]["model off"], out["cases"]["model on"], out["cases"]["model on + high band"]
    out["rtf_on_over_off"] = b["rtf"] / a["rtf"]
    out["rtf_high_band_over_off"] = h["rtf"] / a["rtf"]
    out["imu_target_met_model_on"] = min(v for k, v in {**b, **h}.items() if k.startswith("imu_samples_per_s")) >= 1e6
    print(f"\nissue 15: model off vs on, one pybullet run of {out['sim_s']:.0f} s at 2 m/s on hilly-10km-v1 "
          f"({out['samples']} samples; physics {phys:.1f} s wall), load {load0[0]:.2f} -> {out['load_average_end'][0]:.2f}")
    print(f"{'':34s} {'model off':>12s} {'model on':>12s} {'on / off':>9s} {'+ high band':>12s} {'/ off':>7s}")
    for k in a:
        print(f"{k:34s} {a[k]:12.4g} {b[k]:12.4g} {b[k] / a[k]:9.3f} {h[k]:12.4g} {h[k] / a[k]:7.3f}")
    print(f"IMU synthesis >= 1,000,000 samples/s with the model on: "
          f"{'MET' if out['imu_target_met_model_on'] else 'NOT MET'}; twin RTF on / off {out['rtf_on_over_off']:.3f}, "
          f"with the high band / off {out['rtf_high_band_over_off']:.3f} "
          f"({'within' if max(abs(out['rtf_on_over_off'] - 1), abs(out['rtf_high_band_over_off'] - 1)) <= 0.10 else 'NOT within'} 10 %)")
    return out


if __name__ == "__main__":
    sys.exit(main())
