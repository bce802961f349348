"""``pigtwin run [SCENARIO] [--out DIR] [--seed N]``: twin -> sensors -> estimator -> score -> report.

Folder layout written (each file atomically):
    DIR/truth.parquet, events.parquet, labels/, logs/, scenario.yaml, twin.json   (pigtwin simulate)
    DIR/estimate/solution_filter.parquet      forward filter, closed loop
    DIR/estimate/solution_smoother.parquet    fixed-interval smoother (when the scenario smooths)
    DIR/estimate/solution_unaided.parquet     "unaided": the same strapdown navigator from the same initial
                                              state (static levelling, launcher heading, gyro biases from the
                                              static segment) with no aiding at all (free inertial)
    DIR/estimate/solution_uncorrected.parquet "uncorrected" (seed Fig. 6 dashed line): odometer dead reckoning,
                                              gyro-only attitude from the same initial state, odometer distance
                                              along body x, no filter (estimator.deadreckoning)
    DIR/estimate/bends.parquet, odometer_flags.parquet, estimate.json
    DIR/solution.parquet (+ .geojson/.kml/.csv)  the best solution (smoother if present)
    DIR/score.json, DIR/plots/*.png, DIR/report.html
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

DEFAULT_SCENARIO = "yang2012-track-v1"


def add_arguments(parser) -> None:
    parser.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO,
                        help=f"scenario id or YAML path (default {DEFAULT_SCENARIO})")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default out/<scenario id>)")
    parser.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    parser.add_argument("--no-plots", action="store_true", help="skip plots and the HTML report")
    parser.add_argument("--reuse-sim", action="store_true",
                        help="reuse DIR's truth and logs if they were made from the same scenario and seed")


def _step(msg):
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def estimate_run(out: Path, est_cfg: dict, *, log=_step) -> dict:
    """Run the estimator on DIR/logs and write DIR/estimate/* and DIR/solution.*; returns a summary."""
    import numpy as np

    from estimator.bends import detect_bends
    from estimator.export import write_solution
    from estimator.init import initialize
    from estimator.io import load_logs
    from estimator.runner import estimate
    from navcore.schema import write_json_atomic, write_table
    from scenarios.estimator_cfg import config_from_dict

    cfg = config_from_dict(est_cfg, where=f"{out}/scenario.yaml: estimator")
    logs = load_logs(out / "logs")
    init = initialize(logs)
    t0 = time.perf_counter()
    sol = estimate(logs, init, cfg)
    wall = time.perf_counter() - t0
    est = out / "estimate"
    write_table(est / "solution_filter.parquet", "solution", sol.filter_table)
    if cfg.smooth:
        write_table(est / "solution_smoother.parquet", "solution", sol.table)
    if sol.unaided is not None:
        write_table(est / "solution_unaided.parquet", "solution", _nav_table(sol.unaided))
    if logs.odometer is not None:
        from estimator.deadreckoning import dead_reckon

        k0 = int(getattr(init, "start_index", 0))
        dth = np.stack([logs.imu[f"dtheta_{a}_rad"][k0:] for a in "xyz"], -1)
        dr = dead_reckon(logs.imu["time_s"][k0:], dth, logs.odometer["time_s"], logs.odometer["odo_distance_m"],
                         init.state, gyro_bias=init.gyro_bias)
        write_table(est / "solution_uncorrected.parquet", "solution", _nav_table(dr))
    best = sol.table
    bends = detect_bends(best)
    write_table(est / "bends.parquet", "bends", bends)
    odo = sol.innovations.get("odometer") if sol.innovations else None
    flags = np.zeros(0)
    if odo is not None and len(odo["time_s"]):
        rej = np.asarray(odo["rejected"]).reshape(len(odo["time_s"]), -1).any(axis=1)
        flags = np.asarray(odo["time_s"])[rej]
    _write_flags(est / "odometer_flags.parquet", flags)
    write_solution(out, best)
    n_imu = len(logs.imu["time_s"])
    summary = {"filter": cfg.filter, "smooth": cfg.smooth, "update_rate_hz": cfg.update_rate_hz,
               "observations": {k: getattr(cfg, f"use_{k}") for k in ("odometer", "nhc", "pendulum", "zupt", "markers")},
               "imu_samples": n_imu, "wall_s": wall, "imu_samples_per_s": n_imu / max(wall, 1e-9),
               "init": {"notes": list(getattr(init, "notes", []))}, "notes": list(sol.notes)}
    from estimator.health import health_report, one_line

    summary["health"] = health_report(sol)
    if summary["health"]["verdict"] != "ok":
        log("warning: " + one_line(summary["health"]))
    write_json_atomic(est / "estimate.json", summary)
    log(f"estimated {n_imu} IMU samples in {wall:.1f} s ({cfg.filter}{' + smoother' if cfg.smooth else ''})")
    return {"solution": sol, "bends": bends, "summary": summary, "logs": logs}


def _nav_table(u: dict) -> dict:
    """Unfiltered navigator output (integrate / dead_reckon) -> navcore 'solution' table (sigmas 0: no filter)."""
    import numpy as np

    from navcore import rotations as rot

    n = len(u["time_s"])
    v = np.asarray(u["vel_n"])
    if "roll_rad" in u:
        r, p, h = u["roll_rad"], u["pitch_rad"], u["heading_rad"]
    else:
        r, p, h = rot.euler_from_dcm(rot.dcm_from_quat(u["q_nb"]))
    step = max(1, n // 200000)  # keep the file modest for multi-hour logs
    sl = slice(None, None, step)
    pos = np.stack([u["lat_rad"], u["lon_rad"], u["height_m"]], 1)
    dt = np.diff(np.asarray(u["time_s"]), prepend=u["time_s"][0])
    d = np.cumsum(np.linalg.norm(v, axis=1) * dt)
    z = np.zeros(n)
    tab = {"time_s": u["time_s"], "arclength_m": d, "lat_rad": pos[:, 0], "lon_rad": pos[:, 1], "height_m": pos[:, 2],
           "vel_e_mps": v[:, 0], "vel_n_mps": v[:, 1], "vel_u_mps": v[:, 2], "roll_rad": r, "pitch_rad": p,
           "heading_rad": h}
    for k in ("sigma_e_m", "sigma_n_m", "sigma_u_m", "sigma_vel_e_mps", "sigma_vel_n_mps", "sigma_vel_u_mps",
              "sigma_roll_rad", "sigma_pitch_rad", "sigma_heading_rad", "gyro_bias_x_radps", "gyro_bias_y_radps",
              "gyro_bias_z_radps", "accel_bias_x_mps2", "accel_bias_y_mps2", "accel_bias_z_mps2"):
        tab[k] = z
    # the unaided navigator has no covariance: its sigmas are 0 and scoring skips consistency for it
    return {k: np.asarray(val)[sl] for k, val in tab.items()}


def _write_flags(path, times):
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    from navcore.schema import atomic_path

    with atomic_path(path) as tmp:
        pq.write_table(pa.table({"time_s": np.asarray(times, float)}), tmp)


def run_scenario(sc, out: Path, *, plots=True, reuse_sim=False, log=_step) -> dict:
    from navcore.schema import read_json_or_none
    from scenarios.score_cli import score_dir, summary_table
    from scenarios.simulate_cli import simulate_scenario

    out = Path(out)
    prev = read_json_or_none(out / "twin.json")
    if reuse_sim and prev and prev.get("scenario") == sc.id and prev.get("seed") == sc.seed \
            and (out / "logs" / "imu.parquet").exists():
        log(f"reusing the simulation in {out}")
    else:
        log(f"simulating {sc.id} (seed {sc.seed})")
        simulate_scenario(sc, out, progress=sys.stderr.isatty(), log=log)
    log("estimating")
    res = estimate_run(out, sc.estimator, log=log)
    log("scoring")
    score = score_dir(out)
    if plots:
        log("plotting")
        from scenarios.report import write_report

        write_report(out, res, score, sc)
    print(summary_table(score))
    return score


def run(args) -> int:
    from scenarios.spec import resolve_scenario

    sc = resolve_scenario(args.scenario, seed=args.seed)
    out = args.out if args.out is not None else Path("out") / sc.id
    run_scenario(sc, out, plots=not args.no_plots, reuse_sim=args.reuse_sim)
    print(f"wrote {out}/score.json" + ("" if args.no_plots else f" and {out}/report.html"))
    return 0
